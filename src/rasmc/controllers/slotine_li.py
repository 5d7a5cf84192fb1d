r"""Slotine–Li adaptive control: the better-known sibling of the paper's law (a baseline).

.. math::

    v_r = v_d − C_s e,\quad a_r = a_d − C_s \dot e,\quad S = v − v_r = \dot e + C_s e\\
    τ = Y_{SL}(q, v, v_r, a_r)\,[\hat θ_E; \hat θ_R] − K_D S,\qquad
    \dot{\hat θ}_E = −Γ\,Y_{SL,E}^T S

with ``Y_SL θ = M a_r + C(q, v) v_r + G + F(v)``. The ``C S`` term cancels through the skew
symmetry of ``Ṁ − 2C``, so no Coriolis bound and no switching term are needed: with exact
robust parameters and no disturbance, ``V = ½ SᵀM S + ½ θ̃ᵀΓ⁻¹θ̃`` has
``V̇ = −Sᵀ K_D S``. Sampled like :class:`RobustAdaptiveSMC` (zero-order hold,
forward-Euler adaptation).
"""

from __future__ import annotations

import numpy as np

from rasmc._validation import as_vector
from rasmc.controllers.adaptive import AdaptiveController
from rasmc.controllers.base import ControlStep
from rasmc.parameters import Partition

__all__ = ["SlotineLi"]


class SlotineLi(AdaptiveController):
    """Slotine–Li adaptive controller on a partition (``θ_R`` held at its nominal value).

    Args:
        partition: The split of a parameterisation of the nominal robot.
        c: ``C_s = diag(c)`` > 0 [1/s].
        kd: ``K_D = diag(kd)`` > 0 [N·m·s/rad].
        gamma: ``Γ``: scalar, ``(L,)`` or ``(L, L)`` symmetric positive definite.
        theta_hat_E0: ``θ̂_E(0)``, shape ``(L,)``.
    """

    name = "slotine_li"

    def __init__(self, partition: Partition, *, c, kd, gamma, theta_hat_E0) -> None:
        super().__init__(partition, c=c, gamma=gamma, theta_hat_E0=theta_hat_E0)
        self.kd = as_vector(kd, self.robot.nv, "kd (the damping gains K_D)", sign="positive")
        self.phi = None  # no boundary layer: the simulator logs V of eq. (13) form

    def compute_torque(self, t, q, v, q_d, v_d, a_d):
        theta_E = self._advance(t)
        e, e_dot = self._errors(q, v, q_d, v_d)
        S = e_dot + self.c * e
        v_r = v_d - self.c * e
        a_r = a_d - self.c * e_dot
        Y = self.partition._evaluate_joint(q, v, a_r, v_r)
        Y_E = Y[:, : theta_E.shape[0]]
        tau = Y @ np.concatenate((theta_E, self.theta_hat_R))  # Y_E θ̂_E + Y_R θ̂_R
        tau -= self.kd * S
        self._set_rate(Y_E, S)
        self.last_step = ControlStep(tau, e, e_dot, S, theta_E.copy(), np.zeros(len(S)))
        return tau

    def to_dict(self) -> dict:
        return {
            "type": type(self).__name__,
            "c": self.c.tolist(),
            "kd": self.kd.tolist(),
            "gamma": self.gamma.tolist(),
            "theta_hat_E0": self.theta_hat_E0.tolist(),
            "partition": self.partition.to_dict(),
        }
