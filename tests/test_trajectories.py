"""Tests of rasmc.trajectories, each against an independent reference.

Derivatives are checked against central finite differences; polynomial segments against a
6x6 boundary-value solve; the Fourier series against a term-by-term loop of its formula.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from rasmc.exceptions import ConfigurationError, ShapeError, TrajectoryLimitError
from rasmc.trajectories import (
    Constant,
    FourierSeries,
    MinimumJerk,
    Quintic,
    Reference,
    ReferenceSample,
    Sinusoid,
    check_limits,
    reference_from_dict,
)

PANDA_FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]


def _references() -> dict[str, Reference]:
    rng = np.random.default_rng(1)
    wp = rng.uniform(-1.0, 1.0, size=(5, 3))
    return {
        "constant": Constant([0.3, -0.2, 1.0]),
        "quintic": Quintic([0.1, -0.5, 2.0], [1.2, 0.4, -1.0], t0=0.5, t1=2.5),
        "minimum_jerk": MinimumJerk(wp, [0.0, 0.7, 1.5, 2.0, 3.2]),
        "sinusoid": Sinusoid([0.1, 0.0, -0.3], [0.5, 1.0, 0.2], [0.5, 1.3, 2.0], [0.0, 1.0, -2.0]),
        "fourier": FourierSeries(
            [0.2, -0.1, 0.0], rng.normal(size=(3, 4)), rng.normal(size=(3, 4)), 0.25
        ),
    }


REFS = _references()


# ------------------------------------------------------------------ derivatives
@pytest.mark.parametrize("name", sorted(REFS))
def test_derivatives_match_central_differences(name):
    ref = REFS[name]
    rng = np.random.default_rng(7)
    t = rng.uniform(-0.5, 4.0, size=200)
    h = 1e-5
    s, sp, sm = ref(t), ref(t + h), ref(t - h)
    v_fd = (sp.q - sm.q) / (2 * h)
    a_fd = (sp.v - sm.v) / (2 * h)
    # Truncation error h²/6·|q'''| ≲ 1e-8, rounding eps·|q|/h ≲ 1e-10: 1e-6 is ample,
    # except within h of a kink of a (Quintic/MinimumJerk ends, via points), where the
    # one-sided jerk makes the error O(h·jerk) ≲ 1e-3.
    np.testing.assert_allclose(s.v, v_fd, atol=1e-6)
    np.testing.assert_allclose(s.a, a_fd, atol=1e-3)
    # Away from kinks the acceleration FD error is O(h²) as well.
    kinks = {
        "quintic": [0.5, 2.5],
        "minimum_jerk": list(REFS["minimum_jerk"].times),
    }.get(name, [])
    far = np.all(np.abs(t[:, None] - np.asarray(kinks + [1e9])[None, :]) > 1e-3, axis=1)
    np.testing.assert_allclose(s.a[far], a_fd[far], atol=1e-6)


@pytest.mark.parametrize("name", sorted(REFS))
def test_vectorised_sample_equals_scalar_samples(name):
    ref = REFS[name]
    t = np.random.default_rng(3).uniform(-1.0, 5.0, size=25)
    t[:3] = [0.0, 0.7, 3.2]  # exact via-point times too
    s = ref.sample(t)
    assert isinstance(s, ReferenceSample)
    assert s.q.shape == s.v.shape == s.a.shape == (t.size, ref.nv)
    for k, tk in enumerate(t):
        sk = ref(float(tk))
        assert sk.q.shape == (ref.nv,)
        np.testing.assert_array_equal(sk.q, s.q[k])
        np.testing.assert_array_equal(sk.v, s.v[k])
        np.testing.assert_array_equal(sk.a, s.a[k])
    # A list and a 0-d array are accepted too.
    np.testing.assert_array_equal(ref(list(t)).q, s.q)
    np.testing.assert_array_equal(ref(np.float64(t[4])).q, s.q[4])


# ------------------------------------------------------------------- Constant
def test_constant_is_a_set_point():
    ref = Constant([1.0, -2.0])
    s = ref(np.linspace(0, 10, 11))
    np.testing.assert_array_equal(s.q, np.tile([1.0, -2.0], (11, 1)))
    assert not s.v.any() and not s.a.any()
    assert ref.duration is None and ref.nv == 2


# -------------------------------------------------------------------- Quintic
def _quintic_coefficients(h, p0, v0, a0, p1, v1, a1):
    """Independent reference: solve the 6x6 boundary-value system for c0..c5."""
    M = np.array(
        [
            [1, 0, 0, 0, 0, 0],
            [0, 1, 0, 0, 0, 0],
            [0, 0, 2, 0, 0, 0],
            [1, h, h**2, h**3, h**4, h**5],
            [0, 1, 2 * h, 3 * h**2, 4 * h**3, 5 * h**4],
            [0, 0, 2, 6 * h, 12 * h**2, 20 * h**3],
        ],
        float,
    )
    return np.linalg.solve(M, [p0, v0, a0, p1, v1, a1])


def test_quintic_matches_boundary_value_solution():
    q0, q1, t0, t1 = np.array([0.1, -0.5]), np.array([1.2, 0.4]), 0.5, 2.5
    ref = Quintic(q0, q1, t0, t1)
    t = np.linspace(t0, t1, 41)
    s = ref(t)
    for i in range(2):
        c = _quintic_coefficients(t1 - t0, q0[i], 0, 0, q1[i], 0, 0)
        poly = np.polynomial.Polynomial(c)
        np.testing.assert_allclose(s.q[:, i], poly(t - t0), atol=1e-12)
        np.testing.assert_allclose(s.v[:, i], poly.deriv(1)(t - t0), atol=1e-12)
        np.testing.assert_allclose(s.a[:, i], poly.deriv(2)(t - t0), atol=1e-12)
    # Known peaks: 1.875·Δq/T at mid-time, 10/√3·Δq/T² at τ = (3 − √3)/6.
    np.testing.assert_allclose(ref((t0 + t1) / 2).v, 1.875 * (q1 - q0) / 2.0, rtol=1e-12)
    tau = (3 - math.sqrt(3)) / 6
    np.testing.assert_allclose(ref(t0 + 2 * tau).a, 10 / math.sqrt(3) * (q1 - q0) / 4.0, rtol=1e-12)


def test_quintic_hits_endpoints_and_holds_them():
    q0, q1 = np.array([0.1, -0.5, 2.0]), np.array([1.2, 0.4, -1.0])
    ref = Quintic(q0, q1, 0.5, 2.5)
    assert ref.duration == 2.5
    for t, q in [(0.5, q0), (2.5, q1), (-3.0, q0), (0.0, q0), (2.5000001, q1), (100.0, q1)]:
        s = ref(t)
        np.testing.assert_array_equal(s.q, q)
        np.testing.assert_array_equal(s.v, 0.0)
        np.testing.assert_array_equal(s.a, 0.0)


# ---------------------------------------------------------------- MinimumJerk
def test_minimum_jerk_hits_via_points_with_zero_end_derivatives():
    ref = REFS["minimum_jerk"]
    s = ref(ref.times)
    np.testing.assert_array_equal(s.q, ref.waypoints)
    for k in (0, -1):
        np.testing.assert_array_equal(s.v[k], 0.0)
        np.testing.assert_array_equal(s.a[k], 0.0)
    # Held before the first and after the last time.
    np.testing.assert_array_equal(ref(-1.0).q, ref.waypoints[0])
    np.testing.assert_array_equal(ref(10.0).q, ref.waypoints[-1])
    np.testing.assert_array_equal(ref(10.0).v, 0.0)


def test_minimum_jerk_is_c2_at_via_points():
    ref = REFS["minimum_jerk"]
    eps = 1e-9
    left, right = ref(ref.times[1:-1] - eps), ref(ref.times[1:-1] + eps)
    # Continuity up to the O(eps) change of each quantity across 2·eps.
    np.testing.assert_allclose(left.q, right.q, atol=1e-7)
    np.testing.assert_allclose(left.v, right.v, atol=1e-7)
    np.testing.assert_allclose(left.a, right.a, atol=1e-6)


def test_minimum_jerk_via_velocity_heuristic_and_segments():
    W = np.array([[0.0, 0.0], [1.0, 1.0], [3.0, 0.5], [2.0, 0.5], [2.5, 1.0]])
    T = np.array([0.0, 1.0, 2.0, 4.0, 5.0])
    ref = MinimumJerk(W, T)
    s = ref(T)
    # Joint 0: slopes 1, 2, -0.5, 0.5 -> v = 0, 1.5, 0 (turn), 0 (turn), 0.
    np.testing.assert_allclose(s.v[:, 0], [0.0, 1.5, 0.0, 0.0, 0.0], atol=1e-14)
    # Joint 1: slopes 1, -0.5, 0, 0.5 -> all interior via velocities zero (turn / stop).
    np.testing.assert_allclose(s.v[:, 1], 0.0, atol=1e-14)
    # Accelerations: central difference of the via velocities, zero at the ends.
    a_expect = np.zeros(5)
    a_expect[1:-1] = (s.v[2:, 0] - s.v[:-2, 0]) / (T[2:] - T[:-2])
    np.testing.assert_allclose(s.a[:, 0], a_expect, atol=1e-12)
    # Each segment is the quintic of the 6x6 solve with those boundary values.
    for k in range(4):
        t = np.linspace(T[k], T[k + 1], 17)
        seg = ref(t)
        for i in range(2):
            c = _quintic_coefficients(
                T[k + 1] - T[k],
                W[k, i],
                s.v[k, i],
                s.a[k, i],
                W[k + 1, i],
                s.v[k + 1, i],
                s.a[k + 1, i],
            )
            np.testing.assert_allclose(
                seg.q[:, i], np.polynomial.Polynomial(c)(t - T[k]), atol=1e-12
            )


def test_minimum_jerk_with_two_points_is_the_quintic():
    q0, q1 = [0.1, -0.5, 2.0], [1.2, 0.4, -1.0]
    mj, qu = MinimumJerk([q0, q1], [0.5, 2.5]), Quintic(q0, q1, 0.5, 2.5)
    t = np.linspace(0, 3, 61)
    a, b = mj(t), qu(t)
    for x, y in ((a.q, b.q), (a.v, b.v), (a.a, b.a)):
        np.testing.assert_allclose(x, y, atol=1e-12)


# ------------------------------------------------------------ Sinusoid/Fourier
def test_sinusoid_formula():
    ref = REFS["sinusoid"]
    t = np.linspace(0, 3, 31)
    expect = ref.offset + ref.amplitude * np.sin(
        2 * np.pi * np.outer(t, ref.frequency_hz) + ref.phase
    )
    np.testing.assert_allclose(ref(t).q, expect, atol=1e-14)
    assert ref.period is None and Sinusoid([0.0, 0.0], 1.0, 0.5).period == 2.0


def test_fourier_matches_term_by_term_formula_and_is_periodic():
    ref = REFS["fourier"]
    wf = 2 * math.pi * ref.base_frequency_hz
    for t in (0.0, 0.37, 2.9, 11.0):
        for i in range(ref.nv):
            q = ref.offset[i]
            v = 0.0
            for h in range(1, ref.harmonics + 1):
                w = wf * h
                q += ref.a[i, h - 1] / w * math.sin(w * t) - ref.b[i, h - 1] / w * math.cos(w * t)
                v += ref.a[i, h - 1] * math.cos(w * t) + ref.b[i, h - 1] * math.sin(w * t)
            assert ref(t).q[i] == pytest.approx(q, abs=1e-12)
            assert ref(t).v[i] == pytest.approx(v, abs=1e-12)
    t = np.random.default_rng(0).uniform(0, 10, 50)
    s0, s1 = ref(t), ref(t + ref.period)
    for x, y in ((s0.q, s1.q), (s0.v, s1.v), (s0.a, s1.a)):
        np.testing.assert_allclose(x, y, atol=1e-10)
    # The offset is the mean position over a period.
    tt = np.arange(4000) / 4000 * ref.period
    np.testing.assert_allclose(ref(tt).q.mean(axis=0), ref.offset, atol=1e-12)


@pytest.mark.parametrize("which", ["ur5", "panda"])
def test_exciting_fourier_stays_in_the_limits_it_was_scaled_for(which, request):
    robot = request.getfixturevalue(which)
    margin, acc = 0.8, 6.0
    ref = FourierSeries.exciting(
        robot, acceleration=acc, harmonics=5, base_frequency_hz=0.2, seed=3, margin=margin
    )
    assert ref.nv == robot.nv and ref.harmonics == 5 and ref.period == 5.0
    lo, hi = robot.coordinate_limits()
    vmax = robot.velocity_limit
    # 100 001 points per period: 20x finer than the scaling grid (5000).
    t = np.linspace(0.0, ref.period, 100_001)
    s = ref(t)
    mid, half = (lo + hi) / 2, (hi - lo) / 2
    rtol = 1e-4  # grid error of the scaling is (π/1000)²/2 ≈ 5e-6 relative
    assert np.all(np.abs(s.q - mid) <= margin * half * (1 + rtol))
    assert np.all(np.abs(s.v) <= margin * vmax * (1 + rtol))
    assert np.all(np.abs(s.a) <= margin * acc * (1 + rtol))
    # The scaling is tight: every joint reaches the margin for one of its limits.
    use = np.max(
        [
            (s.q.max(0) - s.q.min(0)) / (hi - lo),
            np.abs(s.v).max(0) / vmax,
            np.abs(s.a).max(0) / acc,
        ],
        axis=0,
    )
    np.testing.assert_allclose(use, margin, rtol=1e-4)
    # Centred: the midpoint of the position extremes is the middle of the range.
    np.testing.assert_allclose((s.q.max(0) + s.q.min(0)) / 2, mid, atol=1e-4 * half.max())
    # Periodic and accepted by check_limits with the margin-scaled limits.
    np.testing.assert_allclose(ref(t[:100]).q, ref(t[:100] + ref.period).q, atol=1e-10)
    check_limits(ref, robot, acceleration=acc)
    check_limits(ref, robot, velocity=margin * vmax * (1 + rtol), acceleration=margin * acc)
    # Seeded: the same seed gives the same trajectory, another seed another one.
    again = FourierSeries.exciting(
        robot, acceleration=acc, harmonics=5, base_frequency_hz=0.2, seed=3, margin=margin
    )
    np.testing.assert_array_equal(again.a, ref.a)
    other = FourierSeries.exciting(robot, acceleration=acc, base_frequency_hz=0.2, seed=4)
    assert not np.allclose(other.a[:, :5], ref.a)


def test_exciting_from_explicit_limits_and_errors():
    ref = FourierSeries.exciting(lower=[-1.0, 0.0], upper=[1.0, 2.0], velocity=0.5, seed=1)
    assert ref.nv == 2
    s = ref(np.linspace(0, ref.period, 20_001))
    assert np.all(s.q >= [-1.0, 0.0]) and np.all(s.q <= [1.0, 2.0])
    assert np.all(np.abs(s.v) <= 0.4 * (1 + 1e-4))
    # Unbounded positions: centred at `center`, bounded by velocity only.
    ref = FourierSeries.exciting(velocity=1.0, nv=3, center=[0.0, 1.0, 2.0], seed=2)
    np.testing.assert_allclose(ref.offset, [0.0, 1.0, 2.0])
    with pytest.raises(ConfigurationError, match="finite position range"):
        FourierSeries.exciting(nv=2, lower=-np.inf, upper=np.inf)
    with pytest.raises(ConfigurationError, match="margin"):
        FourierSeries.exciting(velocity=[1.0, 1.0], margin=1.5)
    with pytest.raises(ConfigurationError, match="harmonics"):
        FourierSeries.exciting(velocity=[1.0, 1.0], harmonics=0)
    with pytest.raises(ConfigurationError, match="base_frequency_hz"):
        FourierSeries.exciting(velocity=[1.0, 1.0], base_frequency_hz=0.0)
    with pytest.raises(ConfigurationError, match="nv"):
        FourierSeries.exciting(velocity=1.0)


# ----------------------------------------------------------------- check_limits
def test_velocity_violation_names_joint_time_value_and_limit(ur5):
    q0 = np.zeros(6)
    q1 = q0.copy()
    q1[2] = 3.0  # elbow: peak 1.875·3 = 5.625 rad/s > 3.15 rad/s
    ref = Quintic(q0, q1, 0.0, 1.0)
    with pytest.raises(TrajectoryLimitError) as info:
        check_limits(ref, ur5)
    err = info.value
    msg = str(err)
    assert "velocity limit of joint 'elbow_joint'" in msg
    assert "rad/s" in msg and "> 3.15 rad/s" in msg
    # Independent crossing time: 90 τ²(1 − τ)² = 3.15, solved in closed form.
    tau = (1 - math.sqrt(1 - 4 * math.sqrt(3.15 / 90))) / 2
    assert tau <= err.time < tau + 1e-3 + 1e-12
    assert f"t = {err.time:.3f} s" in msg
    assert err.joint_name == "elbow_joint" and err.quantity == "velocity"
    assert err.value > err.limit == pytest.approx(3.15)
    assert isinstance(err, ValueError)
    # The per-reference method does the same; a slower motion passes.
    with pytest.raises(TrajectoryLimitError, match="elbow_joint"):
        ref.check_limits(ur5)
    Quintic(q0, q1, 0.0, 2.0).check_limits(ur5)


def test_position_and_acceleration_violations(ur5, panda):
    q = np.zeros(7)
    q[3] = 0.0  # panda_joint4 range is [-3.0718, -0.0698]
    with pytest.raises(TrajectoryLimitError) as info:
        check_limits(Constant(q), panda)
    msg = str(info.value)
    assert "position limits of joint 'panda_joint1'" not in msg
    assert "joint 'panda_joint4'" in msg and "upper limit -0.07 rad" in msg
    assert "t = 0.000 s" in msg and "q = 0.00 rad" in msg
    # Acceleration: only checked when a limit is given.
    ref = Sinusoid(np.zeros(6), 0.1, 1.0)  # |a| peak = 0.1·(2π)² ≈ 3.95 rad/s²
    check_limits(ref, ur5)
    with pytest.raises(TrajectoryLimitError) as info:
        check_limits(ref, ur5, acceleration=3.0)
    msg = str(info.value)
    assert "acceleration limit of joint 'shoulder_pan_joint'" in msg
    assert "> 3.00 rad/s²" in msg and info.value.quantity == "acceleration"
    # |a| = 3.95|sin(2πt)| first exceeds 3 at t = asin(3/3.95)/(2π) ≈ 0.137 s.
    t_cross = math.asin(3.0 / (0.1 * (2 * math.pi) ** 2)) / (2 * math.pi)
    assert t_cross <= info.value.time < t_cross + 1e-3


def test_check_limits_without_robot_and_window():
    ref = Quintic([0.0], [1.0], 1.0, 2.0)  # peak velocity 1.875 at t = 1.5
    with pytest.raises(TrajectoryLimitError, match=r"joint #0 at t = 1\.\d+ s: \|v\| = 1\.8"):
        check_limits(ref, velocity=1.8)
    check_limits(ref, velocity=1.9, lower=0.0, upper=1.0)  # endpoints exactly on limits
    with pytest.raises(TrajectoryLimitError, match="lower limit"):
        check_limits(ref, lower=0.1)
    # t_end restricts the interval to [0, t_end].
    check_limits(ref, velocity=1.8, t_end=1.2)
    with pytest.raises(ConfigurationError, match="dt"):
        check_limits(ref, velocity=1.8, dt=0.0)
    with pytest.raises(ShapeError):
        check_limits(ref, velocity=[1.0, 2.0])
    with pytest.raises(ConfigurationError, match="positive"):
        check_limits(ref, velocity=-1.0)


def test_check_limits_refuses_a_robot_of_another_size(ur5):
    with pytest.raises(ShapeError, match="nv"):
        check_limits(Constant([0.0, 0.0]), ur5)


# --------------------------------------------------------------- serialisation
@pytest.mark.parametrize("name", sorted(REFS))
def test_dict_round_trip_gives_identical_samples(name):
    ref = REFS[name]
    d = ref.to_dict()
    assert d["kind"] == ref.kind
    back = reference_from_dict(json.loads(json.dumps(d)))
    assert type(back) is type(ref) and back.nv == ref.nv
    t = np.linspace(-1.0, 5.0, 97)
    s0, s1 = ref(t), back(t)
    for x, y in ((s0.q, s1.q), (s0.v, s1.v), (s0.a, s1.a)):
        np.testing.assert_array_equal(x, y)
    assert back.duration == ref.duration


def test_exciting_round_trip(ur5):
    ref = FourierSeries.exciting(ur5, seed=5)
    back = reference_from_dict(json.loads(json.dumps(ref.to_dict())))
    t = np.linspace(0, 10, 33)
    np.testing.assert_array_equal(ref(t).q, back(t).q)


def test_reference_from_dict_errors():
    with pytest.raises(ConfigurationError, match="valid kinds"):
        reference_from_dict({"kind": "spline", "q": [0.0]})
    with pytest.raises(ConfigurationError, match="kind"):
        reference_from_dict({"q": [0.0]})
    with pytest.raises(ConfigurationError, match="unknown key"):
        reference_from_dict({"kind": "constant", "q": [0.0], "speed": 1})
    with pytest.raises(ConfigurationError, match="missing key"):
        reference_from_dict({"kind": "quintic", "q0": [0.0], "q1": [1.0], "t0": 0.0})
    with pytest.raises(ConfigurationError):
        reference_from_dict([("kind", "constant")])


# ------------------------------------------------------------------ bad inputs
@pytest.mark.parametrize(
    "build, error, match",
    [
        (lambda: Constant([[0.0, 1.0]]), ShapeError, "shape"),
        (lambda: Constant([]), ShapeError, "empty"),
        (lambda: Constant([np.nan]), ConfigurationError, "finite"),
        (lambda: Quintic([0.0, 1.0], [1.0, 2.0, 3.0], 0.0, 1.0), ShapeError, "q1"),
        (lambda: Quintic([0.0], [1.0], 1.0, 1.0), ConfigurationError, "t1 > t0"),
        (lambda: Quintic([0.0], [1.0], 2.0, 1.0), ConfigurationError, "t1 > t0"),
        (lambda: MinimumJerk([0.0, 1.0, 2.0], [0.0, 1.0, 2.0]), ShapeError, r"\(K, nv\)"),
        (lambda: MinimumJerk([[0.0]], [0.0]), ShapeError, "K >= 2"),
        (lambda: MinimumJerk([[0.0], [1.0]], [0.0, 1.0, 2.0]), ShapeError, "times"),
        (
            lambda: MinimumJerk([[0.0], [1.0], [2.0]], [0.0, 1.0, 1.0]),
            ConfigurationError,
            "strictly increasing",
        ),
        (lambda: Sinusoid([0.0, 0.0], 1.0, [1.0, 0.0]), ConfigurationError, "positive"),
        (lambda: Sinusoid([0.0, 0.0], [1.0, 1.0, 1.0], 1.0), ShapeError, "amplitude"),
        (lambda: FourierSeries([0.0], [[1.0]], [[1.0]], 0.0), ConfigurationError, "positive"),
        (lambda: FourierSeries([0.0], [1.0], [1.0], 0.1), ShapeError, "a has shape"),
        (lambda: FourierSeries([0.0], [[1.0, 2.0]], [[1.0]], 0.1), ShapeError, "b has shape"),
    ],
)
def test_bad_inputs_raise_project_errors(build, error, match):
    with pytest.raises(error, match=match):
        build()


def test_bad_sample_times():
    ref = Constant([0.0])
    with pytest.raises(ShapeError):
        ref(np.zeros((2, 2)))
    with pytest.raises(ConfigurationError, match="finite"):
        ref(np.nan)


class _Ramp(Reference):
    """A user-defined reference that never ends: q = t."""

    nv = 1

    def _evaluate(self, t):
        return t[:, None], np.ones((t.size, 1)), np.zeros((t.size, 1))

    def _params(self):
        return {}


def test_user_reference_that_never_ends_needs_t_end():
    ref = _Ramp()
    np.testing.assert_array_equal(ref(2.0).q, [2.0])
    with pytest.raises(ConfigurationError, match="t_end"):
        check_limits(ref, upper=1.0)
    check_limits(ref, upper=1.0, t_end=1.0)
    with pytest.raises(TrajectoryLimitError, match="t = 1.001 s"):
        check_limits(ref, upper=1.0, t_end=2.0)


def test_an_exciting_trajectory_at_margin_one_touches_its_limits_and_passes_the_check():
    # The extremes were measured on the grid only (~1e-5 low): at margin = 1 the series
    # crossed a limit by 1e-5 and check_limits (1e-9) refused what the library had made.
    import rasmc
    from rasmc.trajectories import FourierSeries, check_limits

    robot = rasmc.load_robot("ur5")
    lo, hi = robot.coordinate_limits()
    for seed in range(4):
        ref = FourierSeries.exciting(robot, margin=1.0, seed=seed, acceleration=3.0)
        check_limits(ref, robot)
        s = ref.sample(np.linspace(0.0, 10.0, 200_001))  # one period, 50 µs apart
        reach = np.stack(
            [
                (s.q.max(axis=0) - s.q.min(axis=0)) / (hi - lo),
                np.max(np.abs(s.v), axis=0) / robot.velocity_limit,
                np.max(np.abs(s.a), axis=0) / 3.0,
            ]
        ).max(axis=0)
        assert np.all(reach > 1.0 - 1e-6) and np.all(reach <= 1.0 + 1e-9)
    two_link = rasmc.load_robot("two_link")  # joint 2's range binds: touched to round-off
    for seed in range(3):
        check_limits(FourierSeries.exciting(two_link, margin=1.0, seed=seed), two_link)
