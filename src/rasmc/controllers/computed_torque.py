r"""Computed-torque control with a (nominal) model: the paper's first point of comparison.

.. math::

    τ = \hat M(q)\,(a_d − K_d \dot e − K_p e) + \hat C(q, v)\,v + \hat G(q) + \hat F(v)

With the exact model and no disturbance the closed loop is ``ë + K_d ė + K_p e = 0``
(exact tracking); with a wrong model it is not (Section I of the paper).
"""

from __future__ import annotations

import numpy as np

from rasmc.controllers.base import ModelPD
from rasmc.parameters import Parameterization
from rasmc.robot import Robot

__all__ = ["ComputedTorque"]


class ComputedTorque(ModelPD):
    """Computed torque (inverse dynamics) with PD feedback on the error.

    The model is either a :class:`Robot` (its ``rnea`` plus its URDF friction) or a
    parameterisation with parameter values, e.g. the adaptive controller's initial
    estimates ``[θ̂_E(0); θ̂_R]`` — see :meth:`from_parameters`.

    Args:
        robot: The model used for the inverse dynamics.
        kp: Proportional gains ``K_p = diag(kp)`` [1/s²], scalar or ``(nv,)``, > 0.
        kd: Derivative gains ``K_d = diag(kd)`` [1/s], scalar or ``(nv,)``, > 0.
        include_friction: Add the model's ``F̂(v)`` (URDF friction) to the torque.
    """

    name = "computed_torque"

    def __init__(self, robot: Robot, *, kp=9.0, kd=6.0, include_friction: bool = True) -> None:
        super().__init__(robot, kp=kp, kd=kd)
        self.include_friction = include_friction

    @classmethod
    def from_parameters(
        cls, parameterization: Parameterization, theta: np.ndarray, *, kp=9.0, kd=6.0
    ) -> ComputedTorque:
        """Computed torque whose model is ``Y_user(q, v, a) θ`` (friction included)."""
        out = cls(parameterization.regressor.robot, kp=kp, kd=kd)
        out._use_parameters(parameterization, theta)
        return out

    def compute_torque(self, t, q, v, q_d, v_d, a_d):
        """``τ = model(q, v, a_d − K_d ė − K_p e)``."""
        e, e_dot = self._errors(q, v, q_d, v_d)
        a_cmd = a_d - self.kd * e_dot - self.kp * e
        if self._parameterization is not None:
            tau = self._parameterization.evaluate(q, v, a_cmd) @ self._theta
        else:
            tau = self.robot.inverse_dynamics(q, v, a_cmd)
            if self.include_friction:
                tau = tau + self.robot.friction_torque(v)
        return self._logged(tau, e, e_dot)
