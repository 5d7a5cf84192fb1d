"""Shared argument checks: a scalar or an ``(n,)`` array, finite, with an optional sign rule."""

from __future__ import annotations

import numpy as np

from rasmc.exceptions import ConfigurationError, ShapeError


def as_vector(value, n: int, what: str, *, sign: str | None = None) -> np.ndarray:
    """``value`` broadcast to a new float array of shape ``(n,)``, checked.

    Args:
        value: A scalar or an array of shape ``(n,)``.
        n: The length wanted.
        what: The argument's name, for the messages.
        sign: ``None`` (any finite value), ``"positive"`` (> 0) or ``"non-negative"`` (>= 0).

    Raises:
        ShapeError: ``value`` is neither a scalar nor of shape ``(n,)``.
        ConfigurationError: a value is not finite or breaks the sign rule.
    """
    arr = np.asarray(value, float)
    try:
        arr = np.broadcast_to(arr, (n,)).copy()
    except ValueError:
        raise ShapeError(
            f"{what} must be a scalar or have shape ({n},); got {arr.shape}."
        ) from None
    ok = np.isfinite(arr)
    if sign == "positive":
        ok &= arr > 0
    elif sign == "non-negative":
        ok &= arr >= 0
    if not np.all(ok):
        rule = "finite" if sign is None else f"finite and {sign}"
        raise ConfigurationError(f"{what} must be {rule}; got {arr.tolist()}.")
    return arr
