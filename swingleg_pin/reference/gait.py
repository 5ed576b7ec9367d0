"""Gait references: clinical gait cycles and the joint trajectories they ask of a leg.

A :class:`ClinicalGait` is one gait cycle as Fourier series over the cycle
fraction (period 1): hip and knee flexion (rad) and, optionally, the pelvis's
forward and vertical oscillation (m, zero mean). :func:`gait_reference` turns it
into a :class:`JointReference` for a given leg, stride duration and walking
speed: desired ``q``, ``v`` and ``a`` that are analytic for all time.

The default gait, :func:`normal_gait`, is shipped as coefficients in
``reference/normal_gait.json``, fitted by ``scripts/fit_gait.py`` from the
normal-gait cycle and the measured trial described there.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np

from swingleg_pin.errors import GaitDataError, InvalidParameterError, SwingLegError
from swingleg_pin.limits import STRIDE_RANGE_S
from swingleg_pin.reference.files import GaitColumns, GaitTrial, read_gait_file, read_gait_text
from swingleg_pin.reference.fourier import FourierSeries, estimate_period, fit_fourier
from swingleg_pin.reference.spline import DEFAULT_SMOOTHING_HZ, SplineSeries, smooth_channels
from swingleg_pin.reference.strides import Strides, detect_strides, mean_cycle, phase_of
from swingleg_pin.validation import finite, in_range, positive

if TYPE_CHECKING:
    from swingleg_pin.leg import Leg

#: A desired motion at one time, ``(q_d, v_d, a_d)`` (rad or m, per s, per s^2), each (nv,).
Desired = tuple[np.ndarray, np.ndarray, np.ndarray]

Follow = Literal["cycle", "trial"]

#: A typical adult stride (heel strike to heel strike of the same foot), s.
DEFAULT_STRIDE_S = 1.1
#: Toe-off as a fraction of the gait cycle (heel strike = 0): swing is the last 40 %
#: of a normal walking cycle (Perry & Burnfield 2010, Gait Analysis, ch. 1).
TOE_OFF_FRACTION = 0.60
#: A typical adult walking speed, m/s.
DEFAULT_SPEED = 1.3
#: Harmonics used for the joint angles and the pelvis motion.
ANGLE_HARMONICS = 10
PELVIS_HARMONICS = 4


@dataclass(frozen=True)
class FitReport:
    """How a reference follows its source trial (the JSON summary's ``reference`` section).

    Attributes:
        follow: ``"cycle"`` (the mean cycle, periodic) or ``"trial"`` (the trial itself).
        stride_s: mean stride duration (s), None for a cycle-fraction file.
        strides_detected: complete strides used (1 for a one-stride trial, 0 for a
            cycle-fraction file).
        stride_sd_s: standard deviation of the stride durations (s), or None.
        stride_source: ``"detected"``, ``"given"``, ``"one stride"``, ``"cycle"`` or ``"trial"``.
        estimate_at_edge: the period estimate lies at an end of its search range.
        residual: per coordinate, ``(max, rms)`` of the reference minus the file's
            own samples (rad for angles, m for the pelvis).
        between_stride_sd: per coordinate, the RMS over the cycle of the
            between-stride standard deviation (``cycle`` with several strides), or None.
        speed_m_s: mean forward speed from the pelvis forward column, or None.
    """

    follow: str
    stride_s: float | None
    strides_detected: int
    stride_sd_s: float | None
    stride_source: str
    estimate_at_edge: bool
    residual: dict[str, tuple[float, float]]
    between_stride_sd: dict[str, float] | None
    speed_m_s: float | None

    def angle_residual_deg(self) -> dict[str, tuple[float, float]]:
        """``residual`` of the angle coordinates, in degrees."""
        return {
            k: (math.degrees(a), math.degrees(b))
            for k, (a, b) in self.residual.items()
            if k in ANGLE_COORDINATES
        }

    def as_dict(self) -> dict[str, object]:
        """JSON-ready: angles in degrees, the pelvis in metres."""
        residual_deg = self.angle_residual_deg()
        doc: dict[str, object] = {
            "follow": self.follow,
            "stride_s": self.stride_s,
            "strides_detected": self.strides_detected,
            "stride_sd_s": self.stride_sd_s,
            "stride_source": self.stride_source,
            "estimate_at_edge": self.estimate_at_edge,
            "fit_residual_deg": {k: {"max": a, "rms": b} for k, (a, b) in residual_deg.items()},
            "fit_residual_m": {
                k: {"max": a, "rms": b}
                for k, (a, b) in self.residual.items()
                if k not in ANGLE_COORDINATES
            },
        }
        if self.between_stride_sd is not None:
            doc["between_stride_sd_deg"] = {
                k: math.degrees(v)
                for k, v in self.between_stride_sd.items()
                if k in ANGLE_COORDINATES
            }
        return doc

    def worst_rms_deg(self) -> tuple[str, float]:
        """The angle coordinate with the largest RMS residual, and that residual (deg)."""
        rms = {k: b for k, (_, b) in self.angle_residual_deg().items()}
        worst = max(rms, key=rms.__getitem__)
        return worst, rms[worst]


#: Coordinates of a gait trial that are angles (the others, pelvis_forward and pelvis_up, are m).
ANGLE_COORDINATES = ("hip_flexion", "knee_flexion", "pelvis_tilt", "ankle_dorsiflexion")


#: Lowest sampling rate of a trial followed as it is (Hz).
MIN_TRIAL_RATE_HZ = 20.0
#: Fewest samples per stride a trial must have.
MIN_SAMPLES_PER_STRIDE = 20


def _check_time_unit(trial: GaitTrial, stride_s: float) -> None:
    """Refuse a stride outside ``STRIDE_RANGE_S`` or sampled too coarsely, naming the time
    column and the likely unit."""
    column, (lo, hi) = trial.time_column, STRIDE_RANGE_S
    if not lo <= stride_s <= hi:
        if stride_s > hi:
            hint = f"; is {column!r} in milliseconds?" if stride_s > 100 else ""
        else:
            hint = f"; is {column!r} in minutes, or the trial too short?"
        raise GaitDataError(
            f"{trial.source}: time column {column!r} gives a stride of {stride_s:.4g} s, outside "
            f"{lo:g}-{hi:g} s{hint}"
        )
    per_stride = stride_s / float(np.median(np.diff(trial.time)))
    if per_stride < MIN_SAMPLES_PER_STRIDE:
        raise GaitDataError(
            f"{trial.source}: time column {column!r} gives {per_stride:.3g} samples per stride "
            f"of {stride_s:.3g} s, fewer than {MIN_SAMPLES_PER_STRIDE}"
        )


def _trial_channels(trial: GaitTrial) -> tuple[list[np.ndarray], list[str | None]]:
    """The six channels of a trial (hip, knee, pelvis forward, up, tilt, ankle), zeros where
    the file has none, and their names (None for the missing)."""
    zero = np.zeros_like(trial.time)
    data = [
        ("hip_flexion", trial.hip_flexion),
        ("knee_flexion", trial.knee_flexion),
        ("pelvis_forward", trial.pelvis_forward),
        ("pelvis_up", trial.pelvis_up),
        ("pelvis_tilt", trial.pelvis_tilt),
        ("ankle_dorsiflexion", trial.ankle_dorsiflexion),
    ]
    channels = [zero.copy() if v is None else np.asarray(v, dtype=float).copy() for _, v in data]
    names = [None if v is None else n for n, v in data]
    return channels, names


def _present_channels(trial: GaitTrial) -> tuple[list[np.ndarray | None], tuple[str, ...]]:
    """The six channels of :func:`_trial_channels` as the trial's own arrays (not copied), None
    where the file has no such column, and the six names (a missing channel's is not read)."""
    data = (trial.hip_flexion, trial.knee_flexion, trial.pelvis_forward, trial.pelvis_up,
            trial.pelvis_tilt, trial.ankle_dorsiflexion)  # fmt: skip
    names = ("hip_flexion", "knee_flexion", "pelvis_forward", "pelvis_up", "pelvis_tilt",
             "ankle_dorsiflexion")  # fmt: skip
    return [None if v is None else np.asarray(v, dtype=float) for v in data], names


def _zero_series(harmonics: int) -> FourierSeries:
    """The fit of a channel the file does not have: zero, with ``harmonics`` harmonics."""
    return FourierSeries(1.0, np.zeros(1), np.zeros((1, harmonics)), np.zeros((1, harmonics)))


#: Samples a fit residual is evaluated over at a time (bounded memory for long trials).
RESIDUAL_CHUNK = 1 << 16


def _stride_residual(
    fit: FourierSeries, t: np.ndarray, strides: Strides, values: np.ndarray
) -> tuple[float, float]:
    """``(max |e|, sqrt(mean(e^2)))`` of ``e = fit(phase) - values`` over the samples inside a
    detected stride (:func:`~swingleg_pin.reference.strides.phase_of`), in chunks."""
    worst, squares, count = 0.0, 0.0, 0
    for a in range(0, t.size, RESIDUAL_CHUNK):
        inside, phase = phase_of(t[a : a + RESIDUAL_CHUNK], strides)
        err = fit.sample(phase[inside])[0] - values[a : a + RESIDUAL_CHUNK][inside]
        if err.size:
            worst = max(worst, float(np.abs(err).max()))
            squares += float(np.dot(err, err))
            count += err.size
    return worst, math.sqrt(squares / count)


def _fit_residual(
    fit: FourierSeries, fraction: np.ndarray, values: np.ndarray, use: np.ndarray
) -> tuple[float, float]:
    """``(max |e|, sqrt(mean(e^2)))`` of ``e = fit(fraction) - values[use]``, in chunks."""
    picked = np.flatnonzero(use)
    worst, squares = 0.0, 0.0
    for a in range(0, picked.size, RESIDUAL_CHUNK):
        rows = picked[a : a + RESIDUAL_CHUNK]
        err = fit.sample(fraction[a : a + RESIDUAL_CHUNK])[0] - values[rows]
        worst = max(worst, float(np.abs(err).max()))
        squares += float(np.dot(err, err))
    return worst, math.sqrt(squares / picked.size)


def _progression(t: np.ndarray, forward: np.ndarray, strides: Strides) -> tuple[float, np.ndarray]:
    """``(speed, oscillation)`` of a pelvis forward position: its mean slope over whole
    strides (from stride start to stride end, exact for a periodic oscillation) and the
    position less that progression (its mean goes with the fit's constant term, which the
    cycle's pelvis drops)."""
    a, b = strides.starts[0], strides.starts[-1]  # one stride: the trial's ends
    xa, xb = np.interp([a, b], t, forward)
    speed = float((xb - xa) / (b - a))
    return speed, forward - speed * t


@dataclass(frozen=True)
class MeasuredGait:
    """A measured trial followed as it is (``follow="trial"``): smoothed, over its own span.

    Attributes:
        channels: the six channels of :func:`_trial_channels` (hip and knee
            flexion, pelvis forward oscillation and height about their means,
            pelvis tilt, ankle dorsiflexion; rad and m) plus a constant 1, as a
            smoothing spline over time from 0 (the trial's first sample) to its end.
        name: label for reports.
        speed: mean forward speed from the pelvis forward column (m/s), or None.
        has_pelvis, has_tilt, has_ankle: which optional columns the file had.
        fit: the smoothing residual against the file's samples.
    """

    channels: SplineSeries
    name: str
    speed: float | None
    has_pelvis: bool
    has_tilt: bool
    has_ankle: bool
    fit: FitReport

    @property
    def duration(self) -> float:
        """Span of the trial (s)."""
        return self.channels.duration

    @classmethod
    def from_trial(
        cls, trial: GaitTrial, cutoff_hz: float = DEFAULT_SMOOTHING_HZ, name: str | None = None
    ) -> MeasuredGait:
        """Smooth a trial in seconds (see :mod:`swingleg_pin.reference.spline`)."""
        if trial.cycle_time:
            raise GaitDataError(
                f"{trial.source}: a cycle-percent file has no time of its own to follow; "
                "use follow='cycle'"
            )
        positive(cutoff_hz, "smoothing cutoff (Hz)")
        dt = float(np.median(np.diff(trial.time)))
        if dt > 1.0 / MIN_TRIAL_RATE_HZ:
            hint = " (is it in milliseconds?)" if dt > 1.0 else ""
            raise GaitDataError(
                f"{trial.source}: time column {trial.time_column!r} spaces samples "
                f"{dt:.4g} s apart{hint}: a trial to follow needs {MIN_TRIAL_RATE_HZ:g} Hz or more"
            )
        t = trial.time - trial.time[0]
        channels, names = _trial_channels(trial)
        speed = None
        if trial.pelvis_forward is not None:
            speed = float(np.polyfit(t, trial.pelvis_forward, 1)[0])
            osc = trial.pelvis_forward - speed * t
            channels[2] = osc - osc.mean()
        if trial.pelvis_up is not None:
            channels[3] = channels[3] - channels[3].mean()
        series = smooth_channels(t, np.vstack([*channels, np.ones_like(t)]), cutoff_hz)
        smoothed = series.sample(t)
        residual = {
            what: (float(np.abs(e).max()), float(np.sqrt(np.mean(e**2))))
            for what, e in zip(names, smoothed[:6] - np.vstack(channels), strict=True)
            if what is not None
        }
        report = FitReport("trial", None, 0, None, "trial", False, residual, None, speed)
        return cls(
            series,
            name or Path(trial.source).stem or "trial",
            speed,
            trial.pelvis_forward is not None or trial.pelvis_up is not None,
            trial.pelvis_tilt is not None,
            trial.ankle_dorsiflexion is not None,
            report,
        )


@dataclass(frozen=True)
class ClinicalGait:
    """One gait cycle over the cycle fraction ``s`` in [0, 1) (period 1).

    Attributes:
        angles: channels ``(hip_flexion, knee_flexion)``, rad.
        pelvis: channels ``(forward, up)`` of the pelvis oscillation about its
            mean, m; ``None`` when the data had none.
        name: label for reports.
        stride_s: the stride duration of the source data (s), if it had one.
        pelvis_tilt: one channel, the pelvis tilt (rad, positive = posterior),
            added to the thigh's absolute angle; ``None``: pelvis upright.
        ankle: one channel, ankle dorsiflexion (rad, positive = toes up), for
            legs with an ankle joint; ``None``: the ankle is held at its zero.
        speed: mean forward speed of the pelvis in the source data (m/s), if it
            had a pelvis forward column.
        fit: how well the cycle fits its source trial, if it came from one.
    """

    angles: FourierSeries
    pelvis: FourierSeries | None = None
    name: str = "gait"
    stride_s: float | None = None
    pelvis_tilt: FourierSeries | None = None
    ankle: FourierSeries | None = None
    speed: float | None = None
    fit: FitReport | None = None

    def __post_init__(self) -> None:
        if self.angles.channels != 2 or self.angles.period != 1.0:
            raise GaitDataError("gait angles must be 2 channels with period 1 (cycle fraction)")
        if self.pelvis is not None and (self.pelvis.channels != 2 or self.pelvis.period != 1.0):
            raise GaitDataError("pelvis motion must be 2 channels with period 1 (cycle fraction)")
        for series, what in ((self.pelvis_tilt, "pelvis tilt"), (self.ankle, "ankle angle")):
            if series is not None and (series.channels != 1 or series.period != 1.0):
                raise GaitDataError(f"{what} must be 1 channel with period 1 (cycle fraction)")

    @classmethod
    def from_trial(
        cls,
        trial: GaitTrial,
        harmonics: int = ANGLE_HARMONICS,
        stride_s: float | None = None,
        name: str | None = None,
        stride_starts: Sequence[float] | None = None,
    ) -> ClinicalGait:
        """The mean gait cycle of a trial, fitted periodically (``follow="cycle"``).

        A trial timed as a cycle fraction (``cycle_percent``) is one cycle. A
        trial in seconds is cut into strides (:mod:`swingleg_pin.reference.strides`:
        the period from the autocorrelation over the whole record, the strides
        at the hip's maximum flexion, or at ``stride_starts``; with ``stride_s``
        only the events are searched); every stride is time-normalized to 0-100 %
        and their mean is fitted, the cycle starting at a stride's start. A trial
        of about one stride (no periodicity standing out) is fitted as one
        cycle from its first sample, its period the one whose Fourier fit leaves
        the least residual within 0.8-1.25 of the trial's span (or ``stride_s``).

        The result carries a :class:`FitReport` (``fit``): the strides, the fit
        residual against the trial's own samples and the between-stride spread.
        With a pelvis forward column, ``speed`` is its mean slope (m/s) and
        the forward oscillation is taken about that progression.
        """
        label = name or Path(trial.source).stem or "gait"
        if stride_s is not None:
            in_range(stride_s, STRIDE_RANGE_S, "stride duration (s)")
        t_abs = trial.time
        hip, knee = trial.hip_flexion, trial.knee_flexion
        strides: Strides | None = None  # a cycle file is one cycle: no strides to find
        if trial.cycle_time:
            keep = t_abs < t_abs[0] + 1.0 - 1e-9  # a cycle listing 0 % and 100 % repeats one
        else:
            keep = np.ones(t_abs.size, dtype=bool)
            starts = None if stride_starts is None else np.asarray(stride_starts, dtype=float)
            strides = detect_strides(t_abs, hip, knee, stride_s, starts, trial.source)
        channels, names = _present_channels(trial)  # the file's own columns, not copied
        speed = None
        if trial.pelvis_forward is not None and strides is not None:
            speed, channels[2] = _progression(t_abs, trial.pelvis_forward, strides)
        # the pelvis's oscillations are about their means: the fits' constant terms, dropped
        # below (the residuals, of fits with a constant term, do not depend on it)
        if strides is None or strides.source == "one stride":
            t = t_abs[keep] - t_abs[0]
            period = 1.0 if trial.cycle_time else (
                stride_s if stride_s is not None
                else estimate_period(t, np.vstack([hip, knee]), (0.8 * t[-1], 1.25 * t[-1]))
            )  # fmt: skip
            if not trial.cycle_time:
                _check_time_unit(trial, period)
            n = min(harmonics, (t.size - 1) // 2)
            fits = [
                _zero_series(n) if c is None else fit_fourier(t / period, c[keep], 1.0, n)
                for c in channels
            ]
            stride = None if trial.cycle_time else float(period)
            use, fraction = keep, t / period
            count, sd_s, cycle = (0 if trial.cycle_time else 1), None, None
        else:  # several strides: their mean cycle
            present = [c for c in channels if c is not None]
            cycle = mean_cycle(t_abs, present, strides)
            n = min(harmonics, (cycle.fraction.size - 1) // 2)
            rows = iter(zip(cycle.mean, cycle.sd, strict=True))
            fits = []
            spread: list[np.ndarray | None] = []
            for c in channels:
                if c is None:
                    fits.append(_zero_series(n))
                    spread.append(None)
                    continue
                mean, sd_row = next(rows)
                fits.append(fit_fourier(cycle.fraction, mean, 1.0, n))
                spread.append(sd_row)
            use, fraction = keep, None  # the residual finds each sample's phase, in chunks
            stride, count, sd_s = strides.period_s, strides.count, strides.sd_s
            _check_time_unit(trial, stride)
        residual = {}
        for k, values in enumerate(channels):
            if values is None:
                continue
            if fraction is not None:
                residual[names[k]] = _fit_residual(fits[k], fraction, values, use)
            else:
                assert strides is not None  # several strides: each sample at its own phase
                residual[names[k]] = _stride_residual(fits[k], t_abs, strides, values)
        sd = None
        if cycle is not None:
            sd = {
                names[k]: float(np.sqrt(np.mean(row**2)))
                for k, row in enumerate(spread)
                if row is not None
            }
        report = FitReport(
            follow="cycle",
            stride_s=stride,
            strides_detected=count,
            stride_sd_s=sd_s,
            stride_source="cycle" if strides is None else strides.source,
            estimate_at_edge=strides is not None and strides.at_edge,
            residual=residual,
            between_stride_sd=sd,
            speed_m_s=speed,
        )
        angles = FourierSeries.stack([fits[0], fits[1]])
        pelvis = None
        if trial.pelvis_forward is not None or trial.pelvis_up is not None:
            # the oscillation about the mean (a missing one of the two stays still)
            p = FourierSeries.stack([fits[2], fits[3]])
            m = min(PELVIS_HARMONICS, p.harmonics)
            pelvis = FourierSeries(1.0, np.zeros(2), p.cos[:, :m], p.sin[:, :m])
        tilt = fits[4] if trial.pelvis_tilt is not None else None
        ankle = fits[5] if trial.ankle_dorsiflexion is not None else None
        return cls(angles, pelvis, label, stride, tilt, ankle, speed=speed, fit=report)

    def sample_deg(self, fraction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(hip_flexion_deg, knee_flexion_deg)`` at cycle fractions (for files and plots)."""
        y = np.rad2deg(self.angles.sample(fraction))
        return y[0], y[1]


def _series_from_json(block: dict, scale: float = 1.0) -> FourierSeries:
    return FourierSeries(
        1.0,
        scale * np.asarray(block["mean"], dtype=float),
        scale * np.asarray(block["cos"], dtype=float),
        scale * np.asarray(block["sin"], dtype=float),
    )


def load_gait_coefficients(path: str | Path) -> ClinicalGait:
    """Read a gait written by ``scripts/fit_gait.py`` (angles in degrees, pelvis in m)."""
    path = Path(path)
    text = read_gait_text(path)
    try:
        doc = json.loads(text)
        if not isinstance(doc, dict):
            raise TypeError("not a JSON object")
        angles = _series_from_json(doc["angles_deg"], math.pi / 180.0)
        pelvis = _series_from_json(doc["pelvis_m"]) if "pelvis_m" in doc else None
    except (ValueError, KeyError, TypeError, IndexError) as exc:
        if isinstance(exc, SwingLegError):
            raise GaitDataError(f"{path}: {exc}") from None
        if isinstance(exc, KeyError):
            what = f"its key {exc.args[0]!r} is missing"
        else:
            what = f"{type(exc).__name__}: {exc}"
        raise GaitDataError(
            f"{path}: not a gait coefficient file as scripts/fit_gait.py writes them "
            f"({what}; expected 'angles_deg' with 'mean', 'cos', 'sin')"
        ) from None
    name = doc.get("name", path.stem)
    if not isinstance(name, str):
        raise GaitDataError(f"{path}: 'name' must be a string, got {name!r}")
    stride_s = doc.get("stride_s")
    if stride_s is not None:
        try:
            stride_s = in_range(stride_s, STRIDE_RANGE_S, "'stride_s' (s)")
        except InvalidParameterError as exc:
            raise GaitDataError(f"{path}: {exc}") from None
    return ClinicalGait(angles, pelvis, name, stride_s, fit=_coefficient_report(doc, stride_s))


def _coefficient_report(doc: dict, stride_s: float | None) -> FitReport | None:
    """The fit errors a coefficient file records (``fit_error_deg``), as a :class:`FitReport`."""
    errors = doc.get("fit_error_deg")
    if not isinstance(errors, dict):
        return None
    try:
        residual = {
            k: (math.radians(float(v["max"])), math.radians(float(v["rms"])))
            for k, v in errors.items()
            if k in ANGLE_COORDINATES
        }
    except (AttributeError, TypeError, KeyError, ValueError):
        return None
    return FitReport("cycle", stride_s, 1, None, "coefficients", False, residual, None, None)


def normal_gait() -> ClinicalGait:
    """The package's default reference: normal walking (see ``docs/gait.md``)."""
    ref = resources.files("swingleg_pin.reference") / "normal_gait.json"
    with resources.as_file(ref) as path:
        return load_gait_coefficients(path)


def load_gait(
    name_or_path: str | Path,
    columns: GaitColumns | None = None,
    follow: Follow = "cycle",
    stride_s: float | None = None,
    stride_starts: Sequence[float] | None = None,
    smoothing_hz: float = DEFAULT_SMOOTHING_HZ,
    file_format: str | None = None,
) -> ClinicalGait | MeasuredGait:
    """``"normal"``, a coefficient ``.json``, or a gait data file (``.mot``/``.sto``/``.csv``).

    A data file is followed as its mean cycle (``follow="cycle"``, a
    :class:`ClinicalGait` with a :class:`FitReport`; ``stride_s`` and
    ``stride_starts`` as :meth:`ClinicalGait.from_trial` takes them) or as the
    trial itself (``follow="trial"``, a :class:`MeasuredGait` smoothed at
    ``smoothing_hz``). ``file_format`` (``"csv"``, ``"mot"``) reads a file whose
    extension is not one of those.
    """
    if follow not in ("cycle", "trial"):
        raise InvalidParameterError(f"follow must be 'cycle' or 'trial', got {follow!r}")
    if str(name_or_path) == "normal":
        if follow == "trial":
            raise InvalidParameterError("the built-in 'normal' gait is a cycle: follow='cycle'")
        return normal_gait()
    path = Path(name_or_path)
    if not path.exists():
        raise GaitDataError(
            f"{path}: gait file not found (--gait takes 'normal', a gait file .csv, .mot or "
            ".sto, or a coefficient file .json)"
        )
    if path.suffix.lower() == ".json" and file_format is None:
        if follow == "trial" or stride_starts is not None:
            raise InvalidParameterError(f"{path}: a coefficient file is a cycle, not a trial")
        return load_gait_coefficients(path)
    trial = read_gait_file(path, columns, file_format)
    if follow == "trial":
        if stride_s is not None or stride_starts is not None:
            raise InvalidParameterError(
                "stride_s and stride_starts do not apply to follow='trial' (the run follows "
                "the trial's own time)"
            )
        return MeasuredGait.from_trial(trial, smoothing_hz)
    return ClinicalGait.from_trial(trial, stride_s=stride_s, stride_starts=stride_starts)


def _constant(value: float) -> FourierSeries:
    """A one-channel series equal to ``value`` (period 1)."""
    return FourierSeries(1.0, np.array([value]), np.zeros((1, 1)), np.zeros((1, 1)))


@dataclass(frozen=True)
class JointReference:
    """Desired joint trajectory ``q_d(t) = series(t) + drift t``, all coordinates.

    Attributes:
        series: one channel per velocity coordinate: a :class:`FourierSeries` of
            period = stride (s), or a :class:`SplineSeries` of a measured trial.
        drift: constant rate per coordinate (m/s for the forward hip origin), (nv,).
        names: coordinate names.
        duration: intended length of a run (s).
    """

    series: FourierSeries | SplineSeries
    drift: np.ndarray
    names: tuple[str, ...]
    duration: float
    _drift: np.ndarray = field(init=False, repr=False)
    _drifts: bool = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_drift", np.asarray(self.drift, dtype=float))
        object.__setattr__(self, "_drifts", bool(np.any(self._drift != 0.0)))

    def evaluate(self, t: float) -> Desired:
        """``(q_d, v_d, a_d)`` at time ``t`` (s), each (nv,)."""
        q, v, a = self.series.evaluate(t)
        if self._drifts:
            return q + self._drift * t, v + self._drift, a
        return q, v, a

    @property
    def nv(self) -> int:
        """Number of coordinates."""
        return self.series.channels

    def coordinate(self, i: int) -> JointReference:
        """The reference of coordinate ``i`` alone (one channel, its drift included)."""
        one = np.zeros((1, self.nv))
        one[0, i] = 1.0
        return JointReference(
            self.series.linear_map(one), self._drift[[i]], (self.names[i],), self.duration
        )

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q_d, v_d, a_d)`` at times ``t``, each (len(t), nv)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        q, v, a = self.series.sample_all(t)
        return q.T + np.outer(t, self._drift), v.T + self._drift, a.T


def gait_reference(
    leg: Leg,
    gait: ClinicalGait | MeasuredGait | None = None,
    stride_s: float = DEFAULT_STRIDE_S,
    strides: float = 1.0,
    speed: float = DEFAULT_SPEED,
    start_fraction: float = 0.0,
) -> JointReference:
    """Joint trajectory of ``leg`` following ``gait``.

    Seed 000's mapping (:mod:`swingleg_pin.conventions`): ``theta1`` = hip
    flexion (+ the pelvis tilt if the gait has one; otherwise the pelvis is
    upright), ``theta2 = theta1 -`` knee flexion, and for a leg with an ankle
    ``theta3 = theta2 +`` dorsiflexion if the gait has it (else the ankle
    joint is held at 0); then ``q = S^-1 (theta - o)``. A hip origin that
    moves (Case B) follows ``x = speed t +`` the pelvis's forward oscillation
    and ``z =`` its vertical oscillation (about the URDF's hip height). Other
    coordinates are held at 0.

    A :class:`MeasuredGait` is followed over its own span instead (``stride_s``,
    ``strides`` and ``start_fraction`` do not apply): the run lasts the trial.

    Args:
        leg: a leg with hip and knee (``fixed``, ``movable``, ``human`` or a user URDF).
        gait: the cycle (default :func:`normal_gait`), or a measured trial.
        stride_s: stride duration (s).
        strides: number of strides the run should last.
        speed: forward walking speed of the hip origin (m/s).
        start_fraction: where in the cycle the run starts (0 = heel strike).
    """
    gait = gait or normal_gait()
    positive(stride_s, "stride duration (s)")
    positive(strides, "number of strides")
    finite(speed, "walking speed (m/s)")
    finite(start_fraction, "start fraction of the gait cycle")
    roles = leg.joints
    if roles.knee is None:
        raise GaitDataError(f"leg {leg.name!r} has no knee: a gait reference needs hip and knee")
    nv = leg.nv
    S, o = leg.absolute_map.matrix, leg.absolute_map.offset
    # channels: hip flexion, knee flexion, pelvis forward, pelvis up, pelvis tilt,
    # ankle dorsiflexion, constant 1
    base: FourierSeries | SplineSeries
    if isinstance(gait, MeasuredGait):
        base, has_ankle = gait.channels, gait.has_ankle
    else:
        zeros = np.zeros((2, 1))
        pelvis = gait.pelvis or FourierSeries(1.0, np.zeros(2), zeros, zeros)
        tilt = gait.pelvis_tilt or _constant(0.0)
        ankle = gait.ankle or _constant(0.0)
        base = FourierSeries.stack([gait.angles, pelvis, tilt, ankle, _constant(1.0)])
        has_ankle = gait.ankle is not None
    # rows of E q = R c: absolute-angle targets (theta1 = hip + tilt, theta2 =
    # theta1 - knee, theta3 = theta2 + dorsiflexion), identity for the hip origin,
    # q = 0 otherwise (an ankle without data included)
    E = np.zeros((nv, nv))
    R = np.zeros((nv, 7))
    targets = {
        roles.hip: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0],
        roles.knee: [1.0, -1.0, 0.0, 0.0, 1.0, 0.0],
    }
    if roles.ankle is not None and has_ankle:
        targets[roles.ankle] = [1.0, -1.0, 0.0, 0.0, 1.0, 1.0]
    for i in range(nv):
        if i in targets:
            E[i] = S[i]
            R[i, :6] = targets[i]
            R[i, 6] = -o[i]
        elif i == roles.hip_x:
            E[i, i] = 1.0
            R[i, 2] = 1.0
        elif i == roles.hip_z:
            E[i, i] = 1.0
            R[i, 3] = 1.0
        else:
            E[i, i] = 1.0
    L = np.linalg.solve(E, R)
    drift = np.zeros(nv)
    if roles.hip_x is not None:
        drift[roles.hip_x] = speed
    if isinstance(base, SplineSeries):
        return JointReference(base.linear_map(L), drift, leg.joints.names, base.duration)
    series = base.linear_map(L).with_period(stride_s).shifted(start_fraction * stride_s)
    return JointReference(series, drift, leg.joints.names, strides * stride_s)
