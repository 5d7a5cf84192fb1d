"""Any arm without tuning (issue 9): a scenario with no gains tracks, or says why not.

The task is the same on every arm: the robot, a payload the controller does not know
(at the end-effector frame, picked up at 0.5 s), a minimum-jerk move out and back from the
mid-range posture in 3 s, 4 s in all. A run *tracks* when the tail max|e| over the last
0.75 s is ≤ 0.05 rad with ≤ 5 % saturated samples; these figures are computed here from the
logged arrays, not taken from the library's own verdict.
"""

from __future__ import annotations

import subprocess
import sys
import warnings

import numpy as np
import pytest

from rasmc.exceptions import RasmcError, SimulationError
from rasmc.scenario import run_scenario

TAIL = (3.25, 4.0)

# The payload per arm (0.5-3 kg; the lighter arms get the lighter loads).
SIX_ARMS = {"ur3": 1.5, "ur10": 2.0, "xarm7": 1.5, "z1": 1.0, "panda": 1.5, "kinova": 0.5}


def task(robot: str, mass: float, offset: float = 0.3) -> dict:
    """The scenario of the acceptance test: no gains in [controller]."""
    return {
        "name": f"any_arm_{robot}",
        "robot": {"name": robot},
        "plant": {"payload": {"mass": mass, "pick_up_time": 0.5}},
        "reference": {
            "kind": "minimum_jerk",
            "posture": "mid_range",
            "waypoints": [0.0, offset, 0.0],
            "times": [0.0, 1.5, 3.0],
        },
        "controller": {"type": "rasmc"},
        "simulation": {"duration": 4.0},
        "outputs": {"figures": False, "metrics_window": list(TAIL)},
    }


def tracked(result) -> tuple[float, float]:
    """(tail max|e| [rad], fraction of saturated samples), from the logged arrays."""
    tail = (result.t >= TAIL[0] - 1e-12) & (result.t <= TAIL[1] + 1e-12)
    return float(np.max(np.abs(result.e[tail]))), float(np.mean(np.any(result.saturated, axis=1)))


@pytest.mark.slow
@pytest.mark.parametrize("robot", sorted(SIX_ARMS))
def test_six_arms_track_with_designed_gains(robot):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the gripper notice of z1 and panda
        run = run_scenario(task(robot, SIX_ARMS[robot]))
    err, sat = tracked(run.result)
    assert run.result.completed
    assert err <= 0.05, run.metrics["design"]["table"]
    assert sat <= 0.05
    assert run.health.ok, run.health.message()
    assert run.metrics["design"]["ok"]


def _fixed_base_robots() -> list[str]:
    """Every robot of example-robot-data whose loader has no free flyer, as `rasmc robots`."""
    from example_robot_data.robots_loader import ROBOTS

    return sorted(n for n, loader in ROBOTS.items() if not getattr(loader, "free_flyer", False))


# Every fixed-base robot of example-robot-data apart from the six arms above: arms, the hands
# and torsos (alex_*, allegro_*, baxter, tiago*), pendulums. The list is read from
# example-robot-data itself, so a robot it adds is in the test.
OTHER_FIXED_BASE = [n for n in _fixed_base_robots() if n not in SIX_ARMS]


def test_the_robot_list_is_every_fixed_base_robot():
    assert len(OTHER_FIXED_BASE) >= 25 and {"tiago_dual", "baxter", "ur5"} <= set(OTHER_FIXED_BASE)
    assert not set(OTHER_FIXED_BASE) & {"talos", "anymal", "go1", "solo12"}  # floating bases


@pytest.mark.slow
@pytest.mark.parametrize("robot", OTHER_FIXED_BASE)
def test_every_fixed_base_robot_tracks_or_is_refused_with_a_message(robot):
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sc = task(robot, 0.5)
            sc["simulation"]["substeps"] = 5  # the plant's RK4 step; the task is unchanged
            run = run_scenario(sc)
    except (RasmcError, SimulationError) as exc:
        assert len(str(exc)) > 20  # refused before the run, or stopped, with a message
        return
    err, sat = tracked(run.result)
    good = run.result.completed and err <= 0.05 and sat <= 0.05
    # never a bad run that calls itself healthy
    assert good or not run.health.ok, (robot, err, sat)


def test_cli_exits_1_on_an_unhealthy_run_unless_accepted(tmp_path):
    # 25 kg on a UR3 (rated 3 kg): the designed law asks for far more than the effort limits.
    import json

    import tomli_w

    scenario = task("ur3", 25.0)
    scenario["simulation"] = {"duration": 1.0, "substeps": 4}
    scenario["outputs"]["metrics_window"] = [0.8, 1.0]
    path = tmp_path / "heavy.toml"
    path.write_bytes(tomli_w.dumps(scenario).encode())
    cmd = [sys.executable, "-m", "rasmc", "run", str(path), "--out", str(tmp_path / "o"), "-q"]
    bad = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert bad.returncode == 1, bad.stdout + bad.stderr
    assert "health check" in bad.stderr and "'shoulder_lift_joint'" in bad.stderr
    assert "saturated" in bad.stderr and "--accept-unhealthy" in bad.stderr
    meta = json.loads((tmp_path / "o" / "scenario.json").read_text())
    assert meta["info"]["health"]["ok"] is False
    ctl = meta["scenario"]["controller"]
    assert ctl["designed"] and len(ctl["phi"]) == 6 and ctl["design"]["phi"] == ctl["phi"]
    kept = subprocess.run(
        [*cmd, "--accept-unhealthy", "--overwrite"], capture_output=True, text=True, timeout=300
    )
    assert kept.returncode == 0, kept.stderr


def test_gripper_joints_are_locked_by_default_with_a_notice():
    import rasmc
    from rasmc.robot import GripperLockedNotice
    from rasmc.robots import robot_from_spec

    with pytest.warns(GripperLockedNotice, match=r"panda_finger_joint1.*lock_grippers=False"):
        panda = rasmc.load_robot("panda")
    assert panda.nv == 7 and panda.locked_joint_names == [
        "panda_finger_joint1",
        "panda_finger_joint2",
    ]
    assert panda.end_effector_frame() == "panda_hand_tcp"
    kept = rasmc.load_robot("panda", lock_grippers=False)
    assert kept.nv == 9
    assert robot_from_spec(kept.spec()).nv == 9  # the choice survives a saved result
    with pytest.warns(GripperLockedNotice):
        assert robot_from_spec(panda.spec()).nv == 7
    kinova = rasmc.load_robot("kinova")  # its fingers are fixed joints: nothing to lock
    assert kinova.locked_joint_names == []
    assert kinova.end_effector_frame() == "j2s6s200_end_effector"  # not a finger tip


def test_mid_range_exists_on_every_robot_in_joint_coordinates():
    import rasmc

    kinova = rasmc.load_robot("kinova")  # three continuous joints: nq = 9, nv = 6
    mid = kinova.mid_range()
    lo, hi = kinova.coordinate_limits()
    assert mid.shape == (6,)
    limited = np.isfinite(lo)
    assert np.allclose(mid[limited], 0.5 * (lo[limited] + hi[limited]))
    assert np.allclose(mid[~limited], kinova.reference_coordinates[~limited])
    q = kinova.configuration(mid + 0.3)  # the README's "q0 + 0.4" pattern, in coordinates
    wrapped = np.angle(np.exp(1j * (kinova.coordinates(q) - (mid + 0.3))))  # modulo 2π
    assert np.allclose(wrapped, 0.0, atol=1e-9)


def test_inspect_lists_controlled_and_locked_joints():
    out = subprocess.run(
        [sys.executable, "-m", "rasmc", "inspect", "z1", "--no-base"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    assert "Controlled joints (6): joint1" in out.stdout and "locked: jointGripper" in out.stdout


def test_a_gripper_whose_link_and_joint_share_a_name_is_locked():
    import pinocchio as pin

    import rasmc

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        arm = rasmc.load_robot("so100", fix_base=True)  # link and joint are both "gripper"
    assert not [w for w in caught if "could not lock" in str(w.message)]
    assert arm.locked_joint_names == ["gripper"] and arm.nv == 5
    names = [f.name for f in arm.model.frames]
    assert names.count("gripper") == 2 and not [n for n in names if "\x00" in n]
    full = rasmc.load_robot("so100", fix_base=True, lock_grippers=False)
    assert full.nv == 6 and full.dof_names[:5] == arm.dof_names
    # the locked model is the full one with the gripper held at its reference position
    q = arm.mid_range() + 0.2
    qf = np.concatenate([q, full.reference_coordinates[5:]])
    Mf = full.mass_matrix(full.configuration(qf))
    assert np.allclose(arm.mass_matrix(arm.configuration(q)), Mf[:5, :5], atol=1e-12)
    g = pin.computeGeneralizedGravity(arm.model, arm.model.createData(), arm.configuration(q))
    gf = pin.computeGeneralizedGravity(full.model, full.model.createData(), full.configuration(qf))
    assert np.allclose(g, gf[:5], atol=1e-10)
