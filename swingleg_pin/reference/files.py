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

import numpy as np

from swingleg_pin.errors import (
    GaitDataError,
    InputFileError,
    InvalidParameterError,
    ResourceLimitError,
)
from swingleg_pin.limits import MAX_GAIT_BYTES
from swingleg_pin.validation import finite, read_text_file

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


def _read_table(path: Path) -> tuple[list[str], np.ndarray, dict[str, str]]:
    """``(column names, data (m, n), header key=value pairs)`` of a .mot/.sto/.csv file."""
    text = read_gait_text(path)
    lines = text.splitlines()
    header: dict[str, str] = {}
    start = 0
    if path.suffix.lower() in (".mot", ".sto"):
        for i, line in enumerate(lines):
            if line.strip().lower() == "endheader":
                start = i + 1
                break
            if "=" in line:
                key, _, value = line.partition("=")
                header[key.strip().lower()] = value.strip().lower()
        else:
            raise GaitDataError(f"{path}: OpenSim file without an 'endheader' line")
        comma = False
    else:
        comma = True
    body = [(i + 1, ln) for i, ln in enumerate(lines) if i >= start]
    body = [(n, ln) for n, ln in body if ln.strip() and not ln.lstrip().startswith("#")]
    if not body:
        raise GaitDataError(f"{path}: no column names and no data")
    names = _split(body[0][1], comma)
    rows = []
    for lineno, line in body[1:]:
        cells = _split(line, comma)
        if len(cells) != len(names):
            raise GaitDataError(
                f"{path}, line {lineno}: {len(cells)} values for {len(names)} columns"
            )
        try:
            rows.append([float(c) for c in cells])
        except ValueError:
            bad = next(c for c in cells if not _is_float(c))
            raise GaitDataError(f"{path}, line {lineno}: not a number: {bad!r}") from None
    data = np.array(rows, dtype=float).reshape(len(rows), len(names))
    return names, data, header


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


def read_gait_file(path: str | Path, columns: GaitColumns | None = None) -> GaitTrial:
    """Read a gait file (``.mot``, ``.sto`` or ``.csv``) into a :class:`GaitTrial`.

    Raises :class:`~swingleg_pin.errors.GaitDataError` naming the file and the
    problem: missing columns (listing those found), non-numeric cells, NaN or
    infinite values, non-increasing time, fewer than :data:`MIN_SAMPLES` rows,
    or undecidable angle units.
    """
    path = Path(path)
    cols = columns or GaitColumns()
    names, data, header = _read_table(path)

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
    pelvis = []
    for wanted, role in ((cols.pelvis_forward, "pelvis forward"), (cols.pelvis_up, "pelvis up")):
        if wanted is not None:
            pelvis.append(_find(names, wanted, path, role))
            picked.append(pelvis[-1])
        else:
            pelvis.append(None)
    angle_names = [hip_name, knee_name]
    optional_angles = []  # (column index, sign) of pelvis tilt and ankle, or None
    for wanted, sign, role in (
        (cols.pelvis_tilt, cols.pelvis_tilt_sign, "pelvis tilt"),
        (cols.ankle, cols.ankle_sign, "ankle angle"),
    ):
        if wanted is None:
            optional_angles.append(None)
            continue
        found = _find(names, wanted, path, role)
        picked.append(found)
        angle_names.append(found[1])
        optional_angles.append((found[0], sign))

    if data.shape[0] < MIN_SAMPLES:
        raise GaitDataError(
            f"{path}: {data.shape[0]} samples, too few (need at least {MIN_SAMPLES})"
        )
    for index, name in picked:
        bad = np.flatnonzero(~np.isfinite(data[:, index]))
        if bad.size:
            raise GaitDataError(
                f"{path}: column {name!r} has a non-finite value ({data[bad[0], index]}) "
                f"in data row {bad[0] + 1}"
            )
    t = data[:, i_time].copy()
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
    hip = cols.hip_sign * scale * data[:, i_hip]
    knee = cols.knee_sign * scale * data[:, i_knee]
    fwd, up = (None if p is None else data[:, p[0]].copy() for p in pelvis)
    pelvis_tilt, dorsiflexion = (
        None if a is None else a[1] * scale * data[:, a[0]] for a in optional_angles
    )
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
    )


def _angle_scale(
    cols: GaitColumns, header: dict[str, str], angle_names: tuple[str, ...], path: Path
) -> float:
    if cols.degrees is not None:
        return math.pi / 180.0 if cols.degrees else 1.0
    if "indegrees" in header:
        return math.pi / 180.0 if header["indegrees"].startswith("y") else 1.0
    suffixes = {name.rsplit("_", 1)[-1] for name in angle_names}
    if suffixes == {"deg"}:
        return math.pi / 180.0
    if suffixes == {"rad"}:
        return 1.0
    raise GaitDataError(
        f"{path}: cannot tell whether {', '.join(angle_names)} are in degrees or radians "
        "(no inDegrees header, no _deg/_rad suffix); say so with GaitColumns(degrees=...)"
    )
