"""The paper's claims as assertion functions, and the independent references they use.

Each ``assert_*`` function takes a finished run and raises ``AssertionError`` when a claim
does not hold. The closed-loop tests call them on the real runs; ``test_planted_bugs.py``
calls the same functions on runs with a deliberate bug planted and expects them to fail, so
the suite shows that every claim test can fail.

The references are independent of the code under test:

- :func:`independent_run`: Section V re-implemented from the paper alone (the analytic
  two-link model of ``helpers.py``, eqs. (23)–(25) by hand, a hand-written RK4), with the
  same documented discretisation as rasmc (1 kHz zero-order hold, forward-Euler adaptation).
- :func:`replay_error`: the logged applied torque replayed through a hand-written RK4 on a
  given acceleration function (the analytic model, or ``pinocchio.aba`` called directly).
- :func:`lyapunov_of`: ``V`` / ``V_φ`` recomputed from the logged ``S``, ``θ̂`` and ``θ``
  with a mass matrix given by the caller (the analytic one, or ``pinocchio.crba``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import lru_cache

import numpy as np
import pinocchio as pin

import helpers as H
from helpers import paper_Y_E, paper_Y_R

# Section V's gains (the paper's values).
C_S, GAMMA, DELTA, PHI = 3.0, 0.05, 2.0, 0.5
THETA_HAT_R = np.array([0.5, 0.5, 1.0, 1.0])
BOUND_A = np.array([0.3, 0.3, 0.5, 0.5])
THETA_HAT_E0 = np.array([0.72, 0.25, 0.32])
COULOMB_MAX = THETA_HAT_R[2:] + BOUND_A[2:]  # ξ ≤ θ̂_R + A
Q0 = np.deg2rad([60.0, -60.0])


# ------------------------------------------------------------ Section V, independently
def section5_disturbance(example: int, t: float, v) -> np.ndarray:
    """Example 2's ``d_i = 0.5 sin(0.25 t) + ζ q̇_i`` (ζ = 0.5 from 3 s on); zero in Example 1."""
    if example == 1:
        return np.zeros(2)
    return 0.5 * np.sin(0.25 * t) + (0.5 * np.asarray(v) if t >= 3.0 else np.zeros(2))


def section5_accel(example: int, q, v, tau, t) -> np.ndarray:
    """The true two-link arm: ``M⁻¹ (τ + d − C v − G − F)``, analytic model.

    The same model as ``helpers.paper_M/C/G/F`` written with scalars for speed (a test
    checks the two against each other)."""
    m1, m2, r1, r2, g = H.M1, H.M2, H.R1, H.R2, H.G
    c2, s2 = math.cos(q[1]), math.sin(q[1])
    v1, v2 = v[0], v[1]
    m11 = (m1 + m2) * r1 * r1 + m2 * r2 * r2 + 2 * m2 * r1 * r2 * c2
    m12 = m2 * r2 * r2 + m2 * r1 * r2 * c2
    m22 = m2 * r2 * r2
    h = m2 * r1 * r2 * s2
    g2 = m2 * r2 * g * math.cos(q[0] + q[1])
    g1 = (m1 + m2) * r1 * g * math.cos(q[0]) + g2
    d = section5_disturbance(example, t, v)
    f1 = H.VISCOUS[0] * v1 + H.COULOMB[0] * np.sign(v1)
    f2 = H.VISCOUS[1] * v2 + H.COULOMB[1] * np.sign(v2)
    b1 = tau[0] + d[0] + h * v2 * v1 + h * (v1 + v2) * v2 - g1 - f1
    b2 = tau[1] + d[1] - h * v1 * v1 - g2 - f2
    det = m11 * m22 - m12 * m12
    return np.array([(m22 * b1 - m12 * b2) / det, (m11 * b2 - m12 * b1) / det])


def section5_control(example: int, t, q, v, theta):
    """Eqs. (23)–(25) by hand for ``q_d ≡ 0``; returns ``(τ, θ̂', S)``."""
    e, ed = q, v
    S = ed + C_S * e
    ar = -C_S * ed
    Y_E, Y_R = paper_Y_E(q, v, ar), paper_Y_R(v)
    sat = np.clip(S / PHI, -1, 1)
    S_phi = S - PHI * sat
    f = np.array([[abs(v[1]), abs(v[0] + v[1])], [abs(v[0]), 0.0]])  # η̄ = 1
    d1 = 1.0 if example == 2 else 0.0
    d3 = 0.5 if (example == 2 and t >= 3.0) else 0.0
    k = np.abs(Y_R) @ BOUND_A + f @ np.abs(S_phi) + d1 + d3 * np.abs(v) + DELTA
    tau = Y_E @ theta + Y_R @ THETA_HAT_R - k * sat
    rate = -GAMMA * Y_E.T @ S_phi
    return tau, rate, S


def rk4_hold(accel: Callable, t: float, q, v, tau, h: float, n: int):
    """``n`` RK4 steps of ``h`` of ``q̈ = accel(t, q, v, τ)`` with ``τ`` held (vector q)."""
    for i in range(n):
        s = t + i * h
        k1q, k1v = v, accel(s, q, v, tau)
        k2q = v + 0.5 * h * k1v
        k2v = accel(s + 0.5 * h, q + 0.5 * h * k1q, k2q, tau)
        k3q = v + 0.5 * h * k2v
        k3v = accel(s + 0.5 * h, q + 0.5 * h * k2q, k3q, tau)
        k4q = v + h * k3v
        k4v = accel(s + h, q + h * k3q, k4q, tau)
        q = q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        v = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return q, v


def midpoint_hold(accel: Callable, t: float, q, v, tau, h: float, n: int):
    """``n`` steps of the explicit midpoint rule with ``τ`` held (vector q)."""
    for i in range(n):
        s = t + i * h
        a1 = accel(s, q, v, tau)
        v_mid = v + 0.5 * h * a1
        a2 = accel(s + 0.5 * h, q + 0.5 * h * v, v_mid, tau)
        q, v = q + h * v_mid, v + h * a2
    return q, v


def euler_hold(accel: Callable, t: float, q, v, tau, h: float, n: int, semi: bool = False):
    """``n`` explicit (or, ``semi``, semi-implicit) Euler steps with ``τ`` held."""
    for i in range(n):
        a = accel(t + i * h, q, v, tau)
        if semi:
            v = v + h * a
            q = q + h * v
        else:
            q, v = q + h * v, v + h * a
    return q, v


def _independent_run(example: int, duration: float, T: float = 1e-3, sub: int = 10) -> dict:
    n = int(round(duration / T)) + 1
    q, v = Q0.copy(), np.zeros(2)
    theta = THETA_HAT_E0.copy()
    out = {k: np.zeros((n, w)) for k, w in (("q", 2), ("S", 2), ("tau", 2), ("theta", 3))}
    out["t"] = T * np.arange(n)

    def accel(s, qq, vv, tau):
        return section5_accel(example, qq, vv, tau, s)

    for k in range(n):
        t = k * T
        tau, rate, S = section5_control(example, t, q, v, theta)
        out["q"][k], out["S"][k], out["tau"][k], out["theta"][k] = q, S, tau, theta
        q, v = rk4_hold(accel, t, q, v, tau, T / sub, sub)
        theta = theta + T * rate
    return out


@lru_cache(maxsize=8)
def independent_run(example: int, duration: float = 6.0) -> dict:
    """Section V by hand (cached per process; do not modify the arrays)."""
    return _independent_run(example, duration)


@lru_cache(maxsize=4)
def paper_run(example: int):
    """``rasmc.paper.run_example(example)`` for 6 s (cached per process; do not modify).

    With the fixed-step RK4 (10 steps a period) that :func:`independent_run` reproduces;
    the default ``integrator="auto"`` is checked against it in test_paper_independent.py
    and against a fine reference in test_integration_accuracy.py.
    """
    from rasmc.paper import run_example

    return run_example(example, figures=False, integrator="rk4", substeps=10)


@lru_cache(maxsize=1)
def computed_torque_paper_run():
    """Computed torque with the paper's wrong initial model on Example 1, 6 s (cached)."""
    from rasmc.paper import computed_torque_baseline, paper_plant
    from rasmc.simulation import simulate
    from rasmc.trajectories import Constant

    ctrl = computed_torque_baseline(1, exact=False)
    return simulate(ctrl, paper_plant(1), Constant([0, 0]), 6.0, q0=Q0, v0=np.zeros(2))


def reaching_time_of(t, S, phi, tolerance: float = 0.0) -> float:
    """Time after which ``|s_i| ≤ φ_i (1 + tolerance)`` holds to the end (written anew)."""
    out = np.any(np.abs(S) > phi * (1 + tolerance), axis=1)
    if not out.any():
        return float(t[0])
    last = int(np.nonzero(out)[0].max())
    return float("inf") if last == len(t) - 1 else float(t[last + 1])


def tail_max_error(q, t, window=(5.0, 6.0)) -> np.ndarray:
    """Largest ``|q_i|`` (= ``|e_i|`` for ``q_d ≡ 0``) over the window."""
    w = (t >= window[0] - 1e-12) & (t <= window[1] + 1e-12)
    return np.max(np.abs(q[w]), axis=0)


# ------------------------------------------------------------------- the assertions
def assert_matches_independent(res, ref: dict) -> None:
    """rasmc and the independent Section V agree sample by sample.

    Same arithmetic in another order: measured 1e-15 rad. The tolerances are five orders
    above it; a Coulomb sgn flip of a velocity at rest would show as a jump far above them.
    """
    n = len(ref["t"])
    assert res.q.shape == ref["q"].shape, (res.q.shape, ref["q"].shape)
    assert np.max(np.abs(res.q[:n] - ref["q"])) < 1e-10, "q differs from the independent run"
    assert np.max(np.abs(res.theta_hat - ref["theta"])) < 1e-10, "θ̂_E differs"
    assert np.max(np.abs(res.tau - ref["tau"])) < 1e-9, "τ differs from the independent run"


def assert_boundary_layer_claims(res, ref: dict, *, t_stay: float = 3.0, tol: float = 0.02):
    """Section IV's claims on the boundary-layer law, against the independent run.

    1. S reaches the layer and stays: ``|s_i| ≤ φ (1 + tol)`` for every sample with
       ``t ≥ t_stay`` (half the run). ``tol = 2 %``: sampled at 1 kHz with a zero-order hold,
       ``s`` moves about ``|ṡ| T`` (a few 1e-3) between samples.
    2. The time after which S stays (computed on the *independent* run's S) is the one
       rasmc reports, to one sample, and it is before ``t_stay``.
    3. Inside the layer ``ė = −c e + s`` with ``|s| ≤ φ``, so from the reaching time ``t_r``
       on, ``|e_i(t)| ≤ φ/c + |e_i(t_r)| e^{−c (t − t_r)}`` (with the same ``tol``); in
       particular the tail error is inside ``φ/c``.
    4. The precision (largest ``|e_i|`` over 5–6 s) is the independent run's, to 1e-9 rad.
    """
    phi, c = PHI, C_S
    after = res.t >= t_stay - 1e-12
    worst = float(np.max(np.abs(res.S[after]))) / phi
    assert worst <= 1 + tol, f"|s|/φ reaches {worst:.3f} after t = {t_stay} s"
    t_r_ref = reaching_time_of(ref["t"], ref["S"], phi, tol)
    t_r = res.reaching_time(phi, tolerance=tol)
    assert t_r < t_stay, f"S stays in the layer only from {t_r} s"
    assert abs(t_r - t_r_ref) <= 1.5e-3, f"reaching time {t_r} s, independent {t_r_ref} s"
    k_r = int(np.searchsorted(res.t, t_r - 1e-12))
    e_r = np.abs(res.e[k_r])
    envelope = phi / c * (1 + tol) + e_r * np.exp(-c * (res.t[k_r:] - t_r))[:, None]
    excess = float(np.max(np.abs(res.e[k_r:]) - envelope))
    assert excess <= 0, f"|e| leaves φ/c + |e(t_r)| e^(−c t) by {excess:.3g} rad"
    tail = res.t >= 5.0 - 1e-12
    assert np.all(np.abs(res.e[tail]) <= phi / c), "tail error outside φ/c"
    ours = tail_max_error(res.q, res.t)
    theirs = tail_max_error(ref["q"], ref["t"])
    assert np.allclose(ours, theirs, atol=1e-9), (ours, theirs)


def lyapunov_of(res, mass_matrix: Callable, gamma_inv: np.ndarray, phi=None) -> np.ndarray:
    """``½ S_φᵀ M S_φ + ½ θ̃ᵀ Γ⁻¹ θ̃`` from the log, with ``M = mass_matrix(q)`` (eqs. 13, 26)."""
    S = res.S if phi is None else res.S - phi * np.clip(res.S / phi, -1, 1)
    th = res.theta_hat - res.theta_true
    W = np.array([0.5 * s @ mass_matrix(q) @ s for s, q in zip(S, res.q, strict=True)])
    return W + 0.5 * np.einsum("ki,ij,kj->k", th, gamma_inv, th)


def assert_lyapunov_logged_with_plant_model(res, mass_matrix, gamma_inv, phi=None) -> None:
    """The logged ``V`` (sign form) or ``V_φ`` is the one of the plant's own ``M``."""
    mine = lyapunov_of(res, mass_matrix, gamma_inv, phi)
    logged = res.V if phi is None else res.V_phi
    err = float(np.max(np.abs(mine - logged)))
    assert err <= 1e-9 * max(1.0, float(np.max(np.abs(mine)))), f"logged V differs by {err:.3g}"


def sampling_bound(res, mass_matrix, gamma_inv, phi=None, coulomb=None) -> np.ndarray:
    r"""Per-step rise of ``V_φ`` that the sampling allows, ``b_k = O(T²)``.

    Over ``[t_k, t_{k+1}]`` the torque and ``θ̂`` are held. Expanding ``V_φ`` to second
    order in the step, with ``Δx = x_{k+1} − x_k`` and ``Δ²S_φ = ΔS_{φ,k} − ΔS_{φ,k−1}``:

    .. math::

        ΔV_φ = T\,\dot V_φ(t_k) + ½ ΔS_φ^T M ΔS_φ + ½ Δ\hat θ^T Γ^{-1} Δ\hat θ
               + ½ S_φ^T M Δ^2 S_φ + O(T^3)

    and the continuous-time analysis gives ``V̇_φ(t_k) ≤ −Σ δ_i |s_{φ,i}| ≤ 0`` at the sample
    instant (the law is exact there). So ``ΔV_φ ≤ b_k``, with
    ``b_k = ½ ΔS_φᵀ M ΔS_φ + ½ Δθ̂ᵀ Γ⁻¹ Δθ̂ + ½ |S_φᵀ M Δ²S_φ|`` (each term ``O(T²)``), up to
    the ``O(T³)`` rest and the change of ``M`` over the step; the test allows ``3 b_k``.

    One more term is first order, and the test adds it: when a velocity ``q̇_i`` changes
    sign inside the step, the plant's Coulomb torque flips while the held torque still
    compensates the old sign, a mismatch of up to ``2 ξ̄_i`` (``ξ̄``: ``coulomb``, an upper
    bound of the true ``ξ``) for part of the step: ``b_k += 2 T Σ_{flipped i} ξ̄_i |s_{φ,i}|``.
    """
    S = res.S if phi is None else res.S - phi * np.clip(res.S / phi, -1, 1)
    dS = np.diff(S, axis=0)
    d2S = np.zeros_like(dS)
    d2S[1:] = dS[1:] - dS[:-1]
    dth = np.diff(res.theta_hat, axis=0)
    b = np.empty(len(dS))
    for k in range(len(dS)):
        M = mass_matrix(res.q[k])
        b[k] = 0.5 * dS[k] @ M @ dS[k] + 0.5 * abs(S[k] @ M @ d2S[k])
    b += 0.5 * np.einsum("ki,ij,kj->k", dth, gamma_inv, dth)
    if coulomb is not None:
        T = float(res.t[1] - res.t[0])
        flipped = np.sign(res.v[:-1]) != np.sign(res.v[1:])
        b += 2.0 * T * np.sum(flipped * np.asarray(coulomb) * np.abs(S[:-1]), axis=1)
    return b


def assert_lyapunov_non_increasing(
    res,
    mass_matrix,
    gamma_inv,
    phi=None,
    *,
    coulomb=None,
    factor: float = 3.0,
    total: float = 1e-4,
) -> None:
    """Eq. (22)/(27) sampled: every rise of ``V_φ`` is within ``factor · b_k`` of
    :func:`sampling_bound`, and all rises together are below ``total · V_φ(0)``."""
    V = res.V if phi is None else res.V_phi
    dV = np.diff(V)
    b = sampling_bound(res, mass_matrix, gamma_inv, phi, coulomb)
    excess = dV - factor * b - 1e-12
    k = int(np.argmax(excess))
    assert excess[k] <= 0, (
        f"V rises by {dV[k]:.3g} at t = {res.t[k]:.4f} s; the sampling allows {factor * b[k]:.3g}"
    )
    rises = float(np.sum(dV[dV > 0]))
    assert rises <= total * V[0], f"V rises by {rises:.3g} in total; V(0) = {V[0]:.3g}"


def replay_error(
    res, accel: Callable, substeps: int, control_period: float, integrator: str = "rk4"
) -> float:
    """Largest ``|q − q_replay|`` when each step is replayed from the logged state with the
    logged ``tau_applied`` held, by :func:`rk4_hold` (:func:`midpoint_hold` for ``"rk2"``,
    :func:`euler_hold` for ``"euler"`` / ``"semi_implicit_euler"``) on ``accel(t, q, v, τ)``.

    For ``nq == nv`` only (vector configurations)."""
    h = control_period / substeps
    worst = 0.0
    for k in range(res.n_steps - 1):
        args = (accel, res.t[k], res.q[k], res.v[k], res.tau_applied[k], h, substeps)
        if integrator == "rk4":
            q, v = rk4_hold(*args)
        elif integrator == "rk2":
            q, v = midpoint_hold(*args)
        else:
            q, v = euler_hold(*args, semi=integrator == "semi_implicit_euler")
        worst = max(worst, float(np.max(np.abs(q - res.q[k + 1]))))
        worst = max(worst, float(np.max(np.abs(v - res.v[k + 1]))) * control_period)
    return worst


def pinocchio_accel(model: pin.Model) -> Callable:
    """``aba(q, v, τ − damping v − friction sgn v)`` from Pinocchio directly (no disturbance)."""
    data = model.createData()
    damping, friction = np.array(model.damping), np.array(model.friction)

    def accel(t, q, v, tau):
        return pin.aba(model, data, q, v, tau - damping * v - friction * np.sign(v))

    return accel


def assert_plant_applies_the_saturated_torque(res, accel, effort, substeps, period) -> None:
    """The plant moved under ``tau_applied`` (replayed independently) and that is
    ``clip(tau, ±effort)``; the log marks exactly the clipped samples."""
    np.testing.assert_array_equal(res.tau_applied, np.clip(res.tau, -effort, effort))
    np.testing.assert_array_equal(res.saturated, res.tau_applied != res.tau)
    err = replay_error(res, accel, substeps, period, res.scenario["integrator"])
    assert err < 1e-9, f"the plant did not move under tau_applied: replay differs by {err:.3g}"


def assert_measurement_noise(res, noise_q: float, noise_v: float) -> None:
    """The controller saw ``q + n_q``, ``v + n_v`` with the stated standard deviations."""
    for name, measured, true, sigma in (
        ("q", res.q_measured, res.q, noise_q),
        ("v", res.v_measured, res.v, noise_v),
    ):
        std = float(np.std(measured - true))
        assert 0.8 * sigma <= std <= 1.2 * sigma, f"{name} noise std {std:.3g}, expected {sigma}"
    # what the controller computed from: its errors are the measured ones
    np.testing.assert_allclose(res.e_dot, res.v_measured - res.v_d, atol=1e-15)
    np.testing.assert_allclose(res.e, res.q_measured - res.q_d, atol=1e-15)


def assert_bounds_cover(partition, robot) -> None:
    """The robust bounds are real: a plant inside them passes ``bounds_hold``, one outside
    breaks at least one.

    Inside: viscous +0.4 and Coulomb +0.8 on every joint (bounds ≥ 0.5 and 1.0), every link
    whose parameters are robust 20 % heavier (bounds 30 % + floor). Outside: viscous +0.6,
    Coulomb +1.2 and 50 % heavier."""
    estimated_link = robot.body_name(robot.model.njoints - 1)
    for scale, dv, dc, ok in ((1.2, 0.4, 0.8, True), (1.5, 0.6, 1.2, False)):
        plant = robot.with_friction(damping=robot.damping + dv, friction=robot.friction + dc)
        model = plant.model
        for j in range(1, model.njoints):
            if plant.body_name(j) == estimated_link:
                continue
            body = model.inertias[j]
            model.inertias[j] = pin.Inertia(scale * body.mass, body.lever, scale * body.inertia)
        holds = np.asarray(partition.bounds_hold(plant))
        if ok:
            assert holds.all(), f"{robot.name}: bounds fail for {np.flatnonzero(~holds)}"
        else:
            assert not holds.all(), f"{robot.name}: bounds hold for a plant outside them"
