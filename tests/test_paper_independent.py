"""Section V re-implemented from the paper alone, compared with rasmc sample by sample.

This file uses neither Pinocchio nor rasmc's controller, regressor or simulator. The arm is
the paper's analytic model with the corrected G (from tests/helpers.py), the law is eqs.
(23)–(25) written out by hand for α, β, γ, and the plant is integrated with a hand-written
RK4. It uses the same discretisation as rasmc's documented one (a 1 kHz controller with
zero-order hold, 10 RK4 steps per period, forward-Euler adaptation), so the two must agree
to round-off growth.
"""

from __future__ import annotations

import numpy as np
import pytest

from helpers import paper_C, paper_F, paper_G, paper_M, paper_Y_E, paper_Y_R
from rasmc.paper import run_example


def plant_accel(q, v, tau, d):
    rhs = tau + d - paper_C(q, v) @ v - paper_G(q) - paper_F(v)
    return np.linalg.solve(paper_M(q), rhs)


def disturbance(example, t, v):
    if example == 1:
        return np.zeros(2)
    return 0.5 * np.sin(0.25 * t) + (0.5 * v if t >= 3.0 else 0.0)


def control(example, t, q, v, theta):
    c, gamma, delta, phi = 3.0, 0.05, 2.0, 0.5
    th_R, A = np.array([0.5, 0.5, 1.0, 1.0]), np.array([0.3, 0.3, 0.5, 0.5])
    e, ed = q, v  # q_d = v_d = a_d = 0
    S = ed + c * e
    ar = -c * ed
    Y_E, Y_R = paper_Y_E(q, v, ar), paper_Y_R(v)
    sat = np.clip(S / phi, -1, 1)
    S_phi = S - phi * sat
    f = np.array([[abs(v[1]), abs(v[0] + v[1])], [abs(v[0]), 0.0]])  # η̄ = 1
    d1 = 1.0 if example == 2 else 0.0
    d3 = 0.5 if (example == 2 and t >= 3.0) else 0.0
    k = np.abs(Y_R) @ A + f @ np.abs(S_phi) + d1 + d3 * np.abs(v) + delta
    tau = Y_E @ theta + Y_R @ th_R - k * sat
    rate = -gamma * Y_E.T @ S_phi
    return tau, rate, S


def independent_run(example, duration=6.0, T=1e-3, sub=10):
    n = int(round(duration / T)) + 1
    q, v = np.deg2rad([60.0, -60.0]), np.zeros(2)
    theta = np.array([0.72, 0.25, 0.32])
    out = {"q": np.zeros((n, 2)), "tau": np.zeros((n, 2)), "theta": np.zeros((n, 3))}
    h = T / sub
    for k in range(n):
        t = k * T
        tau, rate, _ = control(example, t, q, v, theta)
        out["q"][k], out["tau"][k], out["theta"][k] = q, tau, theta
        for i in range(sub):
            s = t + i * h

            def f(qq, vv, ss, tau=tau):
                return vv, plant_accel(qq, vv, tau, disturbance(example, ss, vv))

            k1q, k1v = f(q, v, s)
            k2q, k2v = f(q + 0.5 * h * k1q, v + 0.5 * h * k1v, s + 0.5 * h)
            k3q, k3v = f(q + 0.5 * h * k2q, v + 0.5 * h * k2v, s + 0.5 * h)
            k4q, k4v = f(q + h * k3q, v + h * k3v, s + h)
            q = q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
            v = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        theta = theta + T * rate
    return out


@pytest.mark.parametrize("example", [1, 2])
def test_rasmc_matches_an_independent_implementation_sample_by_sample(example):
    duration = 6.0
    # The fixed-step RK4 (10 steps a period) that the hand-written reference also uses.
    ours = run_example(
        example, figures=False, duration=duration, integrator="rk4", substeps=10
    ).result
    ref = independent_run(example, duration)
    assert ours.q.shape == ref["q"].shape
    # Same arithmetic in another order: the runs agree to round-off (measured 1e-15 rad).
    # The margin of five orders of magnitude covers a sign flip of a velocity at rest
    # (Coulomb's sgn), which would show as a jump far above it.
    assert np.max(np.abs(ours.q - ref["q"])) < 1e-10
    assert np.max(np.abs(ours.theta_hat - ref["theta"])) < 1e-10
    assert np.max(np.abs(ours.tau - ref["tau"])) < 1e-9
