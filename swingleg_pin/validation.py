"""Input checks shared by the package, raising its own exceptions.

One rule for numbers: a parameter is a real, finite scalar (a Python or numpy
int or float, or a 0-d real array); strings, ``None``, booleans and complex
values are refused, naming the parameter. A state vector is a real 1-D array of
the right length. Input files are regular files below a size cap.
"""

from __future__ import annotations

import math
import numbers
import os
import stat
from pathlib import Path

import numpy as np

from swingleg_pin.errors import (
    InputFileError,
    InvalidParameterError,
    InvalidStateError,
    ResourceLimitError,
)


def _show(value: object) -> str:
    """``value`` for an error message: numpy scalars shown as plain numbers."""
    if isinstance(value, np.generic):
        value = value.item()
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def real(value: object, what: str) -> float:
    """``value`` as a float if it is a real number (finiteness not checked), else raise."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        if isinstance(value, np.ndarray) and value.shape == () and value.dtype.kind in "iuf":
            return float(value)
        raise InvalidParameterError(f"{what} must be a real number, got {_show(value)}")
    return float(value)


def finite(value: object, what: str) -> float:
    """``value`` as a float if it is a finite real number, else raise."""
    v = real(value, what)
    if not math.isfinite(v):
        raise InvalidParameterError(f"{what} must be a finite number, got {_show(value)}")
    return v


def positive(value: object, what: str) -> float:
    """``value`` as a float if finite and > 0, else raise.

    Example:
        >>> positive(3, "stiffness k")
        3.0
        >>> positive("5", "stiffness k")
        Traceback (most recent call last):
        ...
        swingleg_pin.errors.InvalidParameterError: stiffness k must be a real number, got '5'
    """
    v = real(value, what)
    if not math.isfinite(v) or v <= 0.0:
        raise InvalidParameterError(f"{what} must be a finite number > 0, got {_show(value)}")
    return v


def non_negative(value: object, what: str) -> float:
    """``value`` as a float if finite and >= 0, else raise."""
    v = real(value, what)
    if not math.isfinite(v) or v < 0.0:
        raise InvalidParameterError(f"{what} must be a finite number >= 0, got {_show(value)}")
    return v


def in_range(value: object, bounds: tuple[float, float], what: str) -> float:
    """``value`` as a float if finite and within ``bounds`` (inclusive), else raise."""
    v = real(value, what)
    lo, hi = bounds
    if not (math.isfinite(v) and lo <= v <= hi):
        raise InvalidParameterError(f"{what} must be in [{lo:g}, {hi:g}], got {_show(value)}")
    return v


def flag(value: object, what: str) -> bool:
    """``value`` if it is a bool (Python or numpy), else raise."""
    if not isinstance(value, bool | np.bool_):
        raise InvalidParameterError(f"{what} must be True or False, got {_show(value)}")
    return bool(value)


def real_array(x: object, what: str) -> np.ndarray:
    """``x`` as a float64 array if all its entries are real numbers, else raise."""
    if isinstance(x, str | bytes):
        raise InvalidStateError(f"{what} must be numbers, got {_show(x)}")
    arr = np.asarray(x)
    if arr.dtype.kind not in "biuf":
        kind = "complex" if arr.dtype.kind == "c" else "non-numeric"
        raise InvalidStateError(f"{what} must be real numbers, got {kind} values ({_show(x)})")
    return arr.astype(np.float64, copy=False)


def as_vector(x: object, size: int, what: str) -> np.ndarray:
    """Return ``x`` as a real float64 vector of shape ``(size,)``, or raise.

    Finiteness is not checked here (see :func:`require_finite`), because the hot
    paths check the result of a computation instead, which catches non-finite
    inputs for free.
    """
    if type(x) is np.ndarray and x.dtype == np.float64 and x.shape == (size,):
        return x  # fast path for the simulator's own arrays
    try:
        arr = real_array(x, what)
    except (TypeError, ValueError):
        raise InvalidStateError(
            f"{what} must be a vector of {size} real numbers, got {_show(x)}"
        ) from None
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


def regular_file(path: str | os.PathLike[str], what: str, max_bytes: int) -> Path:
    """``path`` if it names an existing regular file of at most ``max_bytes``, else raise.

    Devices (``/dev/zero``), FIFOs and directories are refused: they are never
    read, so a wrong path cannot make a command read forever.
    """
    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        raise InputFileError(f"{what} not found: {p}") from None
    except OSError as exc:
        raise InputFileError(f"{what} {p}: cannot read: {exc.strerror or exc}") from None
    if not stat.S_ISREG(st.st_mode):
        kind = "a directory" if stat.S_ISDIR(st.st_mode) else "not a regular file"
        raise InputFileError(f"{what} {p} is {kind}")
    if st.st_size > max_bytes:
        raise ResourceLimitError(
            f"{what} {p} has {st.st_size} bytes, more than the limit of {max_bytes} "
            f"({max_bytes / 2**20:g} MiB)"
        )
    return p


def text_file(
    path: str | os.PathLike[str], what: str, max_bytes: int, head: int | None = None
) -> tuple[Path, bytes]:
    """``(path, its first bytes)`` of a regular text file of at most ``max_bytes``, or raise.

    ``head`` bytes (all, for None) are read and refused if they hold a NUL byte
    (a binary file); a reader that streams the rest reads only the head here.
    """
    p = regular_file(path, what, max_bytes)
    try:
        with p.open("rb") as f:
            raw = f.read(max_bytes + 1 if head is None else head)
    except OSError as exc:
        raise InputFileError(f"{what} {p}: cannot read: {exc.strerror or exc}") from None
    if len(raw) > max_bytes:  # it grew since stat()
        raise ResourceLimitError(f"{what} {p} has more than {max_bytes} bytes")
    if b"\x00" in raw:
        raise InputFileError(f"{what} {p} is a binary file, not text")
    return p, raw


def read_text_file(path: str | os.PathLike[str], what: str, max_bytes: int) -> str:
    """The text of a regular file (UTF-8, a leading byte-order mark dropped), or raise."""
    p, raw = text_file(path, what, max_bytes)
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputFileError(
            f"{what} {p} is not UTF-8 text (byte {exc.start}: {raw[exc.start : exc.start + 1]!r})"
        ) from None
