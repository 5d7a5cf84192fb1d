r"""The paper's robust adaptive sliding-mode controller (eqs. (10)–(12), (21), (23)–(25)).

.. math::

    S &= \dot e + C_s e, \qquad a_r = a_d - C_s \dot e                      && (8)\\
    τ &= Y_E(q, v, a_r)\,\hat θ_E + Y_R(q, v, a_r)\,\hat θ_R + Δτ            && (10)\\
    Δτ_i &= -k_i\,\mathrm{sgn}(s_i)\ \text{ or }\ -k_i\,\mathrm{sat}(s_i/φ_i)   && (11),(24)\\
    \dot{\hat θ}_E &= -Γ\,Y_E^T S \ \text{ or }\ -Γ\,Y_E^T S_φ                 && (12),(25)\\
    k_i &= \sum_j |Y_{R,ij}| A_j + \sum_j f_{ij}(q, v)\,|s_j| \text{ (or } |s_{φ,j}|)
          + d^1_i + d^2_i |q_i| + d^3_i |\dot q_i| + δ_i                  && (21),(24)

with ``S_φ = S − φ ⊙ sat(S/φ)``. ``Y(q, v, a_r)`` is the full regressor at the reference
acceleration, so ``Y θ = M a_r + C v + G + F`` (the paper's ``Y(q, q̇, q̈_d)``, eq. (17)).

**Digital implementation.** The controller runs at the sampling instants ``t_k``; ``θ̂_E``
is held between them and advanced by forward Euler, ``θ̂_{k+1} = θ̂_k + (t_{k+1} − t_k)\,
\dot{\hat θ}_k``, the rate computed at ``t_k``. The torque at ``t_k`` uses ``θ̂_k``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rasmc._validation import as_vector
from rasmc.controllers.adaptive import AdaptiveController
from rasmc.controllers.base import ControlStep
from rasmc.controllers.bounds import CoriolisBound, DisturbanceBound, NominalCoriolisBound
from rasmc.exceptions import ConfigurationError, ShapeError
from rasmc.parameters import Partition

__all__ = ["RobustAdaptiveSMC", "sat"]


def sat(x: np.ndarray) -> np.ndarray:
    """The saturation of Section IV: ``clip(x, −1, 1)``."""
    return np.clip(x, -1.0, 1.0)


class RobustAdaptiveSMC(AdaptiveController):
    """Robust adaptive sliding-mode control for any URDF and any partition.

    Args:
        partition: The split ``θ = [θ_E; θ_R]`` of a parameterisation of the *nominal*
            robot; it carries ``θ̂_R`` and the bounds ``A``.
        c: Sliding-surface gains ``C_s = diag(c)`` (eq. (8)), scalar or ``(nv,)``, > 0 [1/s].
        gamma: Adaptation gain ``Γ`` (eq. (12)): scalar, ``(L,)`` or ``(L, L)`` SPD.
        delta: Margins ``δ_i > 0`` of eq. (21), scalar or ``(nv,)`` [N·m].
        theta_hat_E0: Initial estimate ``θ̂_E(0)``, shape ``(L,)``.
        phi: Boundary-layer thickness ``φ_i > 0`` (eqs. (23)–(25)), scalar or ``(nv,)``
            [rad/s]; ``None`` for the sign form (eqs. (10)–(12)).
        coriolis_bound: ``f_ij`` of eq. (21). Default: :class:`NominalCoriolisBound` of the
            nominal robot with margin 0.5 (see its guarantee).
        disturbance_bound: ``(d¹, d², d³)`` of eq. (9). Default: zero.
        adapt: Set ``False`` to freeze ``θ̂_E`` (robust, non-adaptive variant).
        reference: The reference the run follows; used to design missing gains and to
            check given ones. Default: the robot's reference posture, at rest.
        duration: How long the reference is followed [s] (for the design/check).
        control_period: The sampling period ``T`` the run uses [s].
        precision: Target ``|e_i|`` [rad] of the design (:func:`rasmc.design.design`).
        check_gains: For given gains: ``"warn"`` (default), ``"raise"``/``True``
            (:class:`~rasmc.exceptions.GainDesignError` naming the joint, the limit and
            the value) or ``False``.

    With none of ``c``, ``gamma``, ``delta`` and ``phi`` given, every gain is designed
    from the nominal model by :func:`rasmc.design.design` (boundary-layer form) and kept in
    :attr:`design`, whose ``table()`` gives the reasons. ``theta_hat_E0`` defaults to the
    nominal values.
    """

    name = "rasmc"

    def __init__(
        self,
        partition: Partition,
        *,
        c=None,
        gamma=None,
        delta=None,
        theta_hat_E0: Sequence[float] | np.ndarray | None = None,
        phi=None,
        coriolis_bound: CoriolisBound | None = None,
        disturbance_bound: DisturbanceBound | None = None,
        adapt: bool = True,
        reference=None,
        duration: float | None = None,
        control_period: float = 1e-3,
        precision: float | None = None,
        check_gains: bool | str = "warn",
    ) -> None:
        given = [k for k, x in (("c", c), ("gamma", gamma), ("delta", delta)) if x is not None]
        if theta_hat_E0 is None:
            theta_hat_E0 = partition.true_values(
                partition.parameterization.regressor.robot, check=False
            )[0]
        self.design = None
        if not given and phi is None:
            from rasmc.design import design

            robot0 = partition.parameterization.regressor.robot
            if reference is None:
                from rasmc.trajectories import Constant

                reference = Constant(robot0.reference_coordinates)
            self.design = design(
                partition,
                reference,
                duration=duration,
                control_period=control_period,
                precision=precision,
                theta_hat_E0=theta_hat_E0,
            )
            c, gamma, delta, phi = (
                self.design.c,
                self.design.gamma,
                self.design.delta,
                self.design.phi,
            )
            if coriolis_bound is None:
                coriolis_bound = self.design.coriolis_bound(robot0)
        elif len(given) < 3:
            missing = sorted({"c", "gamma", "delta"} - set(given))
            raise ConfigurationError(
                f"Give all of c, gamma and delta, or none (then they are designed from the "
                f"model, with phi): {', '.join(missing)} missing."
            )
        super().__init__(partition, c=c, gamma=gamma, theta_hat_E0=theta_hat_E0, adapt=adapt)
        robot, n = self.robot, self.robot.nv
        self.delta = as_vector(delta, n, "delta (the margins of eq. (21))", sign="positive")
        self.phi = (
            None if phi is None else as_vector(phi, n, "phi (boundary layer)", sign="positive")
        )
        self.A = partition.robust_bound.copy()
        self.coriolis_bound = coriolis_bound or NominalCoriolisBound(robot, margin=0.5)
        self.disturbance_bound = disturbance_bound or DisturbanceBound.zero(n)
        if self.disturbance_bound.nv != n:
            raise ShapeError(
                f"The disturbance bound is for {self.disturbance_bound.nv} joints; "
                f"the robot has {n}."
            )
        self.gain_limits = []
        if self.design is None and check_gains and self.phi is not None:
            from rasmc.design import check_gains as _check

            action = check_gains if isinstance(check_gains, str) else "raise"
            self.gain_limits = _check(
                partition,
                c=self.c,
                phi=self.phi,
                delta=self.delta,
                gamma=self.gamma,
                reference=reference,
                duration=duration,
                control_period=control_period,
                action=action,
            )

    @property
    def boundary_layer(self) -> bool:
        """Whether the saturated form (eqs. (23)–(25)) is used."""
        return self.phi is not None

    # ---------------------------------------------------------------- the law
    def compute_torque(self, t, q, v, q_d, v_d, a_d):
        """The torque of eq. (10)/(23) at ``t``; also advances ``θ̂_E`` (forward Euler)."""
        theta_E = self._advance(t)
        e, e_dot = self._errors(q, v, q_d, v_d)
        c = self.c
        S = e_dot + c * e  # eq. (8)
        a_r = a_d - c * e_dot  # so that M Ṡ = τ + d − Y(q, v, a_r) θ (eq. (17))
        # [Y_E Y_R] from one regressor call and one product (Y_E, Y_R are views of it).
        Y = self.partition._evaluate_joint(q, v, a_r)
        L = theta_E.shape[0]
        Y_E, Y_R = Y[:, :L], Y[:, L:]
        phi = self.phi
        if phi is None:
            switch = np.sign(S)  # eq. (11)
            S_adapt = S  # eq. (12)
        else:
            switch = S / phi  # sat(S/φ), eq. (24), clipped in place
            np.maximum(switch, -1.0, out=switch)
            np.minimum(switch, 1.0, out=switch)
            S_adapt = S - phi * switch  # S_φ, eq. (25)
        k = np.abs(Y_R) @ self.A  # Σ_j |Y_R,ij| A_j
        k += self.coriolis_bound(q, v) @ np.abs(S_adapt)  # Σ_j f_ij |s_j| (|s_φ,j|)
        k += self._disturbance_term(t, q, v)  # d¹ + d²|q_i| + d³|q̇_i|
        k += self.delta  # eq. (21) / (24)
        tau = Y @ np.concatenate((theta_E, self.theta_hat_R))  # Y_E θ̂_E + Y_R θ̂_R
        tau -= k * switch  # eq. (10) / (23)
        self._set_rate(Y_E, S_adapt)  # eq. (12) / (25)
        self.last_step = ControlStep(tau, e, e_dot, S, theta_E.copy(), k)
        return tau

    def _disturbance_term(self, t, q, v) -> np.ndarray:
        """``d¹ + d²|q| + d³|q̇|`` of eq. (9) (just ``d¹`` when ``d² = d³ = 0`` always)."""
        bound = self.disturbance_bound
        if bound.constant_d1 is not None:
            return bound.constant_d1
        q_coord = self.robot.coordinates(q) if self.robot.has_continuous_joints else q
        return bound(t, q_coord, v)

    def to_dict(self) -> dict:
        return {
            "type": type(self).__name__,
            "form": "boundary_layer" if self.phi is not None else "sign",
            "c": self.c.tolist(),
            "gamma": self.gamma.tolist(),
            "delta": self.delta.tolist(),
            "phi": None if self.phi is None else self.phi.tolist(),
            "theta_hat_E0": self.theta_hat_E0.tolist(),
            "adapt": self.adapt,
            "partition": self.partition.to_dict(),
            "coriolis_bound": self.coriolis_bound.to_dict(),
            "disturbance_bound": self.disturbance_bound.to_dict(),
            "designed": self.design is not None,
            **({"design": self.design.to_dict()} if self.design is not None else {}),
        }

    def __repr__(self) -> str:
        form = "sign" if self.phi is None else "boundary layer"
        return f"RobustAdaptiveSMC({self.robot.name!r}, {form}, L={self.partition.n_estimated})"
