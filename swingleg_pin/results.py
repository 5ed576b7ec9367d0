"""Result files: written atomically, read back validated, and one manifest per run directory.

Writing. Every output file (``.npz``, JSON, text, figures, HTML) is written to a
temporary name in its own directory and renamed over the target
(:func:`atomic_write`), so a reader never sees half a file, and an interrupted
run leaves no partial file under a real name.

Run directories. A command that writes a run into ``--out DIR`` holds it open
as a :class:`RunDirectory`: on entry it removes the files that its manifest
(``DIR/swingleg-manifest.json``) lists from an earlier run, and only those, and
marks the directory incomplete; on a clean exit it records every file the run
wrote and marks it complete, last of all. A directory therefore either holds a
complete run (``"complete": true``) or says that it does not. Files the
package did not write are never removed; a non-empty directory without a
manifest is refused rather than mixed with.

Reading. :func:`read_result` checks the archive's members, their declared
sizes, dtypes and shapes against the result format (:data:`RESULT_FORMAT`)
before it loads any array, so a truncated, tampered or hostile file (a zip
bomb, an ``.npy`` header declaring a huge array) is refused with
:class:`ResultFileError`. :func:`leg_spec` and :func:`parse_leg_spec` write and read
the leg a result was run on: a built-in name, or a URDF path stored relative to
the result file.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
import time
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, TypedDict

import numpy as np

from swingleg_pin.errors import InvalidParameterError, ResultFileError, SwingLegError
from swingleg_pin.limits import MAX_RESULT_BYTES

if TYPE_CHECKING:
    from swingleg_pin.experiments.consensus import ConsensusRun
    from swingleg_pin.experiments.passive import PassiveRun
    from swingleg_pin.experiments.tracking import TrackingRun

#: A JSON-ready document (str keys; numbers, strings, lists, dicts, None): the parts of a
#: summary whose shape depends on the run (solver statistics, the fit report, ...).
Summary = dict[str, Any]


class CoordinateMetrics(TypedDict):
    """Tracking metrics of one coordinate (rad and rad/s, or m and m/s; torques in N m or N)."""

    unit: str
    max_error: float
    rms_error: float
    max_error_percent_of_range: float | None  # None when the desired range is round-off
    max_velocity_error: float
    rms_velocity_error: float
    max_velocity_error_percent_of_range: float | None
    range: float
    peak_torque: float
    peak_layer_torque: float


class StopSummary(TypedDict):
    """The knee stop of a tracking run: its parameters and when it pushed."""

    knee_flexion_deg: float | None
    stiffness: float
    damping: float
    sharpness: float
    switch: str
    activations_s: list[list[float]]
    engaged_time_s: float
    peak_stop_torque: float


class _TrackingSummaryRequired(TypedDict):
    case: str
    leg: str
    gait: str
    strides: float | None
    stride_s: float | None
    duration_s: float
    impact_compensation: bool
    mismatch: float
    gains: dict[str, float]
    stop: StopSummary
    coordinates: dict[str, CoordinateMetrics]
    saturation_fraction: dict[str, float] | None
    solver: Summary


class TrackingSummary(_TrackingSummaryRequired, total=False):
    """The summary of a tracking run (``summary.json``, less its ``setup``).

    ``speed_m_s``/``speed_source``: the hip origin's speed and where it came from
    (None for a fixed hip); ``reference``: how the reference follows its source
    (:meth:`~swingleg_pin.reference.FitReport.as_dict`).
    """

    speed_m_s: float | None
    speed_source: str | None
    reference: Summary


class _ConsensusSummaryRequired(TypedDict):
    leg: str
    agents: list[str]
    graph: str
    alpha: float
    beta: float
    scenario: str
    mode: str
    duration_s: float
    max_error: list[float]
    rms_error: list[float]
    max_error_after_1s: list[float] | None
    peak_torque: list[float]
    stop_activations_s: list[tuple[float, float]]
    wall_time_s: float
    solver: Summary


class ConsensusSummary(_ConsensusSummaryRequired, total=False):
    """The summary of a consensus run, per agent in agent order (rad, N m).

    ``step``: per agent index, ``settling_time_2pct_s``, ``steady_state_error``,
    ``overshoot`` (step scenarios only).
    """

    step: dict[str, dict[str, float]]


#: Name of the manifest a run directory keeps.
MANIFEST = "swingleg-manifest.json"


# --------------------------------------------------------------------- writing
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


# ------------------------------------------------------------ run results
def _save_simulated_run(
    run: TrackingRun | PassiveRun, leg: str, options: dict[str, object], out_dir: Path
) -> dict[str, Path]:
    """``result.npz`` (the simulation with its leg spec), then ``summary.json`` with the setup."""
    from dataclasses import asdict

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"result": out / "result.npz", "summary": out / "summary.json"}
    run.result.save(paths["result"], leg_spec=leg_spec(leg, options, out))
    doc = dict(run.summary)
    doc["setup"] = asdict(run.setup)  # nested settings (integrator, gait columns) as dicts
    write_json(paths["summary"], doc)
    return paths


def save_tracking_run(run: TrackingRun, out_dir: str | os.PathLike[str]) -> dict[str, Path]:
    """Write a tracking run's ``result.npz`` and then its ``summary.json`` into ``out_dir``."""
    from swingleg_pin.experiments.tracking import leg_options

    return _save_simulated_run(run, run.setup.leg_name, leg_options(run.setup), Path(out_dir))


def save_passive_run(run: PassiveRun, out_dir: str | os.PathLike[str]) -> dict[str, Path]:
    """Write a passive swing's ``result.npz`` and then its ``summary.json`` into ``out_dir``."""
    from swingleg_pin.experiments.passive import leg_options

    return _save_simulated_run(run, run.setup.leg, leg_options(run.setup), Path(out_dir))


def save_consensus_run(run: ConsensusRun, out_dir: str | os.PathLike[str]) -> dict[str, Path]:
    """Write a consensus run's ``result.npz`` and then its ``summary.json`` into ``out_dir``."""
    from dataclasses import asdict

    from swingleg_pin.experiments.consensus import engaged_samples, leg_options

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"result": out / "result.npz", "summary": out / "summary.json"}
    spec = leg_spec(run.setup.leg, leg_options(run.setup), out)
    save_npz(
        paths["result"],
        kind=np.array("consensus"),
        leg=np.array(run.leg.name),
        leg_spec=np.array(json.dumps(spec)),
        q_des=np.array([run.agents.configuration(d) for d in run.delta]),
        stop_engaged=engaged_samples(run.t, run.activations),
        names=np.array(run.leg.joints.names),
        agent_names=np.array(run.agents.names),
        t=run.t,
        x=run.x,
        xdot=run.xdot,
        delta=run.delta,
        gamma=run.gamma,
        tau=run.tau,
        q=np.array([run.agents.configuration(x) for x in run.x]),
        activations=np.array(run.activations, dtype=float).reshape(-1, 2),
    )
    doc = dict(run.summary)
    doc["setup"] = asdict(run.setup)
    write_json(paths["summary"], doc)
    return paths


# ------------------------------------------------------------ run directories
class RunDirectory:
    """An output directory holding one run, with its manifest (see the module doc).

    Use as ``with RunDirectory(out, "track") as run_dir: ...``. Outputs are
    written under ``run_dir.path`` with the atomic writers of this module.
    """

    def __init__(self, path: str | os.PathLike[str], command: str) -> None:
        if str(path).strip() == "":
            raise InvalidParameterError("--out must name a directory, got an empty string")
        self.path = Path(path)
        self.command = command
        if self.path.exists() and not self.path.is_dir():
            raise InvalidParameterError(f"--out {self.path} exists and is not a directory")
        self._started = 0.0

    @property
    def manifest(self) -> Path:
        return self.path / MANIFEST

    def _previous_files(self) -> list[Path]:
        if not self.manifest.exists():
            if self.path.exists() and any(self.path.iterdir()):
                raise InvalidParameterError(
                    f"--out {self.path} holds files that swingleg did not write (no {MANIFEST}); "
                    "choose a new or empty directory"
                )
            return []
        try:
            doc = json.loads(self.manifest.read_text())
            names = doc["files"]
            if not (isinstance(names, list) and all(isinstance(n, str) for n in names)):
                raise TypeError
        except (OSError, ValueError, KeyError, TypeError):
            raise InvalidParameterError(
                f"{self.manifest} is not a swingleg manifest; remove it or choose another --out"
            ) from None
        root = self.path.resolve()
        files = []
        for name in names:
            p = (self.path / name).resolve()
            if p.parent != root and root not in p.parents:
                continue  # a manifest never reaches outside its directory
            files.append(p)
        return files

    def _write_manifest(self, files: list[str], complete: bool) -> None:
        doc = {
            "command": self.command,
            "complete": complete,
            "started": time.strftime("%Y-%m-%dT%H:%M:%S", time.localtime(self._started)),
            "files": sorted(files),
        }
        write_json(self.manifest, doc)

    def _written(self) -> list[str]:
        """Files under the directory modified since the run started (atomic writes: all ours)."""
        out = []
        for p in self.path.rglob("*"):
            if p.is_file() and p.name != MANIFEST and p.stat().st_mtime >= self._started - 1e-3:
                out.append(p.relative_to(self.path).as_posix())
        return out

    def __enter__(self) -> RunDirectory:
        previous = self._previous_files()
        self.path.mkdir(parents=True, exist_ok=True)
        self._started = time.time()
        for p in previous:
            with contextlib.suppress(FileNotFoundError):
                if p.is_file():
                    p.unlink()
        _remove_empty_dirs(self.path)
        self._write_manifest([], complete=False)
        return self

    def __exit__(self, exc_type: type | None, *exc: object) -> None:
        self._write_manifest(self._written(), complete=exc_type is None)


def _remove_empty_dirs(root: Path) -> None:
    for d in sorted((p for p in root.rglob("*") if p.is_dir()), key=lambda p: -len(p.parts)):
        with contextlib.suppress(OSError):
            d.rmdir()  # only succeeds if empty


# --------------------------------------------------------------------- reading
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
    from swingleg_pin.validation import regular_file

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


# ------------------------------------------------------------------- leg spec
def leg_spec(
    leg: str, options: dict[str, object], result_dir: str | os.PathLike[str]
) -> dict[str, object]:
    """The leg spec stored in a result: a built-in name, or a URDF path relative to it."""
    from swingleg_pin.models.loader import is_leg_name

    name = str(leg)
    if not is_leg_name(name):
        target = Path(name).resolve()
        with contextlib.suppress(ValueError):  # another drive: keep it absolute
            name = os.path.relpath(target, Path(result_dir).resolve())
        name = Path(name).as_posix() if not os.path.isabs(name) else str(target)
    return {"leg": name, "options": _scalar_options(options)}


def _scalar_options(options: dict[str, object]) -> dict[str, object]:
    """``options`` with a ``knee_stop=SelfImpactParameters`` written, in its place, as load_leg's
    scalar keys (``r`` and ``switch`` always, ``k``, ``c``, ``r_force`` where not Table 1's)."""
    from swingleg_pin.forces import SelfImpactParameters

    out: dict[str, object] = {}
    for key, value in options.items():
        if not isinstance(value, SelfImpactParameters):
            out[key] = value
            continue
        table1 = SelfImpactParameters()
        out["r"], out["switch"] = value.sharpness, value.switch
        for name, x, default in (
            ("k", value.stiffness, table1.stiffness),
            ("c", value.damping, table1.damping),
            ("r_force", value.force_sharpness, table1.force_sharpness),
        ):
            if x != default:
                out[name] = x
    return out


_SPEC_VALUE = (str, int, float, bool, type(None))


def parse_leg_spec(text: str, result_path: Path) -> tuple[str, dict[str, object]]:
    """``(leg, options)`` of a stored spec; a URDF path resolved against the result's directory."""
    from swingleg_pin.models.loader import is_leg_name

    try:
        spec = json.loads(text)
    except ValueError:
        spec = None
    ok = (
        isinstance(spec, dict)
        and set(spec) <= {"leg", "options"}
        and isinstance(spec.get("leg"), str)
        and isinstance(spec.get("options", {}), dict)
        and all(
            isinstance(k, str) and isinstance(v, _SPEC_VALUE)
            for k, v in spec.get("options", {}).items()
        )
    )
    if not ok:
        raise ResultFileError(f"{result_path}: malformed leg spec {text[:80]!r}")
    name = spec["leg"]
    if not is_leg_name(name):
        p = Path(name)
        name = str(p if p.is_absolute() else result_path.parent / p)
    return name, dict(spec.get("options", {}))
