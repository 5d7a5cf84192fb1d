"""Input disturbances ``d(t, q, q̇)`` acting on the plant (eq. (7): ``… = τ + d``).

Each model is a callable ``d(t, q, v) -> (nv,)`` [N·m] with ``q`` in joint coordinates.
Models add up with ``+`` (:class:`SumDisturbance`). :func:`paper_example2` is the
disturbance of the paper's Example 2. ``to_dict``/:func:`disturbance_from_dict` round-trip
them through scenario and result files.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from rasmc._validation import as_vector
from rasmc.exceptions import ConfigurationError

__all__ = [
    "ConstantDisturbance",
    "Disturbance",
    "MultisineDisturbance",
    "SinusoidalDisturbance",
    "SumDisturbance",
    "ViscousDisturbance",
    "ZeroDisturbance",
    "disturbance_from_dict",
    "paper_example2",
]


class Disturbance(ABC):
    """``d(t, q, v)``, shape ``(nv,)`` [N·m]."""

    nv: int

    @abstractmethod
    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The disturbance torque at time ``t`` [s]."""

    @abstractmethod
    def to_dict(self) -> dict:
        """JSON-serialisable description (``{"type": ..., ...}``)."""

    def __add__(self, other: Disturbance) -> SumDisturbance:
        return SumDisturbance([self, other])


class ZeroDisturbance(Disturbance):
    """No disturbance."""

    def __init__(self, nv: int) -> None:
        self.nv = int(nv)

    def __call__(self, t, q, v):
        return np.zeros(self.nv)

    def to_dict(self):
        return {"type": "zero", "nv": self.nv}


class ConstantDisturbance(Disturbance):
    """A constant torque ``d`` from ``t_start`` on."""

    def __init__(self, value, nv: int, t_start: float = 0.0) -> None:
        self.nv = int(nv)
        self.value = as_vector(value, nv, "value")
        self.t_start = float(t_start)

    def __call__(self, t, q, v):
        return self.value.copy() if t >= self.t_start else np.zeros(self.nv)

    def to_dict(self):
        return {
            "type": "constant",
            "nv": self.nv,
            "value": self.value.tolist(),
            "t_start": self.t_start,
        }


class SinusoidalDisturbance(Disturbance):
    """``amplitude ⊙ sin(ω t + phase)`` with ``ω`` in [rad/s]."""

    def __init__(self, amplitude, omega, nv: int, phase=0.0) -> None:
        self.nv = int(nv)
        self.amplitude = as_vector(amplitude, nv, "amplitude")
        self.omega = as_vector(omega, nv, "omega")
        self.phase = as_vector(phase, nv, "phase")

    def __call__(self, t, q, v):
        return self.amplitude * np.sin(self.omega * t + self.phase)

    def to_dict(self):
        return {
            "type": "sinusoidal",
            "nv": self.nv,
            "amplitude": self.amplitude.tolist(),
            "omega": self.omega.tolist(),
            "phase": self.phase.tolist(),
        }


class ViscousDisturbance(Disturbance):
    """``ζ ⊙ q̇`` switched on at ``t_start`` (unmodelled damping, sign as in the paper)."""

    def __init__(self, zeta, nv: int, t_start: float = 0.0) -> None:
        self.nv = int(nv)
        self.zeta = as_vector(zeta, nv, "zeta")
        self.t_start = float(t_start)

    def __call__(self, t, q, v):
        return self.zeta * v if t >= self.t_start else np.zeros(self.nv)

    def to_dict(self):
        return {
            "type": "viscous",
            "nv": self.nv,
            "zeta": self.zeta.tolist(),
            "t_start": self.t_start,
        }


class MultisineDisturbance(Disturbance):
    """A seeded sum of sinusoids per joint: a repeatable stand-in for torque ripple.

    ``d_i(t) = Σ_l a_il sin(ω_l t + φ_il)``, frequencies log-spaced in
    ``[f_min, f_max]`` [Hz], random phases from ``seed``, amplitudes scaled so that
    ``Σ_l |a_il| = amplitude_i`` (so ``|d_i| ≤ amplitude_i``: a valid ``d¹`` bound).
    """

    def __init__(self, amplitude, nv: int, f_min=0.5, f_max=5.0, n_tones=5, seed=0) -> None:
        self.nv = int(nv)
        self.amplitude = as_vector(amplitude, nv, "amplitude")
        if not 0 < f_min <= f_max:
            raise ConfigurationError(f"Need 0 < f_min <= f_max; got f_min={f_min}, f_max={f_max}.")
        self.f_min, self.f_max, self.n_tones, self.seed = (
            float(f_min),
            float(f_max),
            int(n_tones),
            int(seed),
        )
        rng = np.random.default_rng(seed)
        self._omega = 2 * np.pi * np.geomspace(f_min, f_max, n_tones)
        self._phase = rng.uniform(0, 2 * np.pi, (nv, n_tones))
        w = rng.uniform(0.5, 1.0, (nv, n_tones))
        self._a = self.amplitude[:, None] * w / w.sum(axis=1, keepdims=True)

    def __call__(self, t, q, v):
        return np.sum(self._a * np.sin(self._omega[None, :] * t + self._phase), axis=1)

    def to_dict(self):
        return {
            "type": "multisine",
            "nv": self.nv,
            "amplitude": self.amplitude.tolist(),
            "f_min": self.f_min,
            "f_max": self.f_max,
            "n_tones": self.n_tones,
            "seed": self.seed,
        }


class SumDisturbance(Disturbance):
    """The sum of several disturbance models."""

    def __init__(self, terms) -> None:
        flat = []
        for term in terms:
            flat += term.terms if isinstance(term, SumDisturbance) else [term]
        if not flat:
            raise ConfigurationError("A sum of disturbances needs at least one term.")
        nvs = {t.nv for t in flat}
        if len(nvs) != 1:
            raise ConfigurationError(
                f"All terms of a sum must have the same nv; got {sorted(nvs)}."
            )
        self.terms = flat
        self.nv = flat[0].nv

    def __call__(self, t, q, v):
        out = np.zeros(self.nv)
        for term in self.terms:
            out += term(t, q, v)
        return out

    def to_dict(self):
        return {"type": "sum", "terms": [t.to_dict() for t in self.terms]}


def paper_example2(nv: int = 2) -> SumDisturbance:
    """Example 2: ``d_i = 0.5 sin(0.25 t) + ζ q̇_i``, ``ζ = 0`` before 3 s and 0.5 after."""
    return SinusoidalDisturbance(0.5, 0.25, nv) + ViscousDisturbance(0.5, nv, t_start=3.0)


_KINDS = {
    "zero": lambda d: ZeroDisturbance(d["nv"]),
    "constant": lambda d: ConstantDisturbance(d["value"], d["nv"], d.get("t_start", 0.0)),
    "sinusoidal": lambda d: SinusoidalDisturbance(
        d["amplitude"], d["omega"], d["nv"], d.get("phase", 0.0)
    ),
    "viscous": lambda d: ViscousDisturbance(d["zeta"], d["nv"], d.get("t_start", 0.0)),
    "multisine": lambda d: MultisineDisturbance(
        d["amplitude"],
        d["nv"],
        d.get("f_min", 0.5),
        d.get("f_max", 5.0),
        d.get("n_tones", 5),
        d.get("seed", 0),
    ),
    "sum": lambda d: SumDisturbance([disturbance_from_dict(x) for x in d["terms"]]),
}


def disturbance_from_dict(d: dict) -> Disturbance:
    """Rebuild a disturbance from its :meth:`Disturbance.to_dict`."""
    kind = d.get("type")
    if kind not in _KINDS:
        raise ConfigurationError(
            f"Unknown disturbance type {kind!r}; known types: {sorted(_KINDS)}."
        )
    try:
        return _KINDS[kind](d)
    except KeyError as exc:
        raise ConfigurationError(
            f"Disturbance of type {kind!r} is missing the field {exc}."
        ) from None
