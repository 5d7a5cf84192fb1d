r"""The full joint-torque regressor: rigid bodies, armature and friction, with named columns.

For every URDF, with ``θ = parameters()`` (the model's true values),

.. math::

    Y(q, v, a)\,θ = M(q) a + C(q, v) v + G(q) + F(v)
    = \mathrm{rnea}(q, v, a) + \mathrm{damping} ⊙ v + \mathrm{friction} ⊙ \mathrm{sgn}(v).

The rigid-body block is ``pinocchio.computeJointTorqueRegressor`` (10 columns per body,
``[m, m·cx, m·cy, m·cz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]``, inertia about the joint frame's
origin, expressed in the joint frame). Pinocchio's regressor leaves out what its own
``rnea`` adds (armature) and what real joints have (friction), so three columns per DoF
are appended: ``<joint>.armature`` (``a_i``), ``<joint>.viscous`` (``v_i``) and
``<joint>.coulomb`` (``sgn v_i``).

The paper's regressor ``Y(q, q̇, q̈_d)`` of eqs. (10)–(17) is this one evaluated at the
reference acceleration ``a_r = a_d − C_s ė``. The Slotine–Li form, ``M a + C(q, v) v_r + G + F``,
is :meth:`Regressor.evaluate` with ``v_ref``; it uses the polarisation identity

.. math::

    Y_{SL}(q, v, v_r, a) = Y(q, 0, a) + \tfrac14\,[Y(q, v + v_r, 0) − Y(q, v − v_r, 0)]

(exact, since Pinocchio's ``C`` comes from Christoffel symbols, symmetric in the two
velocity arguments), with the friction columns taken at the actual velocity ``v``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from rasmc.exceptions import ShapeError, UnknownParameterError
from rasmc.robot import Robot

__all__ = ["INERTIAL_FIELDS", "JOINT_FIELDS", "Regressor"]

#: Per-body column suffixes, in Pinocchio's ``Inertia.toDynamicParameters`` order.
INERTIAL_FIELDS = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
#: Per-DoF column suffixes appended to Pinocchio's regressor.
JOINT_FIELDS = ("armature", "viscous", "coulomb")


class Regressor:
    """The full regressor ``Y(q, v, a)`` of a :class:`~rasmc.robot.Robot`, shape ``(nv, p)``.

    ``p = 10·n_bodies + 3·nv``. Column ``k`` is named ``names[k]``: ``"<link>.<field>"`` for
    the rigid-body block (``link2.m``, ``link2.mcx``, ``link2.Iyy``, ...) and
    ``"<joint>.armature"``, ``"<joint>.viscous"``, ``"<joint>.coulomb"`` for the rest.

    Args:
        robot: The robot whose *structure* (kinematics) defines the regressor. The
            inertial values of ``robot`` only matter for :meth:`parameters`.
    """

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self._model = robot.model
        self._data = robot.model.createData()
        nb = robot.model.njoints - 1
        self.n_bodies = nb
        self.n_rigid = 10 * nb
        self.nv = robot.nv
        body_names = [robot.body_name(j) for j in range(1, robot.model.njoints)]
        names = [f"{b}.{f}" for b in body_names for f in INERTIAL_FIELDS]
        names += [f"{d}.{f}" for f in JOINT_FIELDS for d in robot.dof_names]
        self.names: tuple[str, ...] = tuple(names)
        self._index = {n: k for k, n in enumerate(self.names)}
        self._zeros = np.zeros(self.nv)
        # Work buffer of the hot path (:meth:`_evaluate_into`): the friction and armature
        # blocks are diagonal, so only their diagonals are written per call (flat indices).
        self._buf = np.zeros((self.nv, self.p))
        idx = np.arange(self.nv)
        self._flat_a = idx * self.p + self.n_rigid + idx
        self._flat_v = self._flat_a + self.nv
        self._flat_s = self._flat_a + 2 * self.nv

    @property
    def p(self) -> int:
        """Number of columns (full parameters)."""
        return len(self.names)

    def index(self, name: str) -> int:
        """Column index of the full parameter ``name``."""
        try:
            return self._index[name]
        except KeyError:
            raise UnknownParameterError(name, self.names) from None

    def evaluate(
        self,
        q: np.ndarray,
        v: np.ndarray,
        a: np.ndarray,
        v_ref: np.ndarray | None = None,
    ) -> np.ndarray:
        """The regressor at one state, shape ``(nv, p)``.

        Args:
            q: Configuration, shape ``(nq,)``.
            v: Joint velocity, shape ``(nv,)`` [rad/s].
            a: Acceleration, shape ``(nv,)`` [rad/s²] (``a_r`` in the paper's law).
            v_ref: If given, the Slotine–Li form ``M a + C(q, v) v_ref + G + F(v)``.

        Returns:
            ``Y`` such that ``Y @ θ`` is the joint torque [N·m], shape ``(nv, p)``.
        """
        q, v, a = self._check(q, v, a)
        if v_ref is not None:
            v_ref = np.asarray(v_ref, float)
            if v_ref.shape != (self.nv,):
                raise ShapeError(f"v_ref has shape {v_ref.shape}; it must be ({self.nv},).")
        return self._evaluate_into(q, v, a, v_ref).copy()

    def _evaluate_into(self, q, v, a, v_ref=None) -> np.ndarray:
        """:meth:`evaluate` without checks, into a work buffer overwritten by the next call.

        For the controllers' step (arrays of the right shapes); callers must not keep the
        result past their step.
        """
        m, d, out = self._model, self._data, self._buf
        k = self.n_rigid
        if v_ref is None:
            out[:, :k] = pin.computeJointTorqueRegressor(m, d, q, v, a)
        else:
            z = self._zeros
            # Polarisation identity (module docstring): exact for Christoffel-symbol C.
            y0 = pin.computeJointTorqueRegressor(m, d, q, z, a).copy()
            yp = pin.computeJointTorqueRegressor(m, d, q, v + v_ref, z).copy()
            ym = pin.computeJointTorqueRegressor(m, d, q, v - v_ref, z)
            yp -= ym
            yp *= 0.25
            yp += y0
            out[:, :k] = yp
        flat = out.reshape(-1)  # a view: the off-diagonal entries of these blocks stay 0
        flat[self._flat_a] = a
        flat[self._flat_v] = v
        flat[self._flat_s] = np.sign(v)
        return out

    __call__ = evaluate

    def parameters(self, robot: Robot | None = None) -> np.ndarray:
        """True parameter values of ``robot`` (default: the regressor's own), shape ``(p,)``.

        Rigid-body values come from Pinocchio's inertias (joint-frame dynamic parameters);
        armature, viscous and Coulomb values from the model's ``armature``, ``damping`` and
        ``friction`` (URDF ``<dynamics damping friction>``, SRDF rotor data).
        """
        robot = self.robot if robot is None else robot
        model = robot.model
        if model.njoints - 1 != self.n_bodies or model.nv != self.nv:
            raise ShapeError(
                f"{robot.name!r} has {model.njoints - 1} bodies and nv={model.nv}; this "
                f"regressor was built for {self.n_bodies} bodies and nv={self.nv}."
            )
        rigid = [model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)]
        return np.concatenate([*rigid, model.armature, model.damping, model.friction]).astype(float)

    def parameter_table(self, robot: Robot | None = None) -> list[tuple[str, float]]:
        """``(name, value)`` pairs of :meth:`parameters`."""
        return list(zip(self.names, self.parameters(robot).tolist(), strict=True))

    def torque(self, q, v, a, robot: Robot | None = None) -> np.ndarray:
        """``Y(q, v, a) @ parameters(robot)``, shape ``(nv,)`` [N·m]."""
        return self.evaluate(q, v, a) @ self.parameters(robot)

    def _check(self, q, v, a):
        q = np.asarray(q, float)
        v = np.asarray(v, float)
        a = np.asarray(a, float)
        if q.shape != (self._model.nq,) or v.shape != (self.nv,) or a.shape != (self.nv,):
            raise ShapeError(
                f"Regressor of {self.robot.name!r} needs q ({self._model.nq},), v ({self.nv},), "
                f"a ({self.nv},); got {q.shape}, {v.shape}, {a.shape}."
            )
        return q, v, a

    def __repr__(self) -> str:
        return f"Regressor({self.robot.name!r}, nv={self.nv}, p={self.p})"
