"""The compiled plant step against the numpy step, scheme by scheme.

``rasmc._plant_kernel.stage`` does the arithmetic between the ABA calls of RK4, the
midpoint rule and ARS(2,2,2); ``rasmc.simulation._Dynamics`` keeps the numpy form of each
step (the one used where the kernel does not apply). Both run from the same random
states, on plants with and without viscous and Coulomb friction and a stiff wrist, and
must agree to rounding; the kernel's "a sign may have changed" flag must be the numpy
test's answer. The lean numpy steps are checked against the general ones too.
"""

from __future__ import annotations

import numpy as np
import pytest

import rasmc
from rasmc import _plant_kernel
from rasmc.disturbances import ZeroDisturbance
from rasmc.paper import run_example
from rasmc.simulation import _Dynamics


def _pair(robot):
    fast = _Dynamics(robot, ZeroDisturbance(robot.nv))
    slow = _Dynamics(robot, ZeroDisturbance(robot.nv))
    slow._jit = None
    assert fast.lean and fast._jit is not None
    return fast, slow


def _general(robot):
    """The step written for any plant (time, disturbance, manifold), not the lean one."""
    dyn = _Dynamics(robot, ZeroDisturbance(robot.nv), compiled=False)
    dyn.lean = False
    return dyn


@pytest.mark.parametrize("scheme", ["rk4", "rk2", "imex"])
@pytest.mark.parametrize(
    "name, friction",
    [("two_link", (0.3, 0.8)), ("ur5", None), ("xarm7", "urdf")],
)
def test_compiled_step_is_the_numpy_step(scheme, name, friction):
    robot = rasmc.load_robot(name)
    if friction is None:
        robot = robot.with_friction(damping=0.0, friction=0.0)
    elif friction != "urdf":
        robot = robot.with_friction(damping=friction[0], friction=friction[1])
    fast, slow = _pair(robot)
    general = _general(robot)
    rng = np.random.default_rng(1)
    h = 2.5e-4 if scheme == "imex" else 1e-3 if name != "xarm7" else 5e-5
    flags = []
    for _ in range(12):
        q = robot.random_configuration(rng)
        v = rng.choice([-1.0, 1.0], robot.nv) * rng.uniform(0.2, 1.0, robot.nv)
        if rng.random() < 0.5:  # one joint near rest: its sign may change in the step
            v[rng.integers(robot.nv)] = 1e-6
        tau = rng.uniform(-5.0, 5.0, robot.nv)
        q1, v1 = fast.step(scheme, 0.0, q, v, tau, h)
        q2, v2 = slow.step(scheme, 0.0, q, v, tau, h)
        q3, v3 = general.step(scheme, 0.0, q, v, tau, h)
        for qq, vv in ((q2, v2), (q3, v3)):
            np.testing.assert_allclose(q1, qq, rtol=1e-12, atol=1e-14)
            np.testing.assert_allclose(v1, vv, rtol=1e-11, atol=1e-12 * (1 + np.abs(vv).max()))
        assert not np.allclose(v1, v)  # the step moved
        if fast.has_coulomb:
            flags.append(fast._maybe)
            assert fast._maybe == bool(slow.crossings(v, v2).any())
            # Joint by joint: the kernel's stage sign flips (row S[7]) are the numpy stages'.
            np.testing.assert_array_equal(fast.crossings(v, v1), slow.crossings(v, v2))
    if fast.has_coulomb:
        assert any(flags) and not all(flags)  # both answers were exercised


def test_example1_is_the_same_with_the_numpy_plant(monkeypatch):
    monkeypatch.setenv("RASMC_JIT", "1")
    fast = run_example(1, figures=False, duration=1.0).result
    assert fast.scenario["compiled"]
    monkeypatch.setattr(_plant_kernel, "_KERNEL", False)  # as RASMC_JIT=0 does
    slow = run_example(1, figures=False, duration=1.0).result
    np.testing.assert_allclose(fast.q, slow.q, atol=1e-10)
    np.testing.assert_allclose(fast.tau, slow.tau, atol=1e-7)
