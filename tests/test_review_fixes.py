"""Fixes from the simulation/health review: each test failed before its fix."""

from __future__ import annotations

import copy
import warnings

import numpy as np
import pytest

from rasmc.controllers import ComputedTorque, RobustAdaptiveSMC
from rasmc.exceptions import DivergenceError, ResultFormatError, ShapeError, SimulationInterrupted
from rasmc.paper import paper_controller, paper_partition, paper_plant
from rasmc.parameters import Partition, base_parameters
from rasmc.regressor import Regressor
from rasmc.simulation import Plant, simulate
from rasmc.trajectories import Constant

Q0 = np.deg2rad([60.0, -60.0])
PHI = 0.5  # paper_controller(1)'s boundary layer


@pytest.fixture(scope="module")
def example1():
    """Example 1, 3 s: s starts outside the layer (|s| = π at t = 0), enters it by ~1.9 s."""
    res = simulate(paper_controller(1), paper_plant(1), Constant([0, 0]), 3.0, q0=Q0, v0=[0, 0])
    assert res.health().ok
    assert np.all(np.abs(res.S[0]) > PHI) and np.all(np.abs(res.S[res.t >= 2.0]) < PHI)
    return res


def _with_s(res, rows, joint, value):
    out = copy.deepcopy(res)
    S = out.S.copy()
    S[rows, joint] = value
    out.S = S
    return out


def test_health_flags_s_leaving_the_layer_for_good_after_entering_it(example1):
    # window [2.5, 3] s; s_2 out from t = 2.7 s to the end: 0.3 s, 301 samples
    res = _with_s(example1, example1.t >= 2.7 - 1e-12, 1, -3 * PHI)
    h = res.health()
    layer = [r for r in h.reasons if r["cause"] == "layer"]
    assert not h.ok and len(layer) == 1
    assert layer[0]["joint"] == res.joint_names[1]
    assert layer[0]["t"] == pytest.approx(2.7)
    assert layer[0]["value"] == pytest.approx(3 * PHI)
    assert "leaves the boundary layer at t = 2.700 s" in h.message()


def test_health_does_not_flag_s_grazing_the_layer_edge_at_the_end(example1):
    inside = _with_s(example1, example1.t < 2.0, slice(None), 0.0)  # inside from t = 0
    assert inside.health().ok
    # the last 2 samples at 1.02 φ (outside the 1 % tolerance): too short to mean anything
    grazing = _with_s(inside, slice(-2, None), 0, 1.02 * PHI)
    assert grazing.health().ok, grazing.health().message()
    # 9 samples, or 0.1 s (< a quarter of the 0.5 s window): not flagged either
    assert _with_s(inside, slice(-9, None), 0, 1.02 * PHI).health().ok
    assert _with_s(inside, example1.t > 2.9 + 1e-9, 0, 1.02 * PHI).health().ok
    # 0.2 s (> 0.125 s) out: flagged
    late = _with_s(inside, example1.t > 2.8 + 1e-9, 0, 1.02 * PHI).health()
    assert [r["cause"] for r in late.reasons] == ["layer"]
    assert late.reasons[0]["t"] == pytest.approx(2.801)


def test_health_flags_s_that_never_enters_the_layer(example1):
    res = _with_s(example1, slice(None), 0, 2 * PHI)
    layer = [r for r in res.health().reasons if r["cause"] == "layer"]
    assert len(layer) == 1 and layer[0]["t"] == 0.0
    assert "never enters the boundary layer" in layer[0]["message"]


def test_an_interrupted_run_is_not_called_unstable():
    def stop_at_half(fraction):
        if fraction >= 0.5:
            raise KeyboardInterrupt

    with pytest.raises(SimulationInterrupted) as info:
        simulate(
            paper_controller(1),
            paper_plant(1),
            Constant([0, 0]),
            0.4,
            q0=Q0,
            v0=[0, 0],
            progress=stop_at_half,
        )
    partial = info.value.partial
    assert partial.info["reason"] == "interrupted"
    h = partial.health()
    assert h.verdict == "failed"  # a partial result is not a healthy run
    assert [r["cause"] for r in h.reasons] == ["interrupted"]
    t_end = float(partial.t[-1])
    assert f"stopped at t = {t_end:.3f} s by the user" in h.message()
    assert "unstable" not in h.message() and "diverged" not in h.message()


def _warnings_of(run):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        run()
    return [str(w.message) for w in caught if "control period" in str(w.message)]


def test_simulate_warns_when_gains_run_at_a_longer_period_than_checked(two_link):
    ctrl = paper_controller(1)  # given gains, checked at T = 1 ms (the default)
    assert ctrl.checked_period == 1e-3
    ref = Constant([0, 0])

    def run(T, c=ctrl):
        return lambda: simulate(c, paper_plant(1), ref, 0.02, q0=Q0, control_period=T)

    [msg] = _warnings_of(run(2e-3))
    assert "T = 0.001 s" in msg and "control_period = 0.002 s" in msg
    assert "control_period=0.001" in msg and "RobustAdaptiveSMC(..., control_period=0.002)" in msg
    assert _warnings_of(run(1e-3)) == [] and _warnings_of(run(5e-4)) == []  # limits hold
    # gains checked at the run's period, or not checked at all: nothing to say
    at_2ms = RobustAdaptiveSMC(
        paper_partition(), c=3.0, gamma=0.05, delta=2.0, phi=0.5, control_period=2e-3
    )
    assert _warnings_of(run(2e-3, at_2ms)) == []
    unchecked = RobustAdaptiveSMC(
        paper_partition(), c=3.0, gamma=0.05, delta=2.0, phi=0.5, check_gains=False
    )
    assert unchecked.checked_period is None and _warnings_of(run(2e-3, unchecked)) == []


def test_simulate_warns_for_designed_gains_too(two_link):
    base = base_parameters(Regressor(two_link))
    ctrl = RobustAdaptiveSMC(Partition(base, estimated=base.names), duration=0.1)
    assert ctrl.design is not None and ctrl.checked_period == ctrl.design.control_period
    [msg] = _warnings_of(
        lambda: simulate(ctrl, Plant(two_link.copy()), Constant([0, 0]), 0.02, control_period=4e-3)
    )
    assert "designed for a control period T = 0.001 s" in msg


def test_metrics_final_error_is_at_the_end_of_the_window(example1):
    res = example1
    last = int(np.flatnonzero(res.t <= 1.0 + 1e-12)[-1])  # the window's last sample, t = 1 s
    assert res.t[last] == pytest.approx(1.0)
    m = res.metrics(0.0, 1.0)
    np.testing.assert_array_equal(m["final_error"], np.abs(res.e[last]))
    assert not np.allclose(np.abs(res.e[last]), np.abs(res.e[-1]))  # the test can tell
    np.testing.assert_array_equal(res.metrics()["final_error"], np.abs(res.e[-1]))


class _NaN(ComputedTorque):
    def compute_torque(self, t, q, v, q_d, v_d, a_d):
        return np.full(2, np.nan)


def test_a_partial_result_with_no_row_has_a_repr_metrics_error_and_nan_reaching_time(two_link):
    with pytest.raises(DivergenceError) as info:
        simulate(_NaN(two_link, kp=10, kd=5), Plant(two_link.copy()), Constant([0.1, 0.2]), 0.1)
    p = info.value.partial
    assert p.n_steps == 0
    assert "partial, 0 steps, no sample" in repr(p)
    with pytest.raises(ResultFormatError, match="holds no sample"):
        p.metrics()
    with pytest.raises(ResultFormatError, match="holds no sample"):
        p.metrics(0.0, 0.05)
    assert np.isnan(p.reaching_time(0.1))
    h = p.health()
    assert h.verdict == "failed" and "non-finite torque" in h.message()


class _ThreeJoints:
    """A reference not from rasmc.trajectories, with 3 coordinates."""

    def sample(self, t):
        return Constant([0.0, 0.0, 0.0]).sample(t)


@pytest.mark.parametrize(
    ("ref", "size"),
    [(Constant([0.0, 0.0, 0.0]), 3), (Constant([0.0]), 1), (_ThreeJoints(), 3)],
)
def test_a_reference_of_the_wrong_size_is_a_shape_error(ref, size):
    ctrl, plant = paper_controller(1), paper_plant(1)
    with pytest.raises(ShapeError, match=rf"reference .* gives q of {size} value.*nv = 2"):
        simulate(ctrl, plant, ref, 0.1, check_reference=False)
