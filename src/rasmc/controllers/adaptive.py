"""What adaptive controllers on a partition share: ``θ̂_E``, ``Γ`` and the sampled update."""

from __future__ import annotations

import numpy as np

from rasmc._validation import as_vector
from rasmc.controllers.base import Controller
from rasmc.exceptions import ConfigurationError, ShapeError
from rasmc.parameters import Partition

__all__ = ["AdaptiveController", "gamma_matrix"]


def gamma_matrix(gamma, L: int) -> np.ndarray:
    """``Γ`` from a scalar, an ``(L,)`` diagonal or an ``(L, L)`` matrix, checked SPD."""
    try:
        G = np.asarray(gamma, float)
    except (TypeError, ValueError):
        raise ConfigurationError(
            f"Gamma must be a positive number, a list of {L} positive numbers or an {L}×{L} "
            f"symmetric positive definite matrix (eq. (12)); got {gamma!r}."
        ) from None
    if G.ndim == 0 or (G.ndim == 1 and G.size == L):
        G = np.diag(np.broadcast_to(G, (L,)).astype(float))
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


class AdaptiveController(Controller):
    """A controller that estimates ``θ_E`` of a :class:`Partition` on line.

    The estimate is held between sampling instants and advanced by forward Euler:
    ``θ̂_{k+1} = θ̂_k + (t_{k+1} − t_k) θ̂'_k``, the rate set by the previous step
    (:meth:`_advance` at the start of a step, :meth:`_set_rate` at its end).

    Args:
        partition: The split of a parameterisation of the nominal robot.
        c: Sliding-surface gains ``C_s = diag(c)`` > 0 [1/s], scalar or ``(nv,)``.
        gamma: ``Γ``: scalar, ``(L,)`` or ``(L, L)`` symmetric positive definite.
        theta_hat_E0: ``θ̂_E(0)``, shape ``(L,)``.
        adapt: ``False`` freezes ``θ̂_E`` at ``θ̂_E(0)``.
    """

    def __init__(self, partition: Partition, *, c, gamma, theta_hat_E0, adapt: bool = True):
        robot = partition.parameterization.regressor.robot
        super().__init__(robot)
        L = partition.n_estimated
        self.partition = partition
        self.c = as_vector(c, robot.nv, "c (the sliding-surface gains C_s)", sign="positive")
        self.gamma = gamma_matrix(gamma, L)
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
        self.adapt = bool(adapt)
        self.reset()

    def reset(self) -> None:
        """Back to ``θ̂_E(0)``."""
        super().reset()
        self._theta_hat = self.theta_hat_E0.copy()
        self._rate = np.zeros_like(self._theta_hat)
        self._t_prev: float | None = None
        self._gamma_seen = None
        self._gamma_diag: np.ndarray | None = None

    @property
    def theta_hat(self) -> np.ndarray:
        """Current ``θ̂_E``, shape ``(L,)`` (a copy)."""
        return self._theta_hat.copy()

    @property
    def estimated_names(self) -> tuple[str, ...]:
        return self.partition.estimated

    def _advance(self, t: float) -> np.ndarray:
        """Move ``θ̂_E`` to time ``t`` (forward Euler) and return it."""
        if self._t_prev is not None and self.adapt:
            self._theta_hat = self._theta_hat + (t - self._t_prev) * self._rate
        self._t_prev = float(t)
        return self._theta_hat

    def _set_rate(self, Y_E: np.ndarray, S: np.ndarray) -> None:
        """``θ̂_E' = −Γ Y_Eᵀ S`` (eq. (12); eq. (25) with ``S_φ``), used by the next step."""
        g = self.gamma
        if g is not self._gamma_seen:  # Γ diagonal: a product with its diagonal
            self._gamma_seen = g
            diag = np.diagonal(g)
            self._gamma_diag = diag.copy() if np.array_equal(g, np.diag(diag)) else None
        y = S @ Y_E  # = Y_Eᵀ S
        self._rate = -(self._gamma_diag * y) if self._gamma_diag is not None else -(g @ y)
