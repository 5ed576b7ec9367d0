"""Many members' joint references evaluated together (the batched simulator's).

A :class:`ReferenceBatch` holds one :class:`~swingleg_pin.reference.JointReference`
(or none) per member. References on Fourier series, the usual case, are stacked
into one table of polynomial coefficients in ``cos(w t)`` (see
:mod:`swingleg_pin.reference.fourier`), padded with zeros, and evaluated for
many members at their own times in a few array operations: one cosine and one
sine per member, whatever the number of harmonics. Other references (a
measured trial's spline, a series longer than
:data:`~swingleg_pin.reference.fourier.POLYNOMIAL_HARMONICS`) are evaluated
member by member. Each member's values are computed from its own coefficients
and time alone.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from swingleg_pin.reference.fourier import FourierSeries, power_basis
from swingleg_pin.reference.gait import JointReference


class ReferenceBatch:
    """``(q_d, v_d, a_d)`` of many members at their own times.

    Args:
        references: ``references[j]`` is member ``j``'s reference, or ``None``
            (zero desired motion).
        nv: number of coordinates of every member.
        coordinate: if given, only coordinate ``coordinate[j]`` of member ``j``
            (values are then (m, 1)): what the knee stop's switching function needs.
    """

    def __init__(
        self,
        references: Sequence[JointReference | None],
        nv: int,
        coordinate: np.ndarray | None = None,
    ) -> None:
        n = len(references)
        self.references = list(references)
        self.coordinate = None if coordinate is None else np.asarray(coordinate, dtype=np.intp)
        self.nv = nv if coordinate is None else 1
        fourier: list[int] = []
        fourier_series: list[FourierSeries] = []
        for j, ref in enumerate(references):
            series = None if ref is None else ref.series
            if isinstance(series, FourierSeries) and series._poly is not None:
                fourier.append(j)
                fourier_series.append(series)
        is_fourier = set(fourier)
        self.other = np.array(
            [j for j, ref in enumerate(references) if ref is not None and j not in is_fourier],
            dtype=np.intp,
        )
        self.kind = np.zeros(n, dtype=np.int8)  # 0 none, 1 Fourier, 2 other
        self.kind[fourier] = 1
        self.kind[self.other] = 2
        self.all_fourier = len(fourier) == n
        self.any = bool(len(fourier) or self.other.size)
        harmonics = max(
            (series.harmonics for series in fourier_series),
            default=0,
        )
        self.harmonics = harmonics
        width = self.nv
        # coefficients of [x^0..x^H, s x^0..s x^H] (x = cos w t, s = sin w t) for the
        # position, velocity and acceleration rows
        powers = harmonics + 1
        # stored member-last, (2 (H + 1), 3 width, n): a member's column of the
        # basis times its own block, summed over the basis rows (one einsum)
        coef = np.zeros((n, 3 * width, 2 * powers))
        mean = np.zeros((n, 3 * width))
        self.omega = np.zeros(n)
        self.drift = np.zeros((n, width))
        for j, ref in enumerate(references):
            if ref is None:
                continue
            pick = slice(None) if self.coordinate is None else [int(self.coordinate[j])]
            self.drift[j] = ref._drift[pick]
            series = ref.series
            if self.kind[j] != 1:
                continue
            assert isinstance(series, FourierSeries) and series._poly is not None
            h, c = series.harmonics, series.channels
            poly = series._poly
            for b in range(3):
                rows = np.arange(c)[pick] + b * c
                coef[j, b * width : (b + 1) * width, : h + 1] = poly[rows, : h + 1]
                coef[j, b * width : (b + 1) * width, powers : powers + h + 1] = poly[rows, h + 1 :]
            mean[j, :width] = series.mean[pick]
            self.omega[j] = 2.0 * np.pi / series.period
        self.coef = np.ascontiguousarray(coef.transpose(2, 1, 0))
        self.mean = np.ascontiguousarray(mean.T)
        self.any_drift = bool(np.any(self.drift != 0.0))  # a periodic cycle has none
        self._gathered: tuple[np.ndarray, ...] | None = None

    def evaluate(
        self, members: np.ndarray, t: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q_d, v_d, a_d)`` of members ``members`` at times ``t`` (s), each (m, nv).

        The coefficients of the latest ``members`` array (the same object) are
        kept: the stages of one step gather them once.
        """
        width = self.nv
        if self.all_fourier:
            out = self._fourier(members, t)
        else:
            out = np.zeros((members.size, 3 * width))
            kind = self.kind[members]
            rows = np.flatnonzero(kind == 1)
            if rows.size:
                out[rows] = self._fourier(members[rows], t[rows])
            for r in np.flatnonzero(kind == 2).tolist():
                j = int(members[r])
                ref = self.references[j]
                assert ref is not None
                values = ref.evaluate(float(t[r]))
                if self.coordinate is not None:
                    i = int(self.coordinate[j])
                    values = (values[0][i : i + 1], values[1][i : i + 1], values[2][i : i + 1])
                for b, x in enumerate(values):
                    out[r, b * width : (b + 1) * width] = x
                # the drift is added back below, with the others'
                out[r, :width] -= self.drift[j] * t[r]
                out[r, width : 2 * width] -= self.drift[j]
        if not self.any_drift:
            return out[:, :width], out[:, width : 2 * width], out[:, 2 * width :]
        drift = self.drift[members]
        return (
            out[:, :width] + drift * t[:, None],
            out[:, width : 2 * width] + drift,
            out[:, 2 * width :],
        )

    def _fourier(self, members: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Rows ``(q_d, v_d, a_d)`` of Fourier members, (m, 3 nv) (a transposed view)."""
        cached = self._gathered
        if cached is None or cached[0] is not members:
            coef = np.take(self.coef, members, axis=2)  # contiguous, member-last
            cached = (members, coef, self.omega[members], np.take(self.mean, members, axis=1))
            self._gathered = cached
        _, coef, omega, mean = cached
        phase = omega * t
        basis = power_basis(np.cos(phase), np.sin(phase), self.harmonics)
        # per member: its block times its basis column (independent of the others)
        return (np.einsum("jim,jm->im", coef, basis) + mean).T
