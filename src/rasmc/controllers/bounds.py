r"""Bounds used by the switching gain of eq. (21): Coriolis entries and disturbances.

The robust gain needs ``f_ij(q, v) ≥ |C_ij(q, v)|`` for the *true* plant and
``|d_i| ≤ d¹_i + d²_i |q_i| + d³_i |q̇_i|`` (Assumption A2, eq. (9)). Neither can be
computed from the nominal model alone in general; each class states what it guarantees.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from rasmc._validation import as_vector
from rasmc.exceptions import ConfigurationError, ShapeError
from rasmc.robot import Robot

__all__ = [
    "CoriolisBound",
    "DisturbanceBound",
    "NominalCoriolisBound",
    "PaperTwoLinkCoriolisBound",
    "ZeroCoriolisBound",
]


class CoriolisBound(ABC):
    """Entry-wise bound ``F(q, v)`` with ``F_ij ≥ |C_ij(q, v)|``, shape ``(nv, nv)``."""

    @abstractmethod
    def __call__(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The bound matrix at ``(q, v)``, shape ``(nv, nv)`` [N·m·s]."""

    def to_dict(self) -> dict:
        """JSON-serialisable description."""
        return {"type": type(self).__name__}

    def velocity_tensor(self) -> np.ndarray | None:
        """``B`` (nv, nv, nv) if the bound is ``F_ij = |Σ_l B_ijl v_l|``, else ``None``.

        The compiled step of :class:`~rasmc.controllers.RobustAdaptiveSMC` evaluates such a
        bound itself; any other bound is called from Python at each step.
        """
        return None


class PaperTwoLinkCoriolisBound(CoriolisBound):
    """The paper's bound for the two-link arm (Section V), ``η̄ = 1`` there.

    ``f11 = η̄|q̇2|``, ``f12 = η̄|q̇1 + q̇2|``, ``f21 = η̄|q̇1|``, ``f22 = 0``.

    Guarantee: ``|C_ij| ≤ f_ij`` whenever ``η̄ ≥ m2 r1 r2`` (true value 0.4 for the
    paper's arm, so ``η̄ = 1`` holds with margin 2.5×).
    """

    def __init__(self, eta_bar: float = 1.0) -> None:
        if not eta_bar >= 0:
            raise ConfigurationError(f"eta_bar must be >= 0 (a bound on m2 r1 r2), got {eta_bar}.")
        self.eta_bar = float(eta_bar)

    def __call__(self, q, v):
        e = self.eta_bar
        return np.array([[e * abs(v[1]), e * abs(v[0] + v[1])], [e * abs(v[0]), 0.0]])

    def velocity_tensor(self) -> np.ndarray | None:
        if type(self).__call__ is not PaperTwoLinkCoriolisBound.__call__:
            return None  # a subclass with its own formula
        B = np.zeros((2, 2, 2))
        B[0, 0, 1] = B[0, 1, 0] = B[0, 1, 1] = B[1, 0, 0] = self.eta_bar
        return B

    def to_dict(self) -> dict:
        return {"type": type(self).__name__, "eta_bar": self.eta_bar}


class NominalCoriolisBound(CoriolisBound):
    """A general bound for any URDF: the nominal ``|Ĉ(q, v)|`` scaled by a margin.

    ``F = (1 + margin) |Ĉ(q, v)| + floor · ‖v‖``, with ``Ĉ`` from
    ``pinocchio.computeCoriolisMatrix`` on the controller's nominal model.

    Guarantee: none in general. It holds when the true Coriolis matrix is within
    ``(1 + margin)`` of the nominal one entry-wise (plus the floor), e.g. when each true
    inertial parameter that enters ``C`` is at most ``(1 + margin)`` times its nominal value
    and of the same sign. A payload that the nominal model lacks adds Coriolis terms the
    nominal ``Ĉ`` may not have at all: the ``floor`` term covers such entries up to
    ``floor · ‖v‖``. The paper's proof needs the bound; in practice the ``δ`` term and the
    boundary layer tolerate small violations, and the simulator's logged Lyapunov function
    shows when they matter.
    """

    def __init__(self, robot: Robot, margin: float = 0.5, floor: float = 0.0) -> None:
        if not margin >= 0 or not floor >= 0:
            raise ConfigurationError(
                f"margin and floor must be >= 0; got margin={margin}, floor={floor}."
            )
        self.robot = robot
        self.margin = float(margin)
        self.floor = float(floor)
        self._data = robot.model.createData()

    def __call__(self, q, v):
        C = pin.computeCoriolisMatrix(self.robot.model, self._data, q, v)
        F = (1.0 + self.margin) * np.abs(C)
        if self.floor:
            F += self.floor * float(np.linalg.norm(v))
        return F

    def to_dict(self) -> dict:
        return {"type": type(self).__name__, "margin": self.margin, "floor": self.floor}


class ZeroCoriolisBound(CoriolisBound):
    """``F = 0``: drop the Coriolis term of eq. (21) (no guarantee; for comparisons)."""

    def __init__(self, nv: int) -> None:
        self.nv = int(nv)

    def __call__(self, q, v):
        return np.zeros((self.nv, self.nv))

    def to_dict(self) -> dict:
        return {"type": type(self).__name__, "nv": self.nv}


class DisturbanceBound:
    """Piecewise-constant bounds ``(d¹, d², d³)`` of Assumption A2, eq. (9).

    ``|d_i(t, q, q̇)| ≤ d¹_i + d²_i |q_i| + d³_i |q̇_i|``. Each segment starts at its time
    and lasts until the next one (the paper's Example 2 switches ``d³`` at 3 s).

    Args:
        segments: ``[(t_start, d1, d2, d3), ...]`` with increasing ``t_start``; each ``d``
            a scalar or shape ``(nv,)``, all non-negative.
        nv: Number of joints.
    """

    def __init__(self, segments: Sequence[tuple], nv: int) -> None:
        if not segments:
            segments = [(0.0, 0.0, 0.0, 0.0)]
        self.nv = int(nv)
        self.times = np.array([float(s[0]) for s in segments])
        if np.any(np.diff(self.times) <= 0):
            raise ConfigurationError(
                f"Disturbance-bound segments must start at increasing times; got {self.times}."
            )
        self.values = []
        for k, seg in enumerate(segments):
            if len(seg) != 4:
                raise ConfigurationError(
                    f"Segment {k} of the disturbance bound must be (t_start, d1, d2, d3); "
                    f"got {seg}."
                )
            ds = []
            for name, d in zip(("d1", "d2", "d3"), seg[1:], strict=True):
                arr = as_vector(
                    d,
                    self.nv,
                    f"Disturbance bound {name} of segment {k} (eq. (9))",
                    sign="non-negative",
                )
                ds.append(arr)
            self.values.append(tuple(ds))
        first = self.values[0]
        simple = len(self.values) == 1 and not (np.any(first[1]) or np.any(first[2]))
        self._constant_d1 = first[0] if simple else None

    @property
    def constant_d1(self) -> np.ndarray | None:
        """``d¹`` when the bound is that constant (one segment, ``d² = d³ = 0``), else None."""
        return self._constant_d1

    @classmethod
    def constant(cls, nv: int, d1=0.0, d2=0.0, d3=0.0) -> DisturbanceBound:
        """The same bound at all times."""
        return cls([(0.0, d1, d2, d3)], nv)

    @classmethod
    def zero(cls, nv: int) -> DisturbanceBound:
        """No disturbance expected."""
        return cls.constant(nv)

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(d¹, d², d³)`` in force at time ``t``, each ``(nv,)``."""
        if len(self.values) == 1:
            return self.values[0]
        k = max(int(np.searchsorted(self.times, t, side="right")) - 1, 0)
        return self.values[k]

    def __call__(self, t: float, q_coord: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The bound ``d¹ + d²|q| + d³|q̇|``, shape ``(nv,)`` [N·m]."""
        d1, d2, d3 = self.at(t)
        if q_coord.shape != (self.nv,):
            raise ShapeError(f"q has shape {q_coord.shape}; the bound is for {self.nv} joints.")
        return d1 + d2 * np.abs(q_coord) + d3 * np.abs(v)

    def to_dict(self) -> dict:
        return {
            "segments": [
                [float(t), *[d.tolist() for d in ds]]
                for t, ds in zip(self.times, self.values, strict=True)
            ]
        }
