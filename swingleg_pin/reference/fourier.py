"""Periodic signals as truncated Fourier series, with analytic derivatives.

A :class:`FourierSeries` holds ``n`` channels sharing one period ``T``:

    y(t) = mean + sum_{k=1..N} cos_k cos(k w t) + sin_k sin(k w t),  w = 2 pi / T,

so positions, velocities and accelerations are smooth and exact for any time.

Many times at once (:meth:`FourierSeries.sample_all`, and the batched
simulator's :class:`~swingleg_pin.reference.batch.ReferenceBatch`) are evaluated
with one cosine and one sine per time instead of ``2 N``: with ``x = cos(w t)``,

    cos(k w t) = T_k(x),    sin(k w t) = sin(w t) U_{k-1}(x)

(Chebyshev polynomials of the first and second kind), so each channel is a
polynomial in ``x`` plus ``sin(w t)`` times another, whose monomial
coefficients are computed once (:func:`harmonic_polynomials`). The powers of
``x`` come from a few products by doubling (:func:`power_basis`). Monomial
coefficients of ``T_k`` grow like ``(1 + sqrt 2)^k``, so this is used up to
:data:`POLYNOMIAL_HARMONICS` harmonics (evaluation error below 1e-12 of the
coefficients there, tested against the direct sum); longer series are summed
directly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cache

import numpy as np

from swingleg_pin.errors import GaitDataError
from swingleg_pin.validation import positive

#: Series with at most this many harmonics are evaluated as polynomials in cos(w t).
POLYNOMIAL_HARMONICS = 12


@cache
def harmonic_polynomials(harmonics: int) -> tuple[np.ndarray, np.ndarray]:
    """Monomial coefficients of ``T_k`` and ``U_{k-1}``, ``k = 1..N``.

    Returns:
        ``(T, U)``, each (N, N + 1): ``cos(k a) = sum_i T[k-1, i] cos(a)^i`` and
        ``sin(k a) = sin(a) sum_i U[k-1, i] cos(a)^i``. Read-only.
    """
    n = harmonics
    # rows k = 0..n of T_k and U_k; T_{k+1} = 2 x T_k - T_{k-1}, the same for U
    # (T_0 = 1, T_1 = x; U_0 = 1, U_1 = 2 x): integers, exact in floating point
    T = np.zeros((n + 1, n + 1))
    U = np.zeros((n + 1, n + 1))
    T[0, 0] = U[0, 0] = 1.0
    for k in range(n):
        for P, first in ((T, 1.0), (U, 2.0)):
            if k == 0:
                P[1, 1] = first
            else:
                P[k + 1, 1:] = 2.0 * P[k, :-1]
                P[k + 1] -= P[k - 1]
    T_out, U_out = T[1:].copy(), U[:n].copy()
    T_out.flags.writeable = False
    U_out.flags.writeable = False
    return T_out, U_out


def polynomial_coefficients(blocks: np.ndarray) -> np.ndarray:
    """Rows ``[cos_1..N, sin_1..N]`` of harmonic coefficients as polynomial coefficients.

    Args:
        blocks: (r, 2 N) coefficients of ``[cos(k w t)], [sin(k w t)]``.

    Returns:
        (r, 2 (N + 1)) coefficients of the rows of :func:`power_basis`,
        ``[x^0..x^N, s x^0..s x^N]`` with ``x = cos(w t)``, ``s = sin(w t)``.
    """
    n = blocks.shape[1] // 2
    T, U = harmonic_polynomials(n)
    return np.hstack((blocks[:, :n] @ T, blocks[:, n:] @ U))


def power_basis(x: np.ndarray, s: np.ndarray, harmonics: int) -> np.ndarray:
    """Rows ``[x^0..x^N, s x^0..s x^N]`` for ``x``, ``s`` (m,): shape (2 (N + 1), m).

    The powers by doubling (``x^{k+j} = x^k x^j`` for a block of ``j`` at a time):
    a few array products whatever ``N``, each element from its own ``x`` alone.
    """
    n = harmonics + 1
    out = np.empty((2 * n, x.size))
    out[0] = 1.0
    if n > 1:
        out[1] = x
    k, power = 2, x  # out[:k] holds x^0..x^(k-1); power = x^(k/2) until squared
    while k < n:
        power = power * power if k > 2 else x * x  # x^k
        j = min(k, n - k)
        np.multiply(out[:j], power, out=out[k : k + j])
        k += j
    np.multiply(out[:n], s, out=out[n:])
    return out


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
    _poly: np.ndarray | None = field(init=False, repr=False, compare=False)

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
        poly = polynomial_coefficients(self._stacked) if n <= POLYNOMIAL_HARMONICS else None
        object.__setattr__(self, "_poly", poly)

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

    def sample_all(
        self, t: np.ndarray, polynomial: bool = True
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(y, dy/dt, d2y/dt2)`` at times ``t``, each (n, len(t)), in one pass.

        ``polynomial=False`` sums the harmonics directly, as :meth:`evaluate` does
        (the same rounding as :meth:`evaluate`, for a function compared with it
        near zero, as an event's sampled and root-found values are).
        """
        t = np.asarray(t, dtype=float)
        n = self.mean.shape[0]
        if polynomial and self._poly is not None and t.ndim == 1 and self.harmonics:
            phase = (2.0 * math.pi / self.period) * t
            basis = power_basis(np.cos(phase), np.sin(phase), self.harmonics)
            out = self._poly @ basis + self._mean3[:, None]
            return out[:n], out[n : 2 * n], out[2 * n :]
        basis = np.cos(np.multiply.outer(self._kw2, t) + self._shift[:, None])
        out = self._stacked @ basis + self._mean3[:, None]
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
