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
from rasmc.controllers.base import Controller, ControlStep
from rasmc.controllers.bounds import CoriolisBound, DisturbanceBound, NominalCoriolisBound
from rasmc.exceptions import ConfigurationError, ShapeError
from rasmc.parameters import Partition

__all__ = ["RobustAdaptiveSMC", "sat"]


def sat(x: np.ndarray) -> np.ndarray:
    """The saturation of Section IV: ``clip(x, −1, 1)``."""
    return np.clip(x, -1.0, 1.0)


def _positive_vector(value, n: int, what: str) -> np.ndarray:
    return as_vector(value, n, what, sign="positive")


def _gamma_matrix(gamma, L: int) -> np.ndarray:
    G = np.asarray(gamma, float)
    if G.ndim == 0 or G.ndim == 1:
        G = np.diag(np.broadcast_to(G, (L,)).astype(float)) if G.ndim == 0 or G.size == L else G
    if G.shape != (L, L):
        raise ShapeError(
            f"Gamma must be a scalar, a vector ({L},) or a matrix ({L}, {L}) for the {L} "
            f"estimated parameters; got shape {np.asarray(gamma).shape}."
        )
    if not np.all(np.isfinite(G)) or not np.allclose(G, G.T, rtol=1e-12, atol=1e-14):
        raise ConfigurationError("Gamma must be a finite symmetric matrix (eq. (12)).")
    eig = np.linalg.eigvalsh(G) if L else np.ones(1)
    if np.any(eig <= 0):
        raise ConfigurationError(
            f"Gamma must be symmetric positive definite; its eigenvalues are {eig.tolist()}. "
            "Use e.g. gamma=0.05 (0.05·I) or a diagonal with positive entries."
        )
    return G


class RobustAdaptiveSMC(Controller):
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
    """

    name = "rasmc"

    def __init__(
        self,
        partition: Partition,
        *,
        c,
        gamma,
        delta,
        theta_hat_E0: Sequence[float] | np.ndarray,
        phi=None,
        coriolis_bound: CoriolisBound | None = None,
        disturbance_bound: DisturbanceBound | None = None,
        adapt: bool = True,
    ) -> None:
        robot = partition.parameterization.regressor.robot
        super().__init__(robot)
        n, L = robot.nv, partition.n_estimated
        self.partition = partition
        self.c = _positive_vector(c, n, "c (the sliding-surface gains C_s)")
        self.delta = _positive_vector(delta, n, "delta (the margins of eq. (21))")
        self.phi = None if phi is None else _positive_vector(phi, n, "phi (boundary layer)")
        self.gamma = _gamma_matrix(gamma, L)
        th0 = np.asarray(theta_hat_E0, float).reshape(-1)
        if th0.shape != (L,):
            raise ShapeError(
                f"theta_hat_E0 has {th0.size} values; the estimated group "
                f"{list(partition.estimated)} has {L}."
            )
        if not np.all(np.isfinite(th0)):
            raise ConfigurationError(f"theta_hat_E0 must be finite; got {th0.tolist()}.")
        self.theta_hat_E0 = th0
        self.theta_hat_R = partition.robust_nominal.copy()
        self.A = partition.robust_bound.copy()
        self.coriolis_bound = coriolis_bound or NominalCoriolisBound(robot, margin=0.5)
        self.disturbance_bound = disturbance_bound or DisturbanceBound.zero(n)
        if self.disturbance_bound.nv != n:
            raise ShapeError(
                f"The disturbance bound is for {self.disturbance_bound.nv} joints; "
                f"the robot has {n}."
            )
        self.adapt = bool(adapt)
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Back to ``θ̂_E(0)``."""
        super().reset()
        self._theta_hat = self.theta_hat_E0.copy()
        self._rate = np.zeros_like(self._theta_hat)
        self._t_prev: float | None = None

    @property
    def theta_hat(self) -> np.ndarray:
        """Current ``θ̂_E``, shape ``(L,)`` (a copy)."""
        return self._theta_hat.copy()

    @property
    def estimated_names(self) -> tuple[str, ...]:
        return self.partition.estimated

    @property
    def boundary_layer(self) -> bool:
        """Whether the saturated form (eqs. (23)–(25)) is used."""
        return self.phi is not None

    # ---------------------------------------------------------------- the law
    def compute_torque(self, t, q, v, q_d, v_d, a_d):
        """The torque of eq. (10)/(23) at ``t``; also advances ``θ̂_E`` (forward Euler)."""
        if self._t_prev is not None and self.adapt:
            self._theta_hat = self._theta_hat + (t - self._t_prev) * self._rate
        self._t_prev = float(t)
        theta_E = self._theta_hat

        e, e_dot = self._errors(q, v, q_d, v_d)
        S = e_dot + self.c * e  # eq. (8)
        a_r = a_d - self.c * e_dot  # so that M Ṡ = τ + d − Y(q, v, a_r) θ (eq. (17))
        Y_E, Y_R = self.partition.evaluate(q, v, a_r)
        if self.phi is None:
            switch = np.sign(S)  # eq. (11)
            S_adapt = S  # eq. (12)
        else:
            switch = sat(S / self.phi)  # eq. (24)
            S_adapt = S - self.phi * switch  # S_φ, eq. (25)
        q_coord = self.robot.coordinates(q) if self.robot.has_continuous_joints else q
        k = (
            np.abs(Y_R) @ self.A  # Σ_j |Y_R,ij| A_j
            + self.coriolis_bound(q, v) @ np.abs(S_adapt)  # Σ_j f_ij |s_j| (|s_φ,j|)
            + self.disturbance_bound(t, q_coord, v)  # d¹ + d²|q_i| + d³|q̇_i|
            + self.delta
        )  # eq. (21) / (24)
        tau = Y_E @ theta_E + Y_R @ self.theta_hat_R - k * switch  # eq. (10) / (23)
        self._rate = -self.gamma @ (Y_E.T @ S_adapt)  # eq. (12) / (25)
        self.last_step = ControlStep(tau, e, e_dot, S, theta_E.copy(), k)
        return tau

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
        }

    def __repr__(self) -> str:
        form = "sign" if self.phi is None else "boundary layer"
        return f"RobustAdaptiveSMC({self.robot.name!r}, {form}, L={self.partition.n_estimated})"
