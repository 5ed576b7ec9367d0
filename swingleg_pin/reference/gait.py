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
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from swingleg_pin.errors import GaitDataError, InvalidParameterError, SwingLegError
from swingleg_pin.limits import STRIDE_RANGE_S
from swingleg_pin.reference.files import GaitColumns, GaitTrial, read_gait_file, read_gait_text
from swingleg_pin.reference.fourier import FourierSeries, estimate_period, fit_fourier
from swingleg_pin.validation import finite, in_range, positive

if TYPE_CHECKING:
    from swingleg_pin.leg import Leg

#: A typical adult stride (heel strike to heel strike of the same foot), s.
DEFAULT_STRIDE_S = 1.1
#: A typical adult walking speed, m/s.
DEFAULT_SPEED = 1.3
#: Harmonics used for the joint angles and the pelvis motion.
ANGLE_HARMONICS = 10
PELVIS_HARMONICS = 4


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
    """

    angles: FourierSeries
    pelvis: FourierSeries | None = None
    name: str = "gait"
    stride_s: float | None = None
    pelvis_tilt: FourierSeries | None = None
    ankle: FourierSeries | None = None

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
    ) -> ClinicalGait:
        """Fit a periodic cycle to a trial.

        A trial timed as a cycle fraction (``cycle_percent``) is one cycle. A
        trial in seconds has its stride duration estimated from the data (the
        period whose Fourier fit leaves the least residual, within 0.8-1.25 of
        the trial's span) unless ``stride_s`` is given. The cycle then starts
        at the trial's first sample.
        """
        t = trial.time - trial.time[0]
        angles = np.vstack([trial.hip_flexion, trial.knee_flexion])
        if trial.cycle_time:
            period_data = 1.0
            # a cycle that lists both 0 % and 100 % repeats the first sample
            keep = trial.time < trial.time[0] + 1.0 - 1e-9
            t, angles = t[keep], angles[:, keep]
            stride = stride_s
        else:
            span = trial.duration
            period_data = (
                positive(stride_s, "stride duration (s)")
                if stride_s is not None
                else estimate_period(t, angles, (0.8 * span, 1.25 * span))
            )
            stride = period_data
        n = min(harmonics, (t.size - 1) // 2)
        series = fit_fourier(t / period_data, angles, 1.0, n)
        pelvis = None
        if trial.pelvis_forward is not None or trial.pelvis_up is not None:
            # a missing one of the two stays still (zero oscillation)
            zero = np.zeros_like(trial.time)
            fwd = trial.pelvis_forward if trial.pelvis_forward is not None else zero
            up = trial.pelvis_up if trial.pelvis_up is not None else zero
            p = np.vstack([fwd, up])
            if trial.cycle_time:
                p = p[:, keep]
            fit = fit_fourier(t / period_data, p, 1.0, min(PELVIS_HARMONICS, n))
            pelvis = FourierSeries(1.0, np.zeros(2), fit.cos, fit.sin)
        extra: list[FourierSeries | None] = []
        for values in (trial.pelvis_tilt, trial.ankle_dorsiflexion):
            if values is None:
                extra.append(None)
                continue
            values = values[keep] if trial.cycle_time else values
            extra.append(fit_fourier(t / period_data, values[None, :], 1.0, n))
        label = name or Path(trial.source).stem or "gait"
        return cls(series, pelvis, label, stride, pelvis_tilt=extra[0], ankle=extra[1])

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
        raise GaitDataError(f"{path}: not a gait coefficient file ({exc!r})") from None
    name = doc.get("name", path.stem)
    if not isinstance(name, str):
        raise GaitDataError(f"{path}: 'name' must be a string, got {name!r}")
    stride_s = doc.get("stride_s")
    if stride_s is not None:
        try:
            stride_s = in_range(stride_s, STRIDE_RANGE_S, "'stride_s' (s)")
        except InvalidParameterError as exc:
            raise GaitDataError(f"{path}: {exc}") from None
    return ClinicalGait(angles, pelvis, name, stride_s)


def normal_gait() -> ClinicalGait:
    """The package's default reference: normal walking (see ``docs/gait.md``)."""
    ref = resources.files("swingleg_pin.reference") / "normal_gait.json"
    with resources.as_file(ref) as path:
        return load_gait_coefficients(path)


def load_gait(name_or_path: str | Path, columns: GaitColumns | None = None) -> ClinicalGait:
    """``"normal"``, a coefficient ``.json``, or a gait data file (``.mot``/``.sto``/``.csv``)."""
    if str(name_or_path) == "normal":
        return normal_gait()
    path = Path(name_or_path)
    if not path.exists():
        raise GaitDataError(f"{path}: gait file not found (or use the built-in 'normal')")
    if path.suffix.lower() == ".json":
        return load_gait_coefficients(path)
    return ClinicalGait.from_trial(read_gait_file(path, columns))


def _constant(value: float) -> FourierSeries:
    """A one-channel series equal to ``value`` (period 1)."""
    return FourierSeries(1.0, [value], np.zeros((1, 1)), np.zeros((1, 1)))


@dataclass(frozen=True)
class JointReference:
    """Desired joint trajectory ``q_d(t) = series(t) + drift t``, all coordinates.

    Attributes:
        series: one channel per velocity coordinate, period = stride (s).
        drift: constant rate per coordinate (m/s for the forward hip origin), (nv,).
        names: coordinate names.
        duration: intended length of a run (s).
    """

    series: FourierSeries
    drift: np.ndarray
    names: tuple[str, ...]
    duration: float
    _drift: np.ndarray = field(init=False, repr=False)
    _drifts: bool = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_drift", np.asarray(self.drift, dtype=float))
        object.__setattr__(self, "_drifts", bool(np.any(self._drift != 0.0)))

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q_d, v_d, a_d)`` at time ``t`` (s), each (nv,)."""
        q, v, a = self.series.evaluate(t)
        if self._drifts:
            return q + self._drift * t, v + self._drift, a
        return q, v, a

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q_d, v_d, a_d)`` at times ``t``, each (len(t), nv)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        q = self.series.sample(t, 0).T + np.outer(t, self._drift)
        v = self.series.sample(t, 1).T + self._drift
        return q, v, self.series.sample(t, 2).T


def gait_reference(
    leg: Leg,
    gait: ClinicalGait | None = None,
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

    Args:
        leg: a leg with hip and knee (``fixed``, ``movable``, ``human`` or a user URDF).
        gait: the cycle (default :func:`normal_gait`).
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
    pelvis = gait.pelvis or FourierSeries(1.0, np.zeros(2), np.zeros((2, 1)), np.zeros((2, 1)))
    tilt = gait.pelvis_tilt or _constant(0.0)
    ankle = gait.ankle or _constant(0.0)
    base = FourierSeries.stack([gait.angles, pelvis, tilt, ankle, _constant(1.0)])
    # rows of E q = R c: absolute-angle targets (theta1 = hip + tilt, theta2 =
    # theta1 - knee, theta3 = theta2 + dorsiflexion), identity for the hip origin,
    # q = 0 otherwise (an ankle without data included)
    E = np.zeros((nv, nv))
    R = np.zeros((nv, 7))
    targets = {
        roles.hip: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0],
        roles.knee: [1.0, -1.0, 0.0, 0.0, 1.0, 0.0],
    }
    if roles.ankle is not None and gait.ankle is not None:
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
    series = base.linear_map(L).with_period(stride_s).shifted(start_fraction * stride_s)
    return JointReference(series, drift, leg.joints.names, strides * stride_s)
