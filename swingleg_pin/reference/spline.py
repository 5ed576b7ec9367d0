"""Smoothed measured motion as a vector-valued cubic spline, with the Fourier series' interface.

:class:`SplineSeries` holds channels of a trial as one cubic B-spline with
vector coefficients, so that a :class:`~swingleg_pin.reference.JointReference`
follows a measured trial exactly as it follows a periodic cycle: ``evaluate``,
``sample``, ``sample_all`` and ``linear_map`` behave as
:class:`~swingleg_pin.reference.FourierSeries`' do. Outside the trial's span it
holds the end values (a run never goes past the end of the data).

:func:`smooth_channels` fits the splines with ``scipy.interpolate.make_smoothing_spline``
at a fixed smoothing weight ``lam = 1 / (h (2 pi f_c)^4)`` (``h`` the mean sample
spacing), for which the spline acts as the low-pass filter
``H(f) = 1 / (1 + (f / f_c)^4)`` (half amplitude at ``f_c``; checked in the
tests). The default ``f_c = 10 Hz`` keeps walking's harmonics (below about
5 Hz) within 4 % and takes marker noise above 20 Hz down by more than 94 %; it
costs O(n), where the generalized cross-validation choice (``lam=None``)
costs O(n^2) and takes minutes on a long trial.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import BSpline, make_smoothing_spline

from swingleg_pin.errors import GaitDataError

#: Cutoff of the trial-following smoothing spline (Hz).
DEFAULT_SMOOTHING_HZ = 10.0


@dataclass(frozen=True)
class SplineSeries:
    """Channels ``y(t)`` as one cubic spline with vector coefficients.

    Attributes:
        spline: a ``scipy.interpolate.BSpline`` whose coefficients are (ncoef, n).
        start, end: the span of the data (s); outside it the end values hold.
    """

    spline: BSpline
    start: float
    end: float
    _d1: BSpline = field(init=False, repr=False)
    _d2: BSpline = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.start) and math.isfinite(self.end) and self.end > self.start):
            raise GaitDataError(
                f"spline span must be finite and increasing: {self.start}, {self.end}"
            )
        if not np.all(np.isfinite(self.spline.c)):
            raise GaitDataError("spline coefficients are not all finite")
        object.__setattr__(self, "_d1", self.spline.derivative(1))
        object.__setattr__(self, "_d2", self.spline.derivative(2))

    @property
    def channels(self) -> int:
        """Number of channels ``n``."""
        return int(self.spline.c.shape[1])

    @property
    def duration(self) -> float:
        """Span of the data (s)."""
        return self.end - self.start

    def _clamp(self, t: np.ndarray | float) -> np.ndarray | float:
        return np.clip(t, self.start, self.end)

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(y, dy/dt, d2y/dt2)`` at one time ``t``, each (n,); zero rates outside the span."""
        inside = self.start <= t <= self.end
        x = self._clamp(t)
        y = self.spline(x)
        if not inside:
            zero = np.zeros(self.channels)
            return y, zero, zero
        return y, self._d1(x), self._d2(x)

    def sample_all(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(y, dy/dt, d2y/dt2)`` at times ``t``, each (n, len(t))."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        return self.sample(t, 0), self.sample(t, 1), self.sample(t, 2)

    def sample(self, t: np.ndarray, derivative: int = 0) -> np.ndarray:
        """Channel values (or derivative 1 or 2) at times ``t``: shape (n, len(t))."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if derivative not in (0, 1, 2):
            raise GaitDataError(f"derivative must be 0, 1 or 2, got {derivative}")
        spline = (self.spline, self._d1, self._d2)[derivative]
        out = spline(self._clamp(t)).T
        if derivative:
            out[:, (t < self.start) | (t > self.end)] = 0.0
        return out

    def linear_map(self, matrix: np.ndarray, offset: np.ndarray | None = None) -> SplineSeries:
        """The spline of ``matrix @ y + offset`` (B-splines sum to 1, so an offset is exact)."""
        matrix = np.atleast_2d(np.asarray(matrix, dtype=float))
        c = self.spline.c @ matrix.T
        if offset is not None:
            c = c + np.asarray(offset, dtype=float)
        return SplineSeries(BSpline(self.spline.t, c, self.spline.k), self.start, self.end)

    def shifted(self, delay: float) -> SplineSeries:
        """The series of ``y(t + delay)``."""
        s = self.spline
        return SplineSeries(BSpline(s.t - delay, s.c, s.k), self.start - delay, self.end - delay)


def smooth_channels(
    t: np.ndarray, values: np.ndarray, cutoff_hz: float = DEFAULT_SMOOTHING_HZ
) -> SplineSeries:
    """Smoothing splines through samples ``values`` (n, m) at times ``t`` (m,), one per channel."""
    t = np.asarray(t, dtype=float)
    y = np.atleast_2d(np.asarray(values, dtype=float))
    if t.size < 5:
        raise GaitDataError(f"{t.size} samples are too few for a smoothing spline (need 5)")
    h = float(t[-1] - t[0]) / (t.size - 1)
    lam = 1.0 / (h * (2.0 * math.pi * cutoff_hz) ** 4)
    fits = [make_smoothing_spline(t, row, lam=lam) for row in y]
    knots = fits[0].t
    c = np.column_stack([f.c for f in fits])
    return SplineSeries(BSpline(knots, c, 3), float(t[0]), float(t[-1]))


def constant_spline(values: np.ndarray, start: float, end: float) -> SplineSeries:
    """Channels that stay at ``values`` (n,) over ``[start, end]``."""
    values = np.asarray(values, dtype=float)
    knots = np.r_[[start] * 4, [end] * 4]
    c = np.tile(values, (4, 1))
    return SplineSeries(BSpline(knots, c, 3), start, end)
