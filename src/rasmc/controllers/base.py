"""The controller interface: time, measured state and reference in, joint torque out."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from rasmc._validation import as_vector
from rasmc.exceptions import ShapeError
from rasmc.robot import Robot

__all__ = ["ControlStep", "Controller", "ModelPD"]


@dataclass(frozen=True)
class ControlStep:
    """What a controller computed at one step (logged by the simulator).

    Attributes:
        tau: Commanded joint torque, shape ``(nv,)`` [N·m].
        e: Position error ``q ⊖ q_d``, shape ``(nv,)`` [rad].
        e_dot: Velocity error ``v − v_d``, shape ``(nv,)`` [rad/s].
        S: Sliding variable ``ė + C_s e`` (eq. (8)), shape ``(nv,)`` [rad/s]; zeros for
            controllers without one.
        theta_hat: The estimate ``θ̂_E`` used for ``tau``, shape ``(L,)``; empty if none.
        gain: Switching gains ``k_i`` (eq. (21)/(24)), shape ``(nv,)``; zeros if none.
    """

    tau: np.ndarray
    e: np.ndarray
    e_dot: np.ndarray
    S: np.ndarray
    theta_hat: np.ndarray
    gain: np.ndarray


class Controller(ABC):
    """A joint-torque controller for one robot model (the *nominal* one).

    Subclasses implement :meth:`compute_torque`; adaptive state lives inside the object
    and is advanced by each call. :meth:`reset` returns to the initial state.
    """

    #: Short name used in tables and file names.
    name: str = "controller"

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.last_step: ControlStep | None = None

    @abstractmethod
    def compute_torque(
        self,
        t: float,
        q: np.ndarray,
        v: np.ndarray,
        q_d: np.ndarray,
        v_d: np.ndarray,
        a_d: np.ndarray,
    ) -> np.ndarray:
        """Joint torque at time ``t`` [s] for the measured ``q`` ``(nq,)``, ``v`` ``(nv,)``.

        ``q_d, v_d, a_d`` are the reference in joint coordinates, each ``(nv,)``.
        Returns ``τ``, shape ``(nv,)`` [N·m], and sets :attr:`last_step`.
        """

    def reset(self) -> None:
        """Forget the adaptive state (back to the initial estimates)."""
        self.last_step = None

    @property
    def theta_hat(self) -> np.ndarray:
        """Current parameter estimate ``θ̂_E``, shape ``(L,)`` (empty if not adaptive)."""
        return np.zeros(0)

    @property
    def estimated_names(self) -> tuple[str, ...]:
        """Names of the estimated parameters (empty if not adaptive)."""
        return ()

    def to_dict(self) -> dict:
        """JSON-serialisable description of the controller and its gains."""
        return {"type": type(self).__name__}

    # ------------------------------------------------------------------ helpers
    def _errors(self, q, v, q_d, v_d) -> tuple[np.ndarray, np.ndarray]:
        robot = self.robot
        q = np.asarray(q, float)
        v = np.asarray(v, float)
        if q.shape != (robot.nq,) or v.shape != (robot.nv,):
            raise ShapeError(
                f"{self.name}: q must be ({robot.nq},) and v ({robot.nv},); "
                f"got {q.shape} and {v.shape}."
            )
        q_d, v_d = np.ascontiguousarray(q_d, float), np.ascontiguousarray(v_d, float)
        if q_d.shape != (robot.nv,) or v_d.shape != (robot.nv,):  # not broadcast
            raise ShapeError(
                f"{self.name}: q_d and v_d must be ({robot.nv},) (joint coordinates); "
                f"got {q_d.shape} and {v_d.shape}."
            )
        if not robot.has_continuous_joints:
            return q - q_d, v - v_d
        return robot.difference(robot.configuration(q_d), q), v - v_d


class ModelPD(Controller):
    """PD gains on the error and a model: what computed torque and PD + gravity share.

    The model is the robot itself, or a parameterisation with values (:meth:`_use_parameters`).

    Args:
        robot: The model.
        kp, kd: The gains ``K_p = diag(kp)``, ``K_d = diag(kd)`` > 0, scalar or ``(nv,)``;
            ``kp_name``, ``kd_name`` name them in errors.
    """

    def __init__(self, robot: Robot, *, kp, kd, kp_name: str = "kp", kd_name: str = "kd"):
        super().__init__(robot)
        self.kp = as_vector(kp, robot.nv, kp_name, sign="positive")
        self.kd = as_vector(kd, robot.nv, kd_name, sign="positive")
        self._parameterization = None
        self._theta: np.ndarray | None = None

    def _use_parameters(self, parameterization, theta) -> None:
        """Take the model as ``Y_user(q, v, a) θ`` of ``parameterization`` (checked size)."""
        theta = np.asarray(theta, float).reshape(-1)
        if theta.shape != (parameterization.size,):
            raise ShapeError(
                f"theta has {theta.size} values; the parameterisation has {parameterization.size}."
            )
        self._parameterization = parameterization
        self._theta = theta

    def _logged(self, tau, e, e_dot) -> np.ndarray:
        """Set :attr:`last_step` for ``tau`` (no sliding variable, estimate or gain)."""
        zeros = np.zeros(self.robot.nv)
        self.last_step = ControlStep(tau, e, e_dot, zeros, np.zeros(0), zeros)
        return tau

    def to_dict(self) -> dict:
        return {
            "type": type(self).__name__,
            "kp": self.kp.tolist(),
            "kd": self.kd.tolist(),
            "model": "parameters" if self._parameterization is not None else "robot",
            "theta": None if self._theta is None else self._theta.tolist(),
        }
