r"""PD control with gravity compensation on the nominal model: the simplest baseline.

.. math::

    τ = \hat G(q) − K_p e − K_d \dot e,\qquad e = q ⊖ q_d,\ \dot e = v − v_d

With the exact gravity and a constant reference, ``V = ½ \dot eᵀ M \dot e + ½ eᵀ K_p e``
has ``V̇ = −\dot eᵀ (K_d + F_v) \dot e`` (up to Coulomb friction), so the arm settles at
the reference; a wrong ``Ĝ`` leaves a steady error ``≈ K_p^{-1} (G − Ĝ)``, and a moving
reference a lag, because nothing feeds the desired acceleration forward.
"""

from __future__ import annotations

import numpy as np

from rasmc.controllers.base import ModelPD
from rasmc.parameters import Parameterization
from rasmc.robot import Robot

__all__ = ["PDGravity"]


class PDGravity(ModelPD):
    """PD feedback on the error plus the nominal model's gravity torque ``Ĝ(q)``.

    The gravity model is either a :class:`Robot` (its ``gravity(q)``) or a
    parameterisation with parameter values, ``Ĝ(q) = Y_user(q, 0, 0) θ`` (see
    :meth:`from_parameters`), e.g. the adaptive controller's initial estimates.

    Args:
        robot: The model whose gravity is compensated.
        kp: Stiffness ``K_p = diag(kp)`` > 0 [N·m/rad], scalar or ``(nv,)``.
        kd: Damping ``K_d = diag(kd)`` > 0 [N·m·s/rad], scalar or ``(nv,)``.
    """

    name = "pd_gravity"

    def __init__(self, robot: Robot, *, kp, kd) -> None:
        super().__init__(
            robot, kp=kp, kd=kd, kp_name="kp (the stiffness K_p)", kd_name="kd (the damping K_d)"
        )

    @classmethod
    def from_parameters(
        cls, parameterization: Parameterization, theta: np.ndarray, *, kp, kd
    ) -> PDGravity:
        """PD + gravity whose gravity model is ``Y_user(q, 0, 0) θ``."""
        out = cls(parameterization.regressor.robot, kp=kp, kd=kd)
        out._use_parameters(parameterization, theta)
        return out

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """The model's gravity torque ``Ĝ(q)`` [N·m], shape ``(nv,)``."""
        if self._parameterization is None:
            return self.robot.gravity(q)
        zeros = np.zeros(self.robot.nv)
        # Y(q, 0, 0) θ: M·0 + C·0 + G + F(0) = G (viscous 0, Coulomb sgn(0) = 0).
        return self._parameterization.evaluate(q, zeros, zeros) @ self._theta

    def compute_torque(self, t, q, v, q_d, v_d, a_d):
        """``τ = Ĝ(q) − K_p e − K_d ė``."""
        e, e_dot = self._errors(q, v, q_d, v_d)
        tau = self.gravity(np.asarray(q, float)) - self.kp * e - self.kd * e_dot
        return self._logged(tau, e, e_dot)
