"""Result files (``result.npz``): written with their leg, read back validated.

Reading. :func:`read_result` checks the archive's members, their declared
sizes, dtypes and shapes against the result format (:data:`RESULT_FORMAT`)
before it loads any array, so a truncated, tampered or hostile file (a zip
bomb, an ``.npy`` header declaring a huge array) is refused with
:class:`~swingleg_pin.errors.ResultFileError`.

Writing. :func:`save_simulation` writes a
:class:`~swingleg_pin.simulation.SimulationResult` with its leg spec;
:func:`save_run` writes a run's result file and then its ``summary.json`` (the
summary last, so a summary always has its result beside it).
"""

from __future__ import annotations

import json
import os
import zipfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np

from swingleg_pin.errors import ResultFileError, SwingLegError
from swingleg_pin.limits import MAX_RESULT_BYTES
from swingleg_pin.results.leg_spec import leg_spec
from swingleg_pin.simulation.records import SimulationResult
from swingleg_pin.validation import regular_file
from swingleg_pin.writing import save_npz, write_json


@dataclass(frozen=True)
class ArrayFormat:
    """Expected ``dtype`` kinds and shape of one array of a result file.

    ``shape`` entries are names of dimensions (``"n"`` samples, ``"nq"``
    coordinates) shared across the arrays of one file, or fixed sizes.
    """

    kinds: str
    shape: tuple[str | int, ...]
    required: bool = True


#: The arrays a viewer reads from a result file (other members are ignored).
RESULT_FORMAT: dict[str, ArrayFormat] = {
    "leg": ArrayFormat("U", ()),
    "names": ArrayFormat("U", ("nq",)),
    "t": ArrayFormat("f", ("n",)),
    "q": ArrayFormat("f", ("n", "nq")),
    "kind": ArrayFormat("U", (), required=False),
    "leg_spec": ArrayFormat("U", (), required=False),
    "q_des": ArrayFormat("f", ("n", "nq"), required=False),
    "stop_engaged": ArrayFormat("b", ("n",), required=False),
}
_MAX_STRING_CHARS = 1 << 16


def _array_header(f: IO[bytes], what: str) -> tuple[tuple[int, ...], np.dtype]:
    try:
        version = np.lib.format.read_magic(f)
        if version == (1, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_1_0(f)
        elif version in ((2, 0), (3, 0)):
            shape, fortran, dtype = np.lib.format.read_array_header_2_0(f)
        else:
            raise ValueError(f"npy format {version}")
    except (ValueError, SyntaxError, OSError, EOFError) as exc:
        raise ResultFileError(f"{what}: not a numpy array ({exc})") from None
    if dtype.hasobject:
        raise ResultFileError(f"{what}: holds Python objects, refused")
    return tuple(int(d) for d in shape), dtype


def read_result(path: str | os.PathLike[str], max_bytes: int = MAX_RESULT_BYTES) -> dict[str, Any]:
    """The arrays of :data:`RESULT_FORMAT` from a result ``.npz``, every one validated.

    Raises :class:`ResultFileError` naming the file and the array for a missing
    or malformed member, a wrong dtype or shape, or more than ``max_bytes``.
    """
    path = Path(path)
    try:
        regular_file(path, "result file", max_bytes)
    except SwingLegError as exc:
        raise ResultFileError(str(exc)) from None
    try:
        with zipfile.ZipFile(path) as archive:
            return _read_members(archive, path, max_bytes)
    except ResultFileError:
        raise
    except zipfile.BadZipFile as exc:
        raise ResultFileError(f"{path}: not a result file (not an .npz archive: {exc})") from None
    except (OSError, EOFError, ValueError, zipfile.LargeZipFile, NotImplementedError) as exc:
        raise ResultFileError(f"{path}: damaged result file ({exc})") from None


def _read_members(archive: zipfile.ZipFile, path: Path, max_bytes: int) -> dict[str, Any]:
    infos = {i.filename[:-4]: i for i in archive.infolist() if i.filename.endswith(".npy")}
    if sum(i.file_size for i in archive.infolist()) > max_bytes:
        raise ResultFileError(f"{path}: unpacks to more than {max_bytes} bytes, refused")
    dims: dict[str, int] = {}
    arrays: dict[str, Any] = {}
    for name, fmt in RESULT_FORMAT.items():
        info = infos.get(name)
        what = f"{path}: array {name!r}"
        if info is None:
            if fmt.required:
                raise ResultFileError(f"{path}: not a swingleg result file (no array {name!r})")
            continue
        with archive.open(info) as f:
            shape, dtype = _array_header(f, what)
            if dtype.kind not in fmt.kinds:
                raise ResultFileError(f"{what} has dtype {dtype}, expected kind {fmt.kinds!r}")
            if len(shape) != len(fmt.shape):
                raise ResultFileError(
                    f"{what} has shape {shape}, expected {len(fmt.shape)} dimension(s)"
                )
            for size, dim in zip(shape, fmt.shape, strict=True):
                expected = dims.setdefault(dim, size) if isinstance(dim, str) else dim
                if size != expected:
                    raise ResultFileError(
                        f"{what} has shape {shape}: dimension {dim!r} is {expected} elsewhere"
                    )
            nbytes = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
            if nbytes > info.file_size or nbytes > max_bytes:
                raise ResultFileError(
                    f"{what} declares {nbytes} bytes, more than the file holds, refused"
                )
            if dtype.kind == "U" and dtype.itemsize // 4 > _MAX_STRING_CHARS:
                raise ResultFileError(f"{what}: strings of {dtype.itemsize // 4} characters")
            count = int(np.prod(shape, dtype=np.int64))
            data = f.read(nbytes)
            if len(data) != nbytes:
                raise ResultFileError(f"{what} is truncated")
            arr = np.frombuffer(data, dtype=dtype, count=count).reshape(shape)
        arrays[name] = arr.item() if arr.shape == () else arr.copy()
    if dims.get("n", 0) < 2:
        raise ResultFileError(f"{path}: a result needs at least 2 samples, has {dims.get('n')}")
    if dims.get("nq", 0) < 1:
        raise ResultFileError(f"{path}: the result names no coordinates")
    t = arrays["t"]
    if not (np.all(np.isfinite(t)) and np.all(np.diff(t) > 0)):
        raise ResultFileError(f"{path}: array 't' is not finite and increasing")
    if not np.all(np.isfinite(arrays["q"])):
        raise ResultFileError(f"{path}: array 'q' (the trajectory) has non-finite values")
    return arrays


# --------------------------------------------------------------------- writing
#: The arrays of a :class:`~swingleg_pin.simulation.SimulationResult` a result file holds,
#: in the file's order (after ``kind``, ``leg_spec``, ``leg``, ``names``).
SIMULATION_ARRAYS = (
    "t", "q", "v", "q_des", "v_des", "a_des", "tau", "tau_layers",
    "stop_engaged", "stop_torque", "penetration",
)  # fmt: skip


def save_simulation(
    result: SimulationResult, path: str | os.PathLike[str], leg_spec: Mapping[str, object]
) -> Path:
    """Write a simulation's arrays and activation intervals as a result ``.npz`` (atomically).

    ``leg_spec`` (``{"leg": name_or_path, "options": {...}}``, :func:`leg_spec`)
    tells viewers how to rebuild the leg.
    """
    arrays = {
        "kind": np.array("tracking"),
        "leg_spec": np.array(json.dumps(dict(leg_spec))),
        "leg": np.array(result.leg),
        "names": np.array(result.names),
    }
    arrays |= {name: getattr(result, name) for name in SIMULATION_ARRAYS}
    arrays["activations"] = np.array(result.activations, dtype=float).reshape(-1, 2)
    return save_npz(path, **arrays)


def save_run(
    out_dir: str | os.PathLike[str],
    write_result: Callable[[Path], object],
    summary: Mapping[str, Any],
    setup: Mapping[str, Any],
) -> dict[str, Path]:
    """A run's ``result.npz`` (through ``write_result(path)``), then its ``summary.json``.

    The summary is ``summary`` with ``setup`` (the run's settings, as plain
    data) under the key ``"setup"``; it is written last. Returns the two paths.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"result": out / "result.npz", "summary": out / "summary.json"}
    write_result(paths["result"])
    doc = dict(summary)
    doc["setup"] = dict(setup)
    write_json(paths["summary"], doc)
    return paths


def save_simulated_run(
    out_dir: str | os.PathLike[str],
    result: SimulationResult,
    summary: Mapping[str, Any],
    setup: Mapping[str, Any],
    leg: str,
    leg_options: dict[str, object],
) -> dict[str, Path]:
    """A simulated run's ``result.npz`` (with the leg ``leg``, loaded with ``leg_options``)
    and then its ``summary.json`` (:func:`save_run`)."""
    spec = leg_spec(leg, leg_options, out_dir)
    return save_run(out_dir, lambda path: save_simulation(result, path, spec), summary, setup)
