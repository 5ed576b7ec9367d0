"""Strides in a whole trial: the stride period, the stride events, the mean cycle.

A gait trial of several strides is never exactly periodic. The stride period
is first estimated from the autocorrelation of the hip and knee angles over the
whole record (each channel detrended and scaled to unit variance, the
autocorrelation computed by FFT in O(n log n) on a uniform grid of at most
200 Hz), as the first lag whose correlation is within 80 % of the highest peak
between ``MIN_STRIDE_S`` and two thirds of the trial. The trial is then cut
into strides at a consistent phase event, the hip's maximum flexion (late swing,
just before heel strike), found as the largest low-passed hip angle in each
window of 0.6-1.4 estimated periods and located between samples by a parabola;
or at the user's own event times (``stride_starts``, for example heel strikes
from a force plate). The stride period reported is the mean of the detected
strides' durations, their standard deviation the stride-to-stride spread.

:func:`mean_cycle` time-normalizes every detected stride to 0-100 % of the cycle
(the gait-lab convention) and averages them, with the between-stride standard
deviation per coordinate at each percent.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import signal

from swingleg_pin.errors import GaitDataError

#: Shortest and longest stride searched (s).
MIN_STRIDE_S = 0.3
#: Rate of the uniform grid on which strides are detected (Hz, at most).
DETECTION_RATE_HZ = 200.0
#: Low-pass cutoff for the event search (Hz): gait angles carry little above it.
EVENT_CUTOFF_HZ = 6.0
#: A detrended row whose SD is below this fraction of its largest value is flat (round-off).
FLAT_ROW = 1e-10
#: Normalized autocorrelation below which a trial is taken as one stride.
PERIODIC_CORRELATION = 0.5


@dataclass(frozen=True)
class Strides:
    """The strides detected in a trial.

    Attributes:
        starts: start time of each complete stride and the end of the last, (k + 1,), s.
        period_s: mean stride duration (s).
        sd_s: standard deviation of the stride durations (s; 0 for one stride).
        estimate_s: the autocorrelation's estimate of the period (s), or None if
            the strides were given.
        at_edge: the estimate lies at an end of its search range (suspect).
        source: ``"detected"`` (hip maximum flexion), ``"given"`` (stride starts)
            or ``"one stride"`` (the trial is taken as one stride).
    """

    starts: np.ndarray
    period_s: float
    sd_s: float
    estimate_s: float | None
    at_edge: bool
    source: str

    @property
    def count(self) -> int:
        """Number of complete strides."""
        return int(self.starts.size - 1)

    @property
    def durations(self) -> np.ndarray:
        """Duration of each stride (s), (k,)."""
        return np.diff(self.starts)


def uniform_grid(
    t: np.ndarray, values: np.ndarray | Sequence[np.ndarray], rate_hz: float
) -> tuple[np.ndarray, np.ndarray]:
    """``values`` (c, m, or c arrays of m) at samples ``t``, resampled linearly on a uniform
    grid (``rate_hz`` at most, the data's own median rate if lower)."""
    dt = max(float(np.median(np.diff(t), overwrite_input=True)), 1.0 / rate_hz)
    n = int(math.floor((t[-1] - t[0]) / dt)) + 1
    grid = t[0] + dt * np.arange(n)
    return grid, np.vstack([np.interp(grid, t, v) for v in values])


def autocorrelation(x: np.ndarray) -> np.ndarray:
    """Normalized autocorrelation of the rows of ``x`` (c, n), summed over rows: (n,).

    Each row is detrended (a least-squares line) and scaled to unit variance (a flat row,
    constant or linear, is left out); lag
    ``k`` is averaged over its ``n - k`` overlapping pairs (the unbiased estimate),
    so a periodic signal has a peak near 1 at its period whatever the lag.
    """
    c, n = x.shape
    peak = np.abs(x).max(axis=1)
    x = signal.detrend(x, axis=1)
    sd = x.std(axis=1)
    # a constant (or linear) row leaves round-off after detrending, not zeros: it is flat,
    # left out of the sum (scaled up, its round-off would correlate at any lag)
    live = np.flatnonzero(sd > FLAT_ROW * peak)
    size = 1 << int(math.ceil(math.log2(2 * n)))  # zero-padded: the linear correlation
    acf = np.zeros(n)
    for i in live:  # row by row, one spectrum at a time (a long trial's memory)
        spectrum = np.fft.rfft(x[i] / sd[i], size)
        power = np.abs(spectrum)
        del spectrum
        power *= power
        acf += np.fft.irfft(power)[:n]  # its length: size again
    return acf / (n - np.arange(n)) / max(live.size, 1)


def estimate_stride(
    t: np.ndarray,
    angles: np.ndarray | Sequence[np.ndarray],
    bounds: tuple[float, float] | None = None,
) -> tuple[float | None, bool]:
    """``(period, at_edge)`` from the autocorrelation, or ``(None, False)`` if none stands out.

    ``bounds`` (s) defaults to ``MIN_STRIDE_S`` up to two thirds of the trial
    (a period needs about 1.5 cycles of data to show in the autocorrelation).
    """
    grid, y = uniform_grid(t, angles, DETECTION_RATE_HZ)
    dt = grid[1] - grid[0]
    span = grid[-1] - grid[0]
    lo, hi = bounds if bounds is not None else (MIN_STRIDE_S, 2.0 * span / 3.0)
    if hi <= lo or hi < 3 * dt:
        return None, False
    acf = autocorrelation(y)
    # peaks are searched 5 % beyond the range, so that one right at an end is seen as a peak
    # (and reported as at the edge) rather than lost to its multiple
    k_lo = max(1, int(math.floor(0.95 * lo / dt)))
    k_hi = min(acf.size - 2, int(math.ceil(1.05 * hi / dt)))
    if k_hi <= k_lo:
        return None, False
    window = acf[k_lo : k_hi + 1]
    peaks, _ = signal.find_peaks(window)
    if peaks.size == 0 or window[peaks].max() < PERIODIC_CORRELATION:
        # no interior peak: maybe the range's own end holds the best correlation
        end = int(np.argmax(window))
        if window[end] < PERIODIC_CORRELATION:
            return None, False
        return float((k_lo + end) * dt), True
    best = window[peaks].max()
    first = int(peaks[np.flatnonzero(window[peaks] >= 0.8 * best)[0]])
    k = k_lo + first
    # a parabola through the peak and its neighbours places it between samples
    a, b, c = acf[k - 1], acf[k], acf[k + 1]
    den = a - 2 * b + c
    shift = 0.5 * (a - c) / den if den < 0 else 0.0
    period = float((k + shift) * dt)
    at_edge = period < lo + dt or period > hi - dt
    return period, at_edge


def hip_events(t: np.ndarray, hip: np.ndarray, period: float) -> np.ndarray:
    """Times of the hip's maximum flexion, one per stride (s), increasing."""
    grid, y = uniform_grid(t, (hip,), DETECTION_RATE_HZ)
    dt = grid[1] - grid[0]
    cutoff = min(EVENT_CUTOFF_HZ, 0.4 / dt)
    if grid.size > 30:
        b, a = signal.butter(2, cutoff * 2 * dt)
        smooth = signal.filtfilt(b, a, y[0], padlen=min(3 * max(len(a), len(b)), grid.size - 1))
    else:
        smooth = y[0]
    distance = max(1, int(0.6 * period / dt))
    prominence = 0.25 * float(np.ptp(smooth))
    peaks, _ = signal.find_peaks(smooth, distance=distance, prominence=prominence)
    times = []
    for k in peaks:  # find_peaks' peaks are inside the record: both neighbours exist
        a, b, c = smooth[k - 1], smooth[k], smooth[k + 1]
        den = a - 2 * b + c
        times.append(grid[k] + (0.5 * (a - c) / den * dt if den < 0 else 0.0))
    return np.asarray(times)


def detect_strides(
    t: np.ndarray,
    hip: np.ndarray,
    knee: np.ndarray,
    stride_s: float | None = None,
    stride_starts: np.ndarray | None = None,
    source: str = "",
) -> Strides:
    """The strides of a trial (see the module doc).

    Args:
        t: sample times (s), increasing, (m,).
        hip, knee: hip and knee flexion (rad), (m,).
        stride_s: the stride duration if known (s): only the events are searched.
        stride_starts: the user's own stride start times (s), increasing; the
            last one ends the last stride.
        source: the file, for messages.

    A trial with no periodicity that stands out (about one stride) gives one
    stride over its whole length (``source = "one stride"``), the estimate then
    being left to the caller.
    """
    where = f"{source}: " if source else ""
    if stride_starts is not None:
        starts = np.asarray(stride_starts, dtype=float)
        if starts.ndim != 1 or starts.size < 2 or not np.all(np.isfinite(starts)):
            raise GaitDataError(f"{where}stride starts must be at least 2 finite times (s)")
        if np.any(np.diff(starts) <= 0):
            raise GaitDataError(f"{where}stride starts must increase, got {starts.tolist()}")
        if starts[0] < t[0] - 1e-9 or starts[-1] > t[-1] + 1e-9:
            raise GaitDataError(
                f"{where}stride starts {starts[0]:g}-{starts[-1]:g} s lie outside the trial "
                f"({t[0]:g}-{t[-1]:g} s)"
            )
        return _strides(starts, None, False, "given")
    angles = (hip, knee)  # rows, not stacked: no copy of a long trial
    estimate, at_edge = (stride_s, False) if stride_s is not None else estimate_stride(t, angles)
    if estimate is None:
        return _strides(np.array([t[0], t[-1]]), None, False, "one stride")
    events = hip_events(t, hip, estimate)
    if events.size < 2:
        return _strides(np.array([t[0], t[-1]]), estimate, at_edge, "one stride")
    durations = np.diff(events)
    typical = float(np.median(durations))
    if np.any(durations > 1.6 * typical) or np.any(durations < 0.6 * typical):
        bad = int(np.flatnonzero((durations > 1.6 * typical) | (durations < 0.6 * typical))[0])
        raise GaitDataError(
            f"{where}stride {bad + 1} ({events[bad]:.3f}-{events[bad + 1]:.3f} s) lasts "
            f"{durations[bad]:.3f} s, far from the typical {typical:.3f} s: a missed or extra "
            "hip event; give the strides with stride_starts (--stride-starts)"
        )
    return _strides(events, estimate, at_edge, "detected")


def _strides(starts: np.ndarray, estimate: float | None, at_edge: bool, source: str) -> Strides:
    d = np.diff(starts)
    return Strides(
        starts=starts,
        period_s=float(d.mean()),
        sd_s=float(d.std()),  # 0 for one stride
        estimate_s=estimate,
        at_edge=at_edge,
        source=source,
    )


@dataclass(frozen=True)
class MeanCycle:
    """Strides time-normalized to the cycle fraction and averaged.

    Attributes:
        fraction: cycle fractions 0 .. 1 (excluded), (p,).
        mean: mean over strides, (c, p).
        sd: between-stride standard deviation, (c, p) (zeros for one stride).
        strides: number of strides averaged.
    """

    fraction: np.ndarray
    mean: np.ndarray
    sd: np.ndarray
    strides: int


def mean_cycle(
    t: np.ndarray, values: np.ndarray | Sequence[np.ndarray], strides: Strides, points: int = 200
) -> MeanCycle:
    """The mean cycle of ``values`` (c, m, or c arrays of m) over the detected strides."""
    fraction = np.arange(points) / points
    cycles = []
    for a, b in zip(strides.starts[:-1], strides.starts[1:], strict=True):
        at = a + fraction * (b - a)
        cycles.append(np.vstack([np.interp(at, t, v) for v in values]))
    stack = np.array(cycles)  # (k, c, p)
    sd = stack.std(axis=0, ddof=1) if len(cycles) > 1 else np.zeros_like(stack[0])
    return MeanCycle(fraction, stack.mean(axis=0), sd, len(cycles))


def phase_of(t: np.ndarray, strides: Strides) -> tuple[np.ndarray, np.ndarray]:
    """``(mask, fraction)``: which samples lie in a detected stride, and their cycle fraction."""
    s = strides.starts
    k = np.searchsorted(s, t, side="right") - 1
    mask = (k >= 0) & (k < s.size - 1)
    kk = np.clip(k, 0, s.size - 2)
    frac = (t - s[kk]) / (s[kk + 1] - s[kk])
    return mask, np.clip(frac, 0.0, 1.0)
