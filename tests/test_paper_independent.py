"""Section V re-implemented from the paper alone, compared with rasmc sample by sample.

The re-implementation (``claims.independent_run``) uses neither Pinocchio nor rasmc's
controller, regressor or simulator. The arm is the paper's analytic model with the corrected
G (from tests/helpers.py), the law is eqs. (23)–(25) written out by hand for α, β, γ, and the
plant is integrated with a hand-written RK4. It uses the same discretisation as rasmc's
documented one (a 1 kHz controller with zero-order hold, 10 RK4 steps per period,
forward-Euler adaptation), so the two must agree to round-off growth.
"""

from __future__ import annotations

import numpy as np
import pytest

from claims import assert_matches_independent, independent_run, paper_run, section5_accel
from helpers import paper_C, paper_F, paper_G, paper_M


@pytest.mark.parametrize("example", [1, 2])
def test_rasmc_matches_an_independent_implementation_sample_by_sample(example):
    assert_matches_independent(paper_run(example).result, independent_run(example))


def test_the_scalar_plant_is_the_analytic_model():
    """``claims.section5_accel`` (scalars, for speed) is ``M⁻¹(τ + d − C v − G − F)`` of
    helpers.py, and the hand law's feed-forward with e = 0 is that model's inverse."""
    rng = np.random.default_rng(4)
    for _ in range(20):
        q, v, tau = rng.uniform(-3, 3, 2), rng.normal(size=2), rng.normal(scale=5, size=2)
        for example, t in ((1, 0.5), (2, 1.0), (2, 3.5)):
            d = 0.0 if example == 1 else 0.5 * np.sin(0.25 * t) + (0.5 * v if t >= 3 else 0)
            rhs = tau + d - paper_C(q, v) @ v - paper_G(q) - paper_F(v)
            expected = np.linalg.solve(paper_M(q), rhs)
            np.testing.assert_allclose(section5_accel(example, q, v, tau, t), expected, atol=1e-12)


@pytest.mark.parametrize("example", [1, 2])
def test_first_half_second_matches_the_independent_implementation(example):
    """The same comparison over 0.4 s (fast: the mutation-testing subset runs it)."""
    from rasmc.paper import run_example

    ours = run_example(example, figures=False, duration=0.4, integrator="rk4", substeps=10)
    assert_matches_independent(ours.result, independent_run(example, 0.4))


@pytest.mark.parametrize("example", [1, 2])
def test_default_integration_stays_within_the_contract_of_the_independent_run(example):
    """The default plant integration ("auto": RK4 one step a period, Coulomb sign changes
    located by halving, 10x finer steps while a joint chatters) against the hand-written RK4
    at 10 steps a period.

    Until joint 1 sticks (Example 1: t = 1.52 s, held by friction until the controller's
    torque jumps) the two agree within the simulator's 1e-4 rad contract. After a stick the
    release time is not fixed by the integration: fine references (RK4 at 40-160 steps a
    period, 12-16 halvings) leave it between 1.531 and 1.542 s and differ by up to 8e-4 rad
    afterwards, so the whole run and its tail precision are held to 1e-3 rad.
    """
    from rasmc.paper import run_example

    ours = run_example(example, figures=False).result
    assert ours.scenario["integrator"] == "rk4" and ours.scenario["substeps"] == 1
    ref = independent_run(example)
    before = ref["t"] < 1.5
    assert np.max(np.abs(ours.q[before] - ref["q"][before])) < 1e-4
    assert np.max(np.abs(ours.q - ref["q"])) < 1e-3
    tail = ref["t"] >= 5.0
    precision = np.max(np.abs(ours.q[tail]), axis=0)
    assert np.allclose(precision, np.max(np.abs(ref["q"][tail]), axis=0), atol=1e-3)


def test_a_true_friction_outside_the_proofs_bounds_is_said():
    import warnings

    from rasmc.paper import FRICTION_CHOICES, paper_plant

    with pytest.warns(UserWarning, match=r"xi1, xi2 outside theta_hat_R"):
        paper_plant(1, [0.6, 0.4, 5.0, 5.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the README's choices lie within θ̂_R ± A
        for friction in FRICTION_CHOICES.values():
            paper_plant(1, friction)
