"""The typed result of a closed-loop run: named arrays, metrics, save and load.

One row per control step ``k`` (time ``t_k``): the state the controller measured, the
reference, the torque it computed from them and the estimate it used, plus quantities
only the simulator knows (the true state, the disturbance applied, the Lyapunov
function with the plant's true ``M`` and ``θ``).

On disk a result is a folder with ``result.npz`` (the arrays, under the names below) and
``scenario.json`` (everything needed to redo the run, including the plant's true viscous
and Coulomb friction per joint).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from rasmc.exceptions import ResultFormatError

__all__ = ["ARRAY_FIELDS", "SimulationResult", "load_result", "to_jsonable"]

#: Names of the arrays of a result (the keys of ``result.npz``), with their shapes.
ARRAY_FIELDS = {
    "t": "(N,) time of each control step [s]",
    "q": "(N, nq) true configuration at t_k",
    "v": "(N, nv) true joint velocity at t_k [rad/s]",
    "q_measured": "(N, nq) configuration the controller saw (with measurement noise)",
    "v_measured": "(N, nv) velocity the controller saw",
    "q_d": "(N, nq) desired configuration",
    "v_d": "(N, nv) desired velocity [rad/s]",
    "a_d": "(N, nv) desired acceleration [rad/s²]",
    "e": "(N, nv) position error q ⊖ q_d [rad] (as the controller computed it)",
    "e_dot": "(N, nv) velocity error v − v_d [rad/s]",
    "S": "(N, nv) sliding variable ė + C_s e [rad/s]",
    "tau": "(N, nv) torque computed by the controller [N·m]",
    "tau_applied": "(N, nv) torque applied after actuator saturation [N·m]",
    "gain": "(N, nv) switching gains k_i of eq. (21)/(24) [N·m]",
    "theta_hat": "(N, L) estimate θ̂_E used for tau",
    "theta_true": "(N, L) true θ_E of the plant (from its own model)",
    "V": "(N,) ½ SᵀM S + ½ θ̃ᵀΓ⁻¹θ̃ with the plant's true M and θ (eq. (13))",
    "V_phi": "(N,) ½ S_φᵀM S_φ + ½ θ̃ᵀΓ⁻¹θ̃ (eq. (26)); equals V for the sign form",
    "disturbance": "(N, nv) disturbance d(t_k, q_k, v_k) acting on the plant [N·m]",
    "saturated": "(N, nv) bool: the torque command was clipped at the effort limit",
    "limit_violation": "(N, nv) bool: the joint was outside its position limits",
}


@dataclass
class SimulationResult:
    """A closed-loop run. Arrays are named as in :data:`ARRAY_FIELDS`."""

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    q_measured: np.ndarray
    v_measured: np.ndarray
    q_d: np.ndarray
    v_d: np.ndarray
    a_d: np.ndarray
    e: np.ndarray
    e_dot: np.ndarray
    S: np.ndarray
    tau: np.ndarray
    tau_applied: np.ndarray
    gain: np.ndarray
    theta_hat: np.ndarray
    theta_true: np.ndarray
    V: np.ndarray
    V_phi: np.ndarray
    disturbance: np.ndarray
    saturated: np.ndarray
    limit_violation: np.ndarray
    #: Everything needed to redo the run (robot specs, controller, plant, reference, rates).
    scenario: dict = field(default_factory=dict)
    #: Names: ``joints`` (nv), ``estimated`` (L).
    names: dict = field(default_factory=dict)
    #: Run information: wall time, whether it completed, events (payload changes, limits).
    info: dict = field(default_factory=dict)

    # ----------------------------------------------------------------- basics
    @property
    def n_steps(self) -> int:
        """Number of rows (control steps logged)."""
        return int(self.t.shape[0])

    @property
    def completed(self) -> bool:
        """False for a partial result (interrupted or diverged)."""
        return bool(self.info.get("completed", True))

    @property
    def joint_names(self) -> list[str]:
        """Names of the nv degrees of freedom."""
        return list(self.names.get("joints", [f"q{i + 1}" for i in range(self.v.shape[1])]))

    @property
    def estimated_names(self) -> list[str]:
        """Names of the estimated parameters θ_E."""
        return list(self.names.get("estimated", []))

    def window(self, t_start: float | None = None, t_end: float | None = None) -> np.ndarray:
        """Boolean mask of the rows with ``t_start <= t <= t_end``."""
        mask = np.ones(self.n_steps, bool)
        if t_start is not None:
            mask &= self.t >= t_start - 1e-12
        if t_end is not None:
            mask &= self.t <= t_end + 1e-12
        return mask

    # ---------------------------------------------------------------- metrics
    def metrics(self, t_start: float | None = None, t_end: float | None = None) -> dict:
        """Tracking and effort figures over a window (default: the whole run).

        Returns a JSON-serialisable dict with, per joint: ``max_abs_error`` [rad],
        ``rms_error`` [rad], ``final_error`` [rad], ``max_abs_S``, ``rms_torque`` [N·m],
        ``max_abs_torque`` [N·m], ``effort`` (``∫ τ² dt`` [N²·m²·s]), ``chattering``
        (total variation ``Σ_k |τ_{k+1} − τ_k|`` [N·m]); and the counts of saturated and
        limit-violating samples.
        """
        m = self.window(t_start, t_end)
        if not np.any(m):
            raise ResultFormatError(
                f"The window [{t_start}, {t_end}] holds no sample; the run covers "
                f"[{self.t[0]:.4g}, {self.t[-1]:.4g}] s."
            )
        t, e, tau, S = self.t[m], self.e[m], self.tau[m], self.S[m]
        dt = np.diff(t)
        effort = (
            np.sum(0.5 * (tau[1:] ** 2 + tau[:-1] ** 2) * dt[:, None], axis=0)
            if t.size > 1
            else np.zeros(tau.shape[1])
        )
        out = {
            "window": [float(t[0]), float(t[-1])],
            "joints": self.joint_names,
            "max_abs_error": np.max(np.abs(e), axis=0).tolist(),
            "rms_error": np.sqrt(np.mean(e**2, axis=0)).tolist(),
            "final_error": np.abs(self.e[-1]).tolist(),
            "max_abs_S": np.max(np.abs(S), axis=0).tolist(),
            "rms_torque": np.sqrt(np.mean(tau**2, axis=0)).tolist(),
            "max_abs_torque": np.max(np.abs(tau), axis=0).tolist(),
            "effort": effort.tolist(),
            "chattering": np.sum(np.abs(np.diff(tau, axis=0)), axis=0).tolist(),
            "saturated_samples": int(np.sum(np.any(self.saturated[m], axis=1))),
            "limit_violation_samples": int(np.sum(np.any(self.limit_violation[m], axis=1))),
        }
        return out

    def health(self, **kwargs):
        """The verdict on this run (:func:`rasmc.health.assess`; keyword arguments go there).

        ``result.health().ok`` is false when the run diverged, saturation dominated, the
        final error is far above the design's precision, or S never reached the layer.
        """
        from rasmc.health import assess

        return assess(self, **kwargs)

    def reaching_time(self, phi: np.ndarray, tolerance: float = 0.0) -> float:
        """First time after which every ``|s_i| ≤ φ_i (1 + tolerance)`` holds to the end."""
        phi = np.broadcast_to(np.asarray(phi, float), (self.S.shape[1],))
        inside = np.all(np.abs(self.S) <= phi * (1 + tolerance), axis=1)
        outside = np.flatnonzero(~inside)
        if outside.size == 0:
            return float(self.t[0])
        if outside[-1] == self.n_steps - 1:
            return float("inf")
        return float(self.t[outside[-1] + 1])

    # ------------------------------------------------------------- save/load
    def save(self, directory: str | os.PathLike) -> Path:
        """Write ``result.npz`` and ``scenario.json`` into ``directory`` (created)."""
        d = Path(directory)
        d.mkdir(parents=True, exist_ok=True)
        arrays = {name: getattr(self, name) for name in ARRAY_FIELDS}
        tmp = d / "result.tmp.npz"
        np.savez_compressed(tmp, **arrays)
        os.replace(tmp, d / "result.npz")
        meta = {"scenario": self.scenario, "names": self.names, "info": self.info}
        (d / "scenario.json").write_text(json.dumps(to_jsonable(meta), indent=2) + "\n")
        return d

    @classmethod
    def load(cls, directory: str | os.PathLike) -> SimulationResult:
        """Read a result written by :meth:`save`."""
        d = Path(directory)
        npz, js = d / "result.npz", d / "scenario.json"
        if not npz.is_file() or not js.is_file():
            missing = [p.name for p in (npz, js) if not p.is_file()]
            raise ResultFormatError(
                f"{str(d)!r} is not a result folder: missing {missing}. A result folder holds "
                "result.npz and scenario.json (written by SimulationResult.save or `rasmc run`)."
            )
        with np.load(npz) as data:
            absent = [k for k in ARRAY_FIELDS if k not in data.files]
            if absent:
                raise ResultFormatError(f"{str(npz)!r} lacks the arrays {absent}.")
            arrays = {k: data[k] for k in ARRAY_FIELDS}
        try:
            meta = json.loads(js.read_text())
        except json.JSONDecodeError as exc:
            raise ResultFormatError(f"{str(js)!r} is not valid JSON: {exc}.") from exc
        return cls(
            **arrays,
            scenario=meta.get("scenario", {}),
            names=meta.get("names", {}),
            info=meta.get("info", {}),
        )

    def __eq__(self, other) -> bool:  # arrays compare element-wise; keep == meaningful
        if not isinstance(other, SimulationResult):
            return NotImplemented
        return all(
            np.array_equal(getattr(self, f.name), getattr(other, f.name))
            if f.name in ARRAY_FIELDS
            else getattr(self, f.name) == getattr(other, f.name)
            for f in fields(self)
        )

    def __repr__(self) -> str:
        state = "complete" if self.completed else "partial"
        return (
            f"SimulationResult({state}, {self.n_steps} steps, t=[{self.t[0]:.3g}, "
            f"{self.t[-1]:.3g}] s, joints={self.joint_names})"
        )


def load_result(directory: str | os.PathLike) -> SimulationResult:
    """Shorthand for :meth:`SimulationResult.load`."""
    return SimulationResult.load(directory)


def to_jsonable(obj):
    """``obj`` with numpy arrays and scalars turned into plain JSON types (inf as a string)."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    if isinstance(obj, float) and not np.isfinite(obj):
        return None if np.isnan(obj) else ("inf" if obj > 0 else "-inf")
    return obj
