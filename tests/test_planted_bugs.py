"""Regression cases: each bug a review planted in the core must fail a real test.

Every case builds a run (or a controller) with one deliberate bug, then calls the *same*
assertion function that the real test calls, and expects it to fail; each also checks that
the assertion passes on the clean run, so the failure is the bug's. The bugs are planted
through seams that survive a rewrite of the simulator's internals:

- a bug in what the simulator *logs* (the Lyapunov function, the applied torque) is planted
  by rewriting the clean run's log exactly as the bugged simulator would have written it
  (``dataclasses.replace`` on the result);
- a bug in the law is planted through the controller's public construction (a
  ``ZeroCoriolisBound``, zero bounds ``A``, a disturbance bound without its d² term) or one
  tiny subclass (:class:`_AdaptsOnS`, the only use of private names, isolated there).
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pinocchio as pin
import pytest

import rasmc
from claims import (
    PHI,
    THETA_HAT_E0,
    assert_boundary_layer_claims,
    assert_bounds_cover,
    assert_lyapunov_logged_with_plant_model,
    assert_lyapunov_non_increasing,
    assert_matches_independent,
    assert_measurement_noise,
    assert_plant_applies_the_saturated_torque,
    independent_run,
    lyapunov_of,
    paper_run,
    section5_accel,
)
from helpers import paper_M
from rasmc.controllers import (
    DisturbanceBound,
    PaperTwoLinkCoriolisBound,
    RobustAdaptiveSMC,
    ZeroCoriolisBound,
)
from rasmc.paper import paper_controller, paper_partition, paper_plant
from rasmc.parameters import Partition
from rasmc.partitions import estimate_links
from rasmc.simulation import Plant, simulate
from rasmc.trajectories import Constant
from test_controller import assert_law_matches_hand_computation, controller_with_disturbance_bound
from test_simulation import saturating_run

Q0 = np.deg2rad([60.0, -60.0])
GAMMA_INV = np.eye(3) / 0.05


def _example1(controller, duration: float = 6.0):
    return simulate(controller, paper_plant(1), Constant([0, 0]), duration, q0=Q0, v0=[0, 0])


def _paper_gains(**overrides):
    kw = dict(
        c=3.0,
        gamma=0.05,
        delta=2.0,
        theta_hat_E0=THETA_HAT_E0,
        phi=PHI,
        coriolis_bound=PaperTwoLinkCoriolisBound(1.0),
    )
    kw.update(overrides)
    return kw


# --------------------------------------------- the plant integrates tau, not tau_applied
def test_plant_integrating_the_unclipped_torque_fails_the_saturation_test():
    clean = saturating_run()
    accel = _accel1
    assert_plant_applies_the_saturated_torque(clean, accel, 5.0, substeps=10, period=1e-3)
    # The bug: the plant moves under τ, the log still shows clip(τ). That log is the run of
    # a non-saturating plant with its tau_applied and saturated columns rewritten.
    free = saturating_run(saturate=False)
    clipped = np.clip(free.tau, -5.0, 5.0)
    bugged = dataclasses.replace(free, tau_applied=clipped, saturated=clipped != free.tau)
    with pytest.raises(AssertionError, match="did not move under tau_applied"):
        assert_plant_applies_the_saturated_torque(bugged, accel, 5.0, substeps=10, period=1e-3)


def _accel1(t, q, v, tau):
    return section5_accel(1, q, v, tau, t)


# ------------------------------------------------ V computed with the nominal M
@pytest.fixture(scope="module")
def loaded_run():
    """Example 1's controller on the arm with a 0.3 kg tip load it does not know (1 s)."""
    plant_robot = rasmc.load_robot("two_link").copy()
    j2 = plant_robot.model.getJointId("joint2")
    plant_robot.model.inertias[j2] = plant_robot.model.inertias[j2] + pin.Inertia(
        0.3, np.array([0.8, 0.0, 0.0]), np.zeros((3, 3))
    )
    return simulate(paper_controller(1), Plant(plant_robot), Constant([0, 0]), 1.0, q0=Q0)


def test_lyapunov_with_the_nominal_mass_matrix_fails(loaded_run):
    loaded_M = functools.partial(paper_M, m2=0.8)
    assert_lyapunov_logged_with_plant_model(loaded_run, loaded_M, GAMMA_INV, phi=PHI)
    bugged = dataclasses.replace(
        loaded_run,
        V=lyapunov_of(loaded_run, paper_M, GAMMA_INV),
        V_phi=lyapunov_of(loaded_run, paper_M, GAMMA_INV, phi=PHI),
    )
    with pytest.raises(AssertionError, match="logged V differs"):
        assert_lyapunov_logged_with_plant_model(bugged, loaded_M, GAMMA_INV, phi=PHI)


# ------------------------------------- the Coriolis term dropped from eq. (21)
@pytest.mark.slow
def test_dropping_the_coriolis_term_fails_the_boundary_layer_claims():
    """A ZeroCoriolisBound in place of the paper's η̄ = 1 bound: V_φ rises beyond the
    sampling's bound (eq. (27) test), S stays in the layer later than the independent
    Section V run (boundary-layer test), and the runs differ sample by sample."""
    bugged = _example1(
        RobustAdaptiveSMC(paper_partition(), **_paper_gains(coriolis_bound=ZeroCoriolisBound(2)))
    )
    ref = independent_run(1)
    assert_boundary_layer_claims(paper_run(1).result, ref)
    assert_lyapunov_non_increasing(paper_run(1).result, paper_M, GAMMA_INV, phi=PHI)
    with pytest.raises(AssertionError, match="V rises"):
        assert_lyapunov_non_increasing(bugged, paper_M, GAMMA_INV, phi=PHI)
    with pytest.raises(AssertionError, match="reaching time"):
        assert_boundary_layer_claims(bugged, ref)
    with pytest.raises(AssertionError):
        assert_matches_independent(bugged, ref)


# ---------------------------------------- adaptation driven by S instead of S_φ
class _AdaptsOnS(RobustAdaptiveSMC):
    """PLANTED BUG: eq. (12)'s S drives the adaptation in the boundary-layer form, in place
    of eq. (25)'s S_φ. Seam: ``AdaptiveController._set_rate(Y_E, S)`` and
    ``Controller._errors`` (the only private names this module uses; retarget them here
    if the controller's internals change)."""

    def compute_torque(self, t, q, v, q_d, v_d, a_d):
        e, e_dot = self._errors(q, v, q_d, v_d)
        self._S_now = e_dot + self.c * e
        return super().compute_torque(t, q, v, q_d, v_d, a_d)

    def _set_rate(self, Y_E, S):
        super()._set_rate(Y_E, self._S_now)


@pytest.mark.slow
def test_adapting_on_S_instead_of_S_phi_fails_the_boundary_layer_claims():
    """Eq. (12)'s S in the boundary-layer law: θ̂ moves while S_φ = 0, so V_φ rises far
    beyond the sampling's bound (eq. (27) test); the boundary-layer test fails too."""
    bugged = _example1(_AdaptsOnS(paper_partition(), **_paper_gains()))
    assert not np.allclose(bugged.theta_hat, paper_run(1).result.theta_hat, atol=1e-3)
    ref = independent_run(1)
    with pytest.raises(AssertionError, match="V rises"):
        assert_lyapunov_non_increasing(bugged, paper_M, GAMMA_INV, phi=PHI)
    with pytest.raises(AssertionError, match="reaching time"):
        assert_boundary_layer_claims(bugged, ref)
    with pytest.raises(AssertionError):
        assert_matches_independent(bugged, ref)


# ---------------------------------------------------------- the robust bounds A = 0
def test_zero_robust_bounds_fail_the_partition_test():
    robot = rasmc.load_robot("panda", locked_joints=["panda_finger_joint1", "panda_finger_joint2"])
    assert_bounds_cover(estimate_links(robot, -1), robot)
    zero = estimate_links(
        robot,
        -1,
        relative_uncertainty=0.0,
        absolute_floor=0.0,
        viscous_bound=0.0,
        coulomb_bound=0.0,
    )
    assert np.all(zero.robust_bound == 0) and np.all(zero.bounds_hold(robot))  # the tautology
    with pytest.raises(AssertionError, match="bounds fail"):
        assert_bounds_cover(zero, robot)


@pytest.mark.parametrize("phi", [None, 0.5])
def test_zero_robust_bounds_fail_the_hand_law(phi):
    par = paper_partition()
    zero = Partition(
        par.parameterization,
        par.estimated,
        par.robust,
        robust_nominal=par.robust_nominal,
        robust_bound=np.zeros(par.n_robust),
    )
    assert_law_matches_hand_computation(paper_controller(1, phi=phi), phi)
    with pytest.raises(AssertionError):
        assert_law_matches_hand_computation(RobustAdaptiveSMC(zero, **_paper_gains(phi=phi)), phi)


# ------------------------------------------------------ the d²·|q| term of eq. (9)
class _NoD2(DisturbanceBound):
    """PLANTED BUG: eq. (9)'s bound without its d²|q_i| term."""

    def __call__(self, t, q_coord, v):
        d1, _, d3 = self.at(t)
        return d1 + d3 * np.abs(v)


@pytest.mark.parametrize("phi", [None, 0.5])
def test_dropping_the_d2_term_fails_the_gain_test(phi):
    d = (0.7, 1.3, 0.4)
    good = controller_with_disturbance_bound(phi, DisturbanceBound.constant(2, *d))
    assert_law_matches_hand_computation(good, phi, d)
    bugged = controller_with_disturbance_bound(phi, _NoD2.constant(2, *d))
    with pytest.raises(AssertionError):
        assert_law_matches_hand_computation(bugged, phi, d)


# ----------------------------------------------------- velocity noise ignored
def test_ignoring_velocity_noise_fails_the_noise_test():
    robot = rasmc.load_robot("two_link")

    def run(noise_v):
        plant = Plant(robot.copy(), noise_q=1e-3, noise_v=noise_v, noise_seed=7)
        return simulate(paper_controller(1), plant, Constant([0, 0]), 0.2, q0=Q0, v0=[0, 0])

    clean = run(1e-2)
    assert_measurement_noise(clean, 1e-3, 1e-2)
    # the bug, twice: the noise is not drawn at all (the run of a plant with noise_v = 0) ...
    with pytest.raises(AssertionError, match="v noise std"):
        assert_measurement_noise(run(0.0), 1e-3, 1e-2)
    # ... or it is logged but the controller is handed the true v
    blind = dataclasses.replace(clean, e_dot=clean.v - clean.v_d)
    with pytest.raises(AssertionError):
        assert_measurement_noise(blind, 1e-3, 1e-2)
