"""Small input checks shared by the package, raising its own exceptions."""

from __future__ import annotations

import math

import numpy as np

from swingleg_pin.errors import InvalidParameterError, InvalidStateError


def as_vector(x: object, size: int, what: str) -> np.ndarray:
    """Return ``x`` as a float64 vector of length ``size``, or raise.

    Finiteness is not checked here (see :func:`require_finite`), because the hot
    paths check the result of a computation instead, which catches non-finite
    inputs for free.
    """
    if type(x) is np.ndarray and x.dtype == np.float64 and x.shape == (size,):
        return x  # fast path for the simulator's own arrays
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidStateError(f"{what} must be a vector of {size} numbers: {exc}") from None
    if arr.shape != (size,):
        raise InvalidStateError(f"{what} must have shape ({size},), got shape {arr.shape}")
    return arr


def require_finite(arr: np.ndarray, what: str, names: list[str] | None = None) -> None:
    """Raise :class:`InvalidStateError` naming the first non-finite entry of ``arr``."""
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        i = int(bad[0])
        label = f"{names[i]!r} (index {i})" if names and i < len(names) else f"index {i}"
        raise InvalidStateError(f"{what} is not finite at {label}: {arr[i]}")


def _show(value: object) -> str:
    """``value`` for an error message: numpy scalars shown as plain numbers."""
    if isinstance(value, np.generic):
        value = value.item()
    return repr(value)


def positive(value: float, what: str) -> float:
    """Return ``value`` as a float if finite and > 0, else raise."""
    v = float(value)
    if not math.isfinite(v) or v <= 0.0:
        raise InvalidParameterError(f"{what} must be a finite number > 0, got {_show(value)}")
    return v


def non_negative(value: float, what: str) -> float:
    """Return ``value`` as a float if finite and >= 0, else raise."""
    v = float(value)
    if not math.isfinite(v) or v < 0.0:
        raise InvalidParameterError(f"{what} must be a finite number >= 0, got {_show(value)}")
    return v


def finite(value: float, what: str) -> float:
    """Return ``value`` as a float if finite, else raise."""
    v = float(value)
    if not math.isfinite(v):
        raise InvalidParameterError(f"{what} must be a finite number, got {_show(value)}")
    return v
