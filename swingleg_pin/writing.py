"""Atomic writing of output files: a reader never sees half a file.

Every output file (``.npz``, JSON, text, figures, HTML) is written to a
temporary name in its own directory and renamed over the target
(:func:`atomic_write`), so an interrupted run leaves no partial file under a
real name. This module sits at the bottom of the package (it imports only
:mod:`swingleg_pin.checkpoints`): every layer that writes a file writes it through here.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

import numpy as np

from swingleg_pin.checkpoints import checkpoint


def atomic_write(path: str | os.PathLike[str], write: Callable[[IO[bytes]], object]) -> Path:
    """Write a file through ``write(binary_file)`` to a temporary name, then rename it to ``path``.

    The parent directory is created. On any failure (an exception, Ctrl-C) the
    temporary file is removed and ``path`` is left as it was.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    checkpoint("written")  # a test may interrupt the command here (swingleg_pin.checkpoints)
    return path


def write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    return atomic_write(path, lambda f: f.write(text.encode()))


def _json_default(x: object) -> object:
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, Path):
        return str(x)
    raise TypeError(f"not JSON serializable: {type(x)}")


def _json_ready(x: object) -> object:
    """``x`` with non-finite floats as ``null`` (JSON has no NaN or infinity)."""
    if isinstance(x, float | np.floating):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _json_ready(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_json_ready(v) for v in x]
    return x


def write_json(path: str | os.PathLike[str], doc: object) -> Path:
    """Write ``doc`` as indented JSON atomically (numpy values converted, NaN as null)."""
    text = json.dumps(_json_ready(doc), indent=1, default=_json_default, allow_nan=False)
    return write_text(path, text + "\n")


def save_npz(path: str | os.PathLike[str], **arrays: np.ndarray) -> Path:
    """Write ``arrays`` as an uncompressed ``.npz`` archive atomically."""
    savez: Any = np.savez  # numpy's stubs type the keyword arrays as its own flags
    return atomic_write(path, lambda f: savez(f, **arrays))
