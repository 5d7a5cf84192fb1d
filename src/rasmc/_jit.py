"""numba, where it is installed and allowed: one switch for every compiled kernel.

``RASMC_JIT=0`` in the environment keeps the numpy code everywhere; ``RASMC_JIT=1`` makes
every run use the compiled code; unset, :func:`rasmc.simulation._use_compiled` decides per
run. numba is imported on first use only (it costs ~0.15 s, and loading compiled code more).
"""

from __future__ import annotations

import os

__all__ = ["compiled", "mode"]


def mode() -> str:
    """``"0"`` (never), ``"1"`` (always) or ``""`` (decided per run), from ``RASMC_JIT``."""
    value = os.environ.get("RASMC_JIT", "").strip()
    return value if value in ("0", "1") else ""


def compiled(*functions):
    """The functions compiled with ``numba.njit(cache=True, nogil=True)``, or ``None``.

    ``None`` with ``RASMC_JIT=0`` or without numba. Compiled once per machine (the cache
    lies next to the module) and loaded at each function's first call.
    """
    if mode() == "0":
        return None
    try:
        import numba
    except ImportError:  # pragma: no cover - numba is a dependency
        return None
    jit = numba.njit(cache=True, nogil=True)
    return tuple(jit(f) for f in functions)
