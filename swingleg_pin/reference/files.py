"""Read gait kinematics from OpenSim ``.mot``/``.sto`` files and CSV files.

Column names, units and sign conventions are parameters (:class:`GaitColumns`);
the defaults read OpenSim's Gait2354/Gait2392 coordinates (``hip_flexion_r``
positive = flexion, ``knee_angle_r`` negative = flexion). What comes back is a
:class:`GaitTrial` in SI units with clinical signs (see
:mod:`swingleg_pin.conventions`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import NoReturn

import numpy as np

from swingleg_pin.errors import (
    GaitDataError,
    InputFileError,
    InvalidParameterError,
    ResourceLimitError,
)
from swingleg_pin.limits import MAX_GAIT_BYTES
from swingleg_pin.validation import finite, read_text_file, text_file

#: Fewest samples accepted in a file.
MIN_SAMPLES = 8

_TIME_CANDIDATES = ("time", "time_s", "cycle_percent")


@dataclass(frozen=True)
class GaitColumns:
    """Where the angles are in a file and what they mean.

    A name matches a column exactly or with a unit suffix (``_deg``, ``_rad``,
    ``_m``, ``_s``), so ``hip_flexion_r`` finds ``hip_flexion_r_deg``.

    Attributes:
        hip_flexion: column of the hip flexion angle.
        knee: column of the knee angle.
        time: time column; ``None`` picks ``time``, ``time_s`` or ``cycle_percent``
            (the last gives time as a fraction of the cycle, 0..1).
        hip_sign: hip flexion = ``hip_sign`` x column.
        knee_sign: knee flexion = ``knee_sign`` x column (-1 for OpenSim's knee_angle).
        degrees: whether angles are in degrees; ``None`` reads it from the file
            (``inDegrees`` in an OpenSim header, or a ``_deg``/``_rad`` suffix).
        pelvis_forward, pelvis_up: optional columns of the pelvis translation (m).
        pelvis_tilt: optional column of the pelvis tilt; when given, the thigh's
            absolute angle becomes hip flexion + tilt (see
            :mod:`swingleg_pin.conventions`); ``None`` keeps the pelvis upright.
        pelvis_tilt_sign: posterior tilt = ``pelvis_tilt_sign`` x column (+1 for
            OpenSim's ``pelvis_tilt``).
        ankle: optional column of the ankle angle, for legs with an ankle joint;
            ``None`` holds the ankle at its zero.
        ankle_sign: dorsiflexion (toes up) = ``ankle_sign`` x column (+1 for
            OpenSim's ``ankle_angle_r``).
    """

    hip_flexion: str = "hip_flexion_r"
    knee: str = "knee_angle_r"
    time: str | None = None
    hip_sign: float = 1.0
    knee_sign: float = -1.0
    degrees: bool | None = None
    pelvis_forward: str | None = None
    pelvis_up: str | None = None
    pelvis_tilt: str | None = None
    pelvis_tilt_sign: float = 1.0
    ankle: str | None = None
    ankle_sign: float = 1.0

    def __post_init__(self) -> None:
        columns = ("hip_flexion", "knee", "time", "pelvis_forward", "pelvis_up", "pelvis_tilt")
        for name in (*columns, "ankle"):
            value = getattr(self, name)
            optional = name not in ("hip_flexion", "knee")
            if not ((optional and value is None) or (isinstance(value, str) and value)):
                raise InvalidParameterError(
                    f"gait column {name} must be a column name, got {value!r}"
                )
        if self.ankle is not None and not (isinstance(self.ankle, str) and self.ankle):
            raise InvalidParameterError(
                f"gait column ankle must be a column name, got {self.ankle!r}"
            )
        for name, flag_name in _SIGN_OPTIONS.items():
            sign = finite(getattr(self, name), f"{name} ({flag_name})")
            if sign == 0.0:
                raise InvalidParameterError(f"{name} ({flag_name}) must not be 0")
        if self.degrees is not None and not isinstance(self.degrees, bool):
            raise InvalidParameterError(
                f"degrees must be True, False or None, got {self.degrees!r}"
            )


_SIGN_OPTIONS = {
    "hip_sign": "--hip-sign",
    "knee_sign": "--knee-sign",
    "pelvis_tilt_sign": "--pelvis-tilt-sign",
    "ankle_sign": "--ankle-sign",
}


@dataclass(frozen=True)
class GaitTrial:
    """Sagittal gait kinematics, SI units and clinical signs.

    Attributes:
        time: strictly increasing sample times, shape (m,): seconds, or the
            cycle fraction 0..1 when ``cycle_time`` is True.
        hip_flexion: rad, positive = flexion, shape (m,).
        knee_flexion: rad, positive = flexion, 0 = straight, shape (m,).
        pelvis_forward, pelvis_up: m, shape (m,), or None.
        cycle_time: True when ``time`` is a fraction of one gait cycle.
        source: where the data came from.
        pelvis_tilt: rad, positive = posterior tilt, shape (m,), or None (upright).
        ankle_dorsiflexion: rad, positive = toes up, shape (m,), or None.
        time_column: name of the file's time column (for messages).
    """

    time: np.ndarray
    hip_flexion: np.ndarray
    knee_flexion: np.ndarray
    pelvis_forward: np.ndarray | None = None
    pelvis_up: np.ndarray | None = None
    cycle_time: bool = False
    source: str = ""
    pelvis_tilt: np.ndarray | None = None
    ankle_dorsiflexion: np.ndarray | None = None
    time_column: str = "time"

    @property
    def duration(self) -> float:
        """Span of the samples (s, or cycle fraction)."""
        return float(self.time[-1] - self.time[0])


def read_gait_text(path: Path) -> str:
    """The text of a gait file (regular file, at most ``MAX_GAIT_BYTES``, UTF-8 with or
    without a byte-order mark), or :class:`GaitDataError`."""
    try:
        return read_text_file(path, "gait file", MAX_GAIT_BYTES)
    except ResourceLimitError:
        raise
    except InputFileError as exc:
        raise GaitDataError(str(exc)) from None


def _split(line: str, comma: bool) -> list[str]:
    return [c.strip() for c in line.split(",")] if comma else line.split()


#: Extensions read as OpenSim storage files and as CSV; others need ``file_format``.
OPENSIM_SUFFIXES = (".mot", ".sto")
CSV_SUFFIXES = (".csv",)
_MAX_HEADER_LINES = 10_000
#: Data lines of a gait file parsed at a time (:func:`_read_columns`).
ROWS_PER_BLOCK = 1 << 16


def _table_format(path: Path, file_format: str | None) -> bool:
    """True for an OpenSim file, False for CSV; refuse an unknown extension."""
    if file_format is not None:
        if file_format not in ("csv", "mot", "sto"):
            raise GaitDataError(f"file format must be csv, mot or sto, got {file_format!r}")
        return file_format != "csv"
    suffix = path.suffix.lower()
    if suffix in OPENSIM_SUFFIXES:
        return True
    if suffix in CSV_SUFFIXES:
        return False
    raise GaitDataError(
        f"{path}: unknown gait file type {suffix or '(no extension)'!r}: .mot, .sto, .csv or "
        ".json; to read it as CSV or OpenSim say so (file_format='csv'; on the command "
        "line --format csv beside --gait; walk's --reference reads by extension alone)"
    )


def _read_header(path: Path, opensim: bool) -> tuple[list[str], int, dict[str, tuple[str, int]]]:
    """``(column names, line of the names, header key -> (value, line))`` of a gait file: an
    OpenSim header up to ``endheader``, then the first line that is not blank or a comment."""
    header: dict[str, tuple[str, int]] = {}
    try:
        with path.open(encoding="utf-8-sig", newline="") as f:
            lineno = 0
            if opensim:
                for line in f:
                    lineno += 1
                    if line.strip().lower() == "endheader":
                        break
                    if "=" in line:
                        key, _, value = line.partition("=")
                        header[key.strip().lower()] = (value.strip(), lineno)
                    if lineno > _MAX_HEADER_LINES:
                        raise GaitDataError(f"{path}: no 'endheader' in {lineno} lines")
                else:
                    raise GaitDataError(f"{path}: OpenSim file without an 'endheader' line")
            for line in f:
                lineno += 1
                if line.strip() and not line.lstrip().startswith("#"):
                    return _split(line, not opensim), lineno, header
                if lineno > _MAX_HEADER_LINES:
                    break
    except UnicodeDecodeError as exc:
        raise GaitDataError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise GaitDataError(f"{path}: cannot read gait file: {exc.strerror or exc}") from None
    raise GaitDataError(f"{path}: no column names and no data")


def _read_columns(
    path: Path, opensim: bool, names: list[str], start: int, wanted: list[int]
) -> dict[int, np.ndarray]:
    """The columns ``wanted`` (indices into ``names``) of the data rows after line ``start``, as
    float64 arrays (m,), read block by block: only those columns are kept.

    Each block of ``ROWS_PER_BLOCK`` lines is parsed by ``numpy.loadtxt`` (C speed,
    every cell of the block checked, comments and blank lines skipped) and only the
    wanted columns are kept, so the memory a read takes is the kept columns plus
    one block, whatever the file's size and width. A row that does not parse (a
    cell that is not a number, a row of another length) is named by line and cell
    (:func:`_raise_bad_row`). (``pyarrow.csv`` was measured too: about 8x faster on
    a 1.7-million-row file, but 2-4x this reader's peak memory, and it reads
    neither comments nor OpenSim's runs of blanks; docs/edges.md.)
    """
    keep = sorted(set(wanted))
    columns = _Columns(keep, path.stat().st_size)
    block: list[str] = []
    try:
        with path.open(encoding="utf-8-sig", newline="") as f:
            for _ in range(start):
                f.readline()
            for line in f:
                block.append(line)
                if len(block) == ROWS_PER_BLOCK:
                    _parse_block(block, path, opensim, names, start, columns)
                    block = []
            _parse_block(block, path, opensim, names, start, columns)
    except UnicodeDecodeError as exc:
        raise GaitDataError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    return columns.result()


class _Columns:
    """The kept columns of a read, filled block by block into arrays sized from the file's
    bytes per line (grown by half when a file holds more rows than its first block
    suggests), so no column is ever held twice."""

    def __init__(self, keep: list[int], file_bytes: int) -> None:
        self.keep, self.file_bytes = keep, file_bytes
        self.rows = 0
        self.arrays: dict[int, np.ndarray] = {}

    def add(self, data: np.ndarray, block_bytes: int) -> None:
        n = data.shape[0]
        if not self.arrays:
            per_row = max(block_bytes / max(n, 1), 1.0)
            capacity = max(n, int(1.05 * self.file_bytes / per_row) + 16)
            self.arrays = {k: np.empty(capacity) for k in self.keep}
        capacity = next(iter(self.arrays.values())).size
        if self.rows + n > capacity:
            grown = max(self.rows + n, int(1.5 * capacity))
            for k in self.keep:
                self.arrays[k] = np.resize(self.arrays[k], grown)
        for k in self.keep:
            self.arrays[k][self.rows : self.rows + n] = data[:, k]
        self.rows += n

    def result(self) -> dict[int, np.ndarray]:
        """The columns, ``rows`` long (views of their arrays: at most 5 % more is held)."""
        return {k: self.arrays[k][: self.rows] if self.arrays else np.empty(0) for k in self.keep}


def _parse_block(
    block: list[str], path: Path, opensim: bool, names: list[str], start: int, columns: _Columns
) -> None:
    """Parse a block of data lines; add its kept columns to ``columns``."""
    if not block:
        return
    try:
        data = np.loadtxt(
            block, delimiter=None if opensim else ",", comments="#", ndmin=2, dtype=float
        )
    except ValueError:
        data = None
    if data is None or (data.size and data.shape[1] != len(names)):
        _raise_bad_row(path, start, len(names), not opensim)
    assert data is not None  # _raise_bad_row raised otherwise
    if data.size:
        columns.add(data, sum(len(line) for line in block))


def regular_file_checked(path: Path) -> None:
    """A gait file is a regular file under the size cap, and not binary (its head is read)."""
    try:
        text_file(path, "gait file", MAX_GAIT_BYTES, head=1 << 16)
    except ResourceLimitError:
        raise
    except InputFileError as exc:
        raise GaitDataError(str(exc)) from None


def _raise_bad_row(path: Path, start: int, columns: int, comma: bool) -> NoReturn:
    """Find and name the first data line ``numpy.loadtxt`` could not read."""
    with path.open(encoding="utf-8-sig", newline="") as f:
        for lineno, line in enumerate(f, start=1):
            if lineno <= start or not line.strip() or line.lstrip().startswith("#"):
                continue
            cells = _split(line.split("#", 1)[0], comma)
            if len(cells) != columns:
                raise GaitDataError(
                    f"{path}, line {lineno}: {len(cells)} values for {columns} columns"
                )
            bad = next((c for c in cells if not _is_float(c)), None)
            if bad is not None:
                raise GaitDataError(f"{path}, line {lineno}: not a number: {bad!r}")
    raise GaitDataError(f"{path}: unreadable data rows")


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _find(names: list[str], wanted: str, path: Path, role: str) -> tuple[int, str]:
    for suffix in ("", "_deg", "_rad", "_m", "_s"):
        if wanted + suffix in names:
            return names.index(wanted + suffix), wanted + suffix
    raise GaitDataError(
        f"{path}: no column {wanted!r} for the {role} (columns found: {', '.join(names)})"
    )


def read_gait_file(
    path: str | Path, columns: GaitColumns | None = None, file_format: str | None = None
) -> GaitTrial:
    """Read a gait file (``.mot``, ``.sto`` or ``.csv``) into a :class:`GaitTrial`.

    ``file_format`` (``"csv"``, ``"mot"``, ``"sto"``) reads a file with another
    extension; without it such a file is refused.

    Raises :class:`~swingleg_pin.errors.GaitDataError` naming the file and the
    problem: missing columns (listing those found), non-numeric cells, NaN or
    infinite values, non-increasing time, fewer than :data:`MIN_SAMPLES` rows,
    undecidable or conflicting angle units (an ``inDegrees`` other than yes or
    no, a unit that contradicts the header), or angles implausible for their
    unit (see :data:`PLAUSIBLE_DEG`).
    """
    path = Path(path)
    cols = columns or GaitColumns()
    regular_file_checked(path)
    opensim = _table_format(path, file_format)
    names, start, header = _read_header(path, opensim)

    if cols.time is None:
        found = [n for n in _TIME_CANDIDATES if n in names]
        if not found:
            raise GaitDataError(
                f"{path}: no time column (looked for {', '.join(_TIME_CANDIDATES)}; "
                f"columns found: {', '.join(names)})"
            )
        i_time, time_name = names.index(found[0]), found[0]
    else:
        i_time, time_name = _find(names, cols.time, path, "time")
    i_hip, hip_name = _find(names, cols.hip_flexion, path, "hip flexion")
    i_knee, knee_name = _find(names, cols.knee, path, "knee angle")
    picked = [(i_time, time_name), (i_hip, hip_name), (i_knee, knee_name)]
    pelvis: list[tuple[int, str] | None] = []
    for wanted, role in ((cols.pelvis_forward, "pelvis forward"), (cols.pelvis_up, "pelvis up")):
        if wanted is not None:
            column = _find(names, wanted, path, role)
            pelvis.append(column)
            picked.append(column)
        else:
            pelvis.append(None)
    angle_names = [hip_name, knee_name]
    optional_angles: list[tuple[int, float] | None] = []  # (column, sign) of tilt and ankle
    for wanted, sign, role in (
        (cols.pelvis_tilt, cols.pelvis_tilt_sign, "pelvis tilt"),
        (cols.ankle, cols.ankle_sign, "ankle angle"),
    ):
        if wanted is None:
            optional_angles.append(None)
            continue
        index, name = _find(names, wanted, path, role)
        picked.append((index, name))
        angle_names.append(name)
        optional_angles.append((index, sign))

    data = _read_columns(path, opensim, names, start, [index for index, _ in picked])
    rows = data[i_time].size
    if rows < MIN_SAMPLES:
        raise GaitDataError(f"{path}: {rows} samples, too few (need at least {MIN_SAMPLES})")
    for index, name in picked:
        bad = np.flatnonzero(~np.isfinite(data[index]))
        if bad.size:
            raise GaitDataError(
                f"{path}: column {name!r} has a non-finite value ({data[index][bad[0]]}) "
                f"in data row {bad[0] + 1}"
            )
    t = data[i_time]
    steps = np.diff(t)
    if np.any(steps <= 0.0):
        k = int(np.flatnonzero(steps <= 0.0)[0])
        raise GaitDataError(
            f"{path}: time column {time_name!r} is not strictly increasing "
            f"(data rows {k + 1} and {k + 2}: {t[k]} then {t[k + 1]})"
        )
    cycle = time_name == "cycle_percent"
    if cycle:
        t = t / 100.0

    scale = _angle_scale(cols, header, tuple(angle_names), path)
    taken: set[int] = {i_time}

    def own(index: int) -> np.ndarray:
        """Column ``index`` to scale in place (a copy if another role has it already)."""
        column = data[index] if index not in taken else data[index].copy()
        taken.add(index)
        return column

    hip, knee = own(i_hip), own(i_knee)
    hip *= cols.hip_sign * scale
    knee *= cols.knee_sign * scale
    _check_plausible(path, hip, hip_name, "hip_flexion", scale)
    _check_plausible(path, knee, knee_name, "knee_flexion", scale)
    fwd, up = (None if p is None else own(p[0]) for p in pelvis)
    pelvis_tilt, dorsiflexion = (None if a is None else own(a[0]) for a in optional_angles)
    for values, a in zip((pelvis_tilt, dorsiflexion), optional_angles, strict=True):
        if values is not None and a is not None:
            values *= a[1] * scale
    for values, what, optional in zip(
        (pelvis_tilt, dorsiflexion),
        ("pelvis_tilt", "ankle_dorsiflexion"),
        optional_angles,
        strict=True,
    ):
        if values is not None and optional is not None:
            _check_plausible(path, values, names[optional[0]], what, scale)
    return GaitTrial(
        t,
        hip,
        knee,
        fwd,
        up,
        cycle_time=cycle,
        source=str(path),
        pelvis_tilt=pelvis_tilt,
        ankle_dorsiflexion=dorsiflexion,
        time_column=time_name,
    )


#: Ranges of clinical angles (deg, sign conventions applied) beyond which a column is taken
#: to be in the wrong unit or sign and refused: (least, most).
PLAUSIBLE_DEG = {
    "hip_flexion": (-150.0, 150.0),
    "knee_flexion": (-30.0, 180.0),  # hyperextension beyond 30 deg, flexion beyond 180 deg
    "pelvis_tilt": (-90.0, 90.0),
    "ankle_dorsiflexion": (-90.0, 90.0),
}


def _check_plausible(path: Path, values: np.ndarray, column: str, what: str, scale: float) -> None:
    lo, hi = PLAUSIBLE_DEG[what]
    if lo <= math.degrees(float(values.min())) and math.degrees(float(values.max())) <= hi:
        return  # (the extremes alone: no copy of a long column)
    deg = np.degrees(values)
    k = int(np.argmax(np.maximum(lo - deg, deg - hi)))
    unit = "rad" if scale == 1.0 else "deg"
    hint = ""
    if lo <= -deg[k] <= hi:
        hint = "; is its sign right? (--hip-sign, --knee-sign, ...)"
    elif unit == "rad" and lo <= deg[k] * math.pi / 180 <= hi:
        hint = "; are the angles in degrees? (--angle-unit deg, GaitColumns(degrees=True))"
    raise GaitDataError(
        f"{path}: column {column!r} read in {unit} gives {what.replace('_', ' ')} of "
        f"{deg[k]:.4g} deg in data row {k + 1}, outside the plausible {lo:g} to {hi:g} deg{hint}"
    )


def _angle_scale(
    cols: GaitColumns,
    header: dict[str, tuple[str, int]],
    angle_names: tuple[str, ...],
    path: Path,
) -> float:
    in_degrees = None
    if "indegrees" in header:
        value, line = header["indegrees"]
        if value.lower() not in ("yes", "no"):
            raise GaitDataError(
                f"{path}, line {line}: inDegrees={value!r}; OpenSim writes yes or no"
            )
        in_degrees = value.lower() == "yes"
        if cols.degrees is not None and cols.degrees != in_degrees:
            raise GaitDataError(
                f"{path}: --angle-unit {'deg' if cols.degrees else 'rad'} contradicts the "
                f"file's inDegrees={value} (line {line})"
            )
    if cols.degrees is not None:
        return math.pi / 180.0 if cols.degrees else 1.0
    if in_degrees is not None:
        return math.pi / 180.0 if in_degrees else 1.0
    suffixes = {name.rsplit("_", 1)[-1] for name in angle_names}
    if suffixes == {"deg"}:
        return math.pi / 180.0
    if suffixes == {"rad"}:
        return 1.0
    raise GaitDataError(
        f"{path}: cannot tell whether {', '.join(angle_names)} are in degrees or radians "
        "(no inDegrees header, no _deg/_rad suffix); say so: --angle-unit deg or rad on the "
        "command line, GaitColumns(degrees=True or False) in Python"
    )
