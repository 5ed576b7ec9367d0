"""Periodic signals as truncated Fourier series, with analytic derivatives.

A :class:`FourierSeries` holds ``n`` channels sharing one period ``T``:

    y(t) = mean + sum_{k=1..N} cos_k cos(k w t) + sin_k sin(k w t),  w = 2 pi / T,

so positions, velocities and accelerations are smooth and exact for any time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from swingleg_pin.errors import GaitDataError
from swingleg_pin.validation import positive


@dataclass(frozen=True)
class FourierSeries:
    """``n`` periodic channels with a common period.

    Attributes:
        period: ``T`` (s, or any unit of the time argument).
        mean: constant terms, shape (n,).
        cos: cosine coefficients, shape (n, N), column ``k - 1`` for harmonic ``k``.
        sin: sine coefficients, shape (n, N).
    """

    period: float
    mean: np.ndarray
    cos: np.ndarray
    sin: np.ndarray
    # evaluation constants, set in __post_init__ (not arguments, not compared)
    _kw: np.ndarray = field(init=False, repr=False, compare=False)
    _vel_cos: np.ndarray = field(init=False, repr=False, compare=False)
    _vel_sin: np.ndarray = field(init=False, repr=False, compare=False)
    _acc_cos: np.ndarray = field(init=False, repr=False, compare=False)
    _acc_sin: np.ndarray = field(init=False, repr=False, compare=False)
    _kw2: np.ndarray = field(init=False, repr=False, compare=False)
    _shift: np.ndarray = field(init=False, repr=False, compare=False)
    _stacked: np.ndarray = field(init=False, repr=False, compare=False)
    _mean3: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        positive(self.period, "Fourier series period")
        mean = np.atleast_1d(np.asarray(self.mean, dtype=float))
        cos = np.atleast_2d(np.asarray(self.cos, dtype=float))
        sin = np.atleast_2d(np.asarray(self.sin, dtype=float))
        if cos.shape != sin.shape or cos.shape[0] != mean.shape[0]:
            raise GaitDataError(
                f"Fourier coefficients do not agree: mean {mean.shape}, cos {cos.shape}, "
                f"sin {sin.shape}"
            )
        for name, arr in (("mean", mean), ("cos", cos), ("sin", sin)):
            if not np.all(np.isfinite(arr)):
                raise GaitDataError(f"Fourier coefficients ({name}) are not all finite")
        object.__setattr__(self, "mean", mean)
        object.__setattr__(self, "cos", cos)
        object.__setattr__(self, "sin", sin)
        k = np.arange(1, cos.shape[1] + 1, dtype=float)
        w = 2.0 * math.pi / self.period
        object.__setattr__(self, "_kw", k * w)
        # coefficient blocks for velocity and acceleration (d/dt of cos is -kw sin, ...)
        object.__setattr__(self, "_vel_cos", sin * (k * w))
        object.__setattr__(self, "_vel_sin", -cos * (k * w))
        object.__setattr__(self, "_acc_cos", -cos * (k * w) ** 2)
        object.__setattr__(self, "_acc_sin", -sin * (k * w) ** 2)
        # one-call evaluation: cos and sin from one np.cos (sin x = cos(x - pi/2)),
        # and position, velocity, acceleration from one matrix product
        n = cos.shape[1]
        object.__setattr__(self, "_kw2", np.concatenate((k * w, k * w)))
        object.__setattr__(self, "_shift", np.concatenate((np.zeros(n), np.full(n, -math.pi / 2))))
        object.__setattr__(
            self,
            "_stacked",
            np.vstack(
                (
                    np.hstack((cos, sin)),
                    np.hstack((self._vel_cos, self._vel_sin)),
                    np.hstack((self._acc_cos, self._acc_sin)),
                )
            ),
        )
        object.__setattr__(self, "_mean3", np.concatenate((mean, np.zeros(2 * mean.size))))

    @property
    def channels(self) -> int:
        """Number of channels ``n``."""
        return self.mean.shape[0]

    @property
    def harmonics(self) -> int:
        """Number of harmonics ``N``."""
        return self.cos.shape[1]

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(y, dy/dt, d2y/dt2)`` at one time ``t``, each (n,)."""
        basis = np.cos(self._kw2 * t + self._shift)
        out = self._stacked @ basis + self._mean3
        n = self.mean.shape[0]
        return out[:n], out[n : 2 * n], out[2 * n :]

    def sample_all(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(y, dy/dt, d2y/dt2)`` at times ``t``, each (n, len(t)), in one pass."""
        t = np.asarray(t, dtype=float)
        basis = np.cos(np.multiply.outer(self._kw2, t) + self._shift[:, None])
        out = self._stacked @ basis + self._mean3[:, None]
        n = self.mean.shape[0]
        return out[:n], out[n : 2 * n], out[2 * n :]

    def sample(self, t: np.ndarray, derivative: int = 0) -> np.ndarray:
        """Channel values (or derivative 1 or 2) at times ``t``: shape (n, len(t))."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        phase = np.outer(self._kw, t)
        c, s = np.cos(phase), np.sin(phase)
        if derivative == 0:
            return self.mean[:, None] + self.cos @ c + self.sin @ s
        if derivative == 1:
            return self._vel_cos @ c + self._vel_sin @ s
        if derivative == 2:
            return self._acc_cos @ c + self._acc_sin @ s
        raise GaitDataError(f"derivative must be 0, 1 or 2, got {derivative}")

    def linear_map(self, matrix: np.ndarray, offset: np.ndarray | None = None) -> FourierSeries:
        """The series of ``matrix @ y + offset`` (a new channel set, same period)."""
        matrix = np.atleast_2d(np.asarray(matrix, dtype=float))
        mean = matrix @ self.mean + (0.0 if offset is None else np.asarray(offset, dtype=float))
        return FourierSeries(self.period, mean, matrix @ self.cos, matrix @ self.sin)

    def with_period(self, period: float) -> FourierSeries:
        """Same shape over one cycle, stretched to a new period."""
        return FourierSeries(period, self.mean, self.cos, self.sin)

    def shifted(self, delay: float) -> FourierSeries:
        """The series of ``y(t + delay)``."""
        phase = self._kw * delay
        c, s = np.cos(phase), np.sin(phase)
        return FourierSeries(
            self.period, self.mean, self.cos * c + self.sin * s, self.sin * c - self.cos * s
        )

    @staticmethod
    def stack(series: list[FourierSeries]) -> FourierSeries:
        """Channels of several series with the same period and harmonics, in order."""
        periods = {s.period for s in series}
        if len(periods) != 1:
            raise GaitDataError(f"cannot stack Fourier series with periods {sorted(periods)}")
        n = max(s.harmonics for s in series)

        def pad(a: np.ndarray) -> np.ndarray:
            return np.pad(a, ((0, 0), (0, n - a.shape[1])))

        return FourierSeries(
            series[0].period,
            np.concatenate([s.mean for s in series]),
            np.vstack([pad(s.cos) for s in series]),
            np.vstack([pad(s.sin) for s in series]),
        )


def _design(t: np.ndarray, period: float, harmonics: int) -> np.ndarray:
    kw = np.arange(1, harmonics + 1) * (2.0 * math.pi / period)
    phase = np.outer(t, kw)
    return np.hstack([np.ones((t.size, 1)), np.cos(phase), np.sin(phase)])


def fit_fourier(t: np.ndarray, values: np.ndarray, period: float, harmonics: int) -> FourierSeries:
    """Least-squares Fourier series through samples.

    Args:
        t: sample times, shape (m,).
        values: samples, shape (n, m) or (m,).
        period: period of the series (same unit as ``t``).
        harmonics: number of harmonics ``N``; needs ``m >= 2 N + 1`` samples.
    """
    t = np.asarray(t, dtype=float)
    y = np.atleast_2d(np.asarray(values, dtype=float))
    if harmonics < 0:
        raise GaitDataError(f"number of harmonics must be >= 0, got {harmonics}")
    if t.size < 2 * harmonics + 1:
        raise GaitDataError(
            f"{t.size} samples cannot determine {harmonics} harmonics "
            f"(need at least {2 * harmonics + 1})"
        )
    A = _design(t, positive(period, "period"), harmonics)
    coef, *_ = np.linalg.lstsq(A, y.T, rcond=None)
    coef = coef.T
    return FourierSeries(period, coef[:, 0], coef[:, 1 : harmonics + 1], coef[:, harmonics + 1 :])


def estimate_period(
    t: np.ndarray,
    values: np.ndarray,
    bounds: tuple[float, float],
    harmonics: int = 6,
    resolution: float = 1e-4,
) -> float:
    """Period in ``bounds`` whose Fourier fit leaves the least residual.

    A grid search refined by golden sections; ``values`` (n, m) are fitted
    jointly (scale channels comparably).
    """
    t = np.asarray(t, dtype=float)
    y = np.atleast_2d(np.asarray(values, dtype=float))
    lo, hi = bounds

    def residual(period: float) -> float:
        A = _design(t, period, harmonics)
        coef, *_ = np.linalg.lstsq(A, y.T, rcond=None)
        return float(np.sum((A @ coef - y.T) ** 2))

    grid = np.linspace(lo, hi, 61)
    r = [residual(p) for p in grid]
    i = int(np.argmin(r))
    a, b = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    g = (math.sqrt(5.0) - 1.0) / 2.0
    while b - a > resolution:
        c, d = b - g * (b - a), a + g * (b - a)
        if residual(c) < residual(d):
            b = d
        else:
            a = c
    return 0.5 * (a + b)
