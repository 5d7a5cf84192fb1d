"""Issue 12's table, measured in one run: rasmc next to a lean hand-written loop and MuJoCo.

Run: python benchmarks/bench_simulation.py [--repeat N] [--skip-cli]

Rows (goal in brackets):

1. UR5 controller step / its Pinocchio calls (regressor + Coriolis)      [<= 2.5x]
2. two-link controller step / its Pinocchio calls (regressor)            [<= 6x]
3. README's UR5 run (4 s, default ``simulate``): simulated s per wall s  [>= 30], next to
   the same law in a lean hand-written loop on Pinocchio (the scheme rasmc's "auto" chose
   for UR5, the midpoint rule, one step per period, with ``pin.aba``) and the lean law on
   MuJoCo (same URDF, ``mj_step`` 10 times per period)
4. Example 1 end to end after import (6 s, no figures), wall s           [<= 0.3 s]
5. an xarm7 scenario, 4.5 s, ``rasmc run`` with figures, wall s          [<= 2 s]
   (gains designed; the run must end healthy, exit 0)
6. ``rasmc --help`` and ``rasmc presets``, wall s (next to ``python -c pass``)  [<= 0.3 s]

Ratios are what to compare across machines: both sides are measured in the same run, so a
slow or busy machine scales them together. The lean loops are written here, not in rasmc.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from bench_controller import bench_step, ur5_controller  # noqa: E402

import rasmc  # noqa: E402
from rasmc.paper import paper_controller, run_example  # noqa: E402
from rasmc.trajectories import MinimumJerk  # noqa: E402

T = 1e-3


def readme_run():
    """The README's ten lines: UR5, all base parameters estimated, 4 s."""
    robot = rasmc.load_robot("ur5")
    base = rasmc.base_parameters(rasmc.Regressor(robot))
    partition = rasmc.Partition(base, estimated=base.names)
    controller = rasmc.RobustAdaptiveSMC(
        partition, c=5.0, gamma=5.0, delta=5.0, phi=0.2, theta_hat_E0=0.7 * base.values()
    )
    q0 = robot.q_reference
    reference = MinimumJerk([q0, q0 + 0.4, q0], times=[0.0, 1.5, 3.0])
    return robot, base, controller, reference


def lean_loop(robot, base, reference, duration, plant="pinocchio", scheme="rk2"):
    """The same adaptive law (eqs. 8, 23-25) by hand: one Python loop, no rasmc objects.

    The plant: ``scheme`` "rk2" (the midpoint rule) or "rk4", one step per period, with
    ``pin.aba``; or MuJoCo.
    """
    model, data = robot.model, robot.model.createData()
    cdata = robot.model.createData()
    nv, n = robot.nv, int(round(duration / T)) + 1
    P = np.asarray(base.matrix)
    nr = 10 * (model.njoints - 1)
    P_rigid, P_arm, P_visc, P_coul = (
        P[:nr],
        P[nr : nr + nv],
        P[nr + nv : nr + 2 * nv],
        P[nr + 2 * nv :],
    )
    theta = 0.7 * base.values()
    c, gamma, delta, phi = 5.0, 5.0, 5.0, 0.2
    ref = reference.sample(np.arange(n) * T)
    q, v = ref.q[0].copy(), ref.v[0].copy()
    log_q, log_tau = np.zeros((n, nv)), np.zeros((n, nv))
    D, X = np.asarray(model.damping), np.asarray(model.friction)
    if plant == "mujoco":
        import mujoco

        from rasmc.mujoco_engine import load_mujoco_model

        mj_model, qadr, dadr = load_mujoco_model(robot)
        mj_model.opt.timestep = T / 10
        mj_model.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        mj_data = mujoco.MjData(mj_model)
    for k in range(n):
        e, ed = q - ref.q[k], v - ref.v[k]
        S = ed + c * e
        a_r = ref.a[k] - c * ed
        Yr = pin.computeJointTorqueRegressor(model, data, q, v, a_r)
        Y = Yr @ P_rigid + a_r[:, None] * P_arm + v[:, None] * P_visc + np.sign(v)[:, None] * P_coul
        sat = np.minimum(np.maximum(S / phi, -1.0), 1.0)
        S_phi = S - phi * sat
        C = pin.computeCoriolisMatrix(model, cdata, q, v)
        k_gain = 1.5 * np.abs(C) @ np.abs(S_phi) + delta
        tau = Y @ theta - k_gain * sat
        theta = theta - T * gamma * (S_phi @ Y)
        log_q[k], log_tau[k] = q, tau
        if k == n - 1:
            break
        if plant == "mujoco":
            mj_data.qpos[qadr], mj_data.qvel[dadr], mj_data.qfrc_applied[dadr] = q, v, tau
            mujoco.mj_step(mj_model, mj_data, nstep=10)
            q, v = mj_data.qpos[qadr].copy(), mj_data.qvel[dadr].copy()
        elif scheme == "rk2":  # the midpoint rule, torque held over the period
            hh = 0.5 * T
            a1 = pin.aba(model, data, q, v, tau - D * v - X * np.sign(v))
            vm = v + hh * a1
            a2 = pin.aba(model, data, q + hh * v, vm, tau - D * vm - X * np.sign(vm))
            q, v = q + T * vm, v + T * a2
        else:  # RK4, torque held over the period
            h, hh = T, 0.5 * T
            a1 = pin.aba(model, data, q, v, tau - D * v - X * np.sign(v))
            v2 = v + hh * a1
            a2 = pin.aba(model, data, q + hh * v, v2, tau - D * v2 - X * np.sign(v2))
            v3 = v + hh * a2
            a3 = pin.aba(model, data, q + hh * v2, v3, tau - D * v3 - X * np.sign(v3))
            v4 = v + h * a3
            a4 = pin.aba(model, data, q + h * v3, v4, tau - D * v4 - X * np.sign(v4))
            q = q + h / 6 * (v + 2 * (v2 + v3) + v4)
            v = v + h / 6 * (a1 + 2 * (a2 + a3) + a4)
    return log_q, log_tau


def median_wall(fn, repeat):
    walls = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        walls.append(time.perf_counter() - t0)
    return statistics.median(walls), out


XARM7_SCENARIO = """
name = "xarm7_bench"
description = "xarm7 (URDF damping and friction), all base parameters estimated, gains designed"
[robot]
name = "xarm7"
[reference]
kind = "minimum_jerk"
waypoints = [[0.0, -0.3, 0.0, 0.6, 0.0, 0.9, 0.0], [0.4, 0.0, 0.3, 0.9, 0.2, 1.1, 0.3],
             [0.0, -0.3, 0.0, 0.6, 0.0, 0.9, 0.0]]
times = [0.0, 2.0, 4.0]
[controller]
type = "rasmc"
theta_hat_E0 = "nominal"
[partition]
parameterization = "base"
estimated = "all"
[simulation]
duration = 4.5
q0 = [0.0, -0.3, 0.0, 0.6, 0.0, 0.9, 0.0]
v0 = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
[outputs]
figures = true
"""


def py_wall(code, repeat):
    """Median wall time of ``python -c code`` in a fresh process."""
    walls = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)
        walls.append(time.perf_counter() - t0)
    return statistics.median(walls)


def cli_wall(args, repeat):
    env = dict(os.environ)
    cmd = [sys.executable, "-m", "rasmc", *args] if args else [sys.executable, "-c", "pass"]
    walls = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        done = subprocess.run(cmd, env=env, capture_output=True, check=False)
        walls.append(time.perf_counter() - t0)
        if done.returncode != 0:
            tail = done.stdout.decode()[-300:] + done.stderr.decode()[-300:]
            raise SystemExit(f"`rasmc {' '.join(args)}` exited {done.returncode}:\n{tail}")
    return statistics.median(walls)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--skip-cli", action="store_true", help="skip rows 5 and 6")
    args = parser.parse_args(argv)
    r = args.repeat
    print(f"pinocchio {pin.__version__}, numpy {np.__version__}, {os.cpu_count()} CPUs")

    print("-- rows 1-2: controller step / its Pinocchio calls")
    two_link = rasmc.load_robot("two_link")
    r2, r2_public, _ = bench_step("two_link", two_link, paper_controller(1), r)
    ur5, ctrl = ur5_controller()
    r5, r5_public, _ = bench_step("ur5", ur5, ctrl, r)

    print("-- row 3: README's UR5 run, 4 s (simulated s per wall s; higher is better)")
    robot, base, controller, reference = readme_run()
    w_rasmc, res = median_wall(
        lambda: rasmc.simulate(controller, rasmc.Plant(robot), reference, duration=4.0), r
    )
    os.environ["RASMC_JIT"] = "0"  # the numpy law and plant steps, for comparison
    w_numpy, _ = median_wall(
        lambda: rasmc.simulate(controller, rasmc.Plant(robot), reference, duration=4.0), r
    )
    del os.environ["RASMC_JIT"]
    scheme = res.scenario["integrator"]
    w_lean, (lq, _) = median_wall(lambda: lean_loop(robot, base, reference, 4.0, scheme=scheme), r)
    same = float(np.max(np.abs(lq - res.q)))
    print(
        f"rasmc simulate   {4.0 / w_rasmc:6.1f} sim s/wall s ({w_rasmc:.3f} s; "
        f"{res.scenario['integrator']}, {res.scenario['substeps']} step/period)"
    )
    print(
        f"rasmc, numpy law {4.0 / w_numpy:6.1f} sim s/wall s ({w_numpy:.3f} s; RASMC_JIT=0, or a "
        "process's first short run)"
    )
    print(
        f"lean loop ({scheme})  {4.0 / w_lean:6.1f} sim s/wall s ({w_lean:.3f} s) | rasmc costs "
        f"{w_rasmc / w_lean:.2f}x the lean loop | max |q_rasmc - q_lean| = {same:.1e} rad"
    )
    try:
        w_mj, (mq, _) = median_wall(
            lambda: lean_loop(robot, base, reference, 4.0, plant="mujoco"), r
        )
        print(
            f"lean law, MuJoCo {4.0 / w_mj:6.1f} sim s/wall s ({w_mj:.3f} s, 10 mj_step per "
            f"period) | max |q_mujoco - q_lean| = {np.max(np.abs(mq - lq)):.1e} rad"
        )
        w_rmj, _ = median_wall(
            lambda: rasmc.simulate(
                controller, rasmc.Plant(robot, engine="mujoco"), reference, duration=4.0
            ),
            r,
        )
        print(f"rasmc on MuJoCo  {4.0 / w_rmj:6.1f} sim s/wall s ({w_rmj:.3f} s)")
    except ImportError:
        print("MuJoCo not installed (pip install 'rasmc[mujoco]'): its rows are skipped")

    print("-- row 4: Example 1 end to end after import (6 s, no figures)")
    w_ex1, run = median_wall(lambda: run_example(1, figures=False), r)
    print(
        f"Example 1        {w_ex1:.3f} s wall = {6.0 / w_ex1:.1f} sim s/wall s "
        f"({run.result.scenario['integrator']}, {run.result.scenario['substeps']} step/period)"
    )

    if not args.skip_cli:
        print("-- row 5: xarm7 scenario, 4.5 s, `rasmc run` with figures")
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "xarm7.toml"
            path.write_text(XARM7_SCENARIO)
            out = str(Path(tmp) / "out")
            w_x = cli_wall(["run", str(path), "--out", out, "--overwrite"], r)
        print(f"xarm7 rasmc run  {w_x:.2f} s wall (exit 0: healthy, figures written)")
        with tempfile.TemporaryDirectory() as tmp:
            out = str(Path(tmp) / "out")
            w_e1 = cli_wall(
                ["run", "paper_example1", "--out", out, "--no-figures", "--overwrite"], r
            )
        print(f"Example 1, rasmc run --no-figures: {w_e1:.2f} s wall (a fresh process)")
        print("-- compiled code: its load in a fresh process (simulation.COMPILED_LOAD_S)")
        imports = "import rasmc.simulation, rasmc.controllers"
        warm = (
            "from rasmc.controllers._kernel import warm; warm(); "
            "from rasmc._plant_kernel import warm as w; w()"
        )
        w_imp = py_wall(imports, r)
        w_warm = py_wall(f"{imports}; {warm}", r)
        print(
            f"load {w_warm - w_imp:.2f} s (python with rasmc's imports {w_imp:.2f} s, and "
            f"the kernels loaded {w_warm:.2f} s); 'auto' loads them only for runs long enough"
        )
        print("-- row 6: command line start-up")
        base_py = cli_wall([], r)
        for cmd in (["--help"], ["presets"]):
            w = cli_wall(cmd, r)
            print(
                f"rasmc {' '.join(cmd):<10} {w:.3f} s wall (python -c pass: {base_py:.3f} s, "
                f"ratio {w / base_py:.1f}x)"
            )
    print(
        f"summary: ur5 step {r5:.1f}x (compute_torque {r5_public:.1f}x) [<=2.5], two-link "
        f"step {r2:.1f}x ({r2_public:.1f}x) [<=6], "
        f"README UR5 {4.0 / w_rasmc:.1f} sim s/s [>=30], Example 1 {w_ex1:.2f} s [<=0.3]"
        + ("" if args.skip_cli else f", xarm7 run {w_x:.2f} s [<=2]")
    )


if __name__ == "__main__":
    main()
