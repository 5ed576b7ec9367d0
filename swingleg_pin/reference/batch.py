"""Many members' joint references evaluated together (the batched simulator's).

A :class:`ReferenceBatch` holds one :class:`~swingleg_pin.reference.JointReference`
(or none) per member. References on Fourier series, the usual case, are stacked
into one coefficient table, padded with zero harmonics, and evaluated for
many members at their own times in a few array operations; other references
(a measured trial's spline) are evaluated member by member. Each member's
values are computed from its own coefficients and time alone.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from swingleg_pin.reference.fourier import FourierSeries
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
        fourier = [
            j
            for j, ref in enumerate(references)
            if ref is not None and isinstance(ref.series, FourierSeries)
        ]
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
            (references[j].series.harmonics for j in fourier),  # type: ignore[union-attr]
            default=0,
        )
        width = self.nv
        # coefficients of [cos 1..H, sin 1..H] for position, velocity, acceleration rows
        self.coef = np.zeros((n, 3 * width, 2 * harmonics))
        self.mean = np.zeros((n, 3 * width))
        self.kw = np.zeros((n, harmonics))
        self.drift = np.zeros((n, width))
        for j, ref in enumerate(references):
            if ref is None:
                continue
            pick = slice(None) if self.coordinate is None else [int(self.coordinate[j])]
            self.drift[j] = ref._drift[pick]
            series = ref.series
            if not isinstance(series, FourierSeries):
                continue
            h = series.harmonics
            blocks = (
                (series.cos, series.sin),
                (series._vel_cos, series._vel_sin),
                (series._acc_cos, series._acc_sin),
            )
            for b, (c, s) in enumerate(blocks):
                rows = slice(b * width, (b + 1) * width)
                self.coef[j, rows, :h] = c[pick]
                self.coef[j, rows, harmonics : harmonics + h] = s[pick]
            self.mean[j, :width] = series.mean[pick]
            self.kw[j, :h] = series._kw
        # [kw, kw] and [0, -pi/2]: cos and sin from one np.cos, as FourierSeries.evaluate
        self.any_drift = bool(np.any(self.drift != 0.0))  # a periodic cycle has none
        self.kw2 = np.concatenate((self.kw, self.kw), axis=1)
        self.shift = np.concatenate((np.zeros(harmonics), np.full(harmonics, -0.5 * np.pi)))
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
                    values = tuple(x[i : i + 1] for x in values)  # type: ignore[assignment]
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
        cached = self._gathered
        if cached is None or cached[0] is not members:
            cached = (members, self.coef[members], self.kw2[members], self.mean[members])
            self._gathered = cached
        _, coef, kw2, mean = cached
        basis = np.cos(kw2 * t[:, None] + self.shift)
        # one small matrix-vector product per member (independent of the others)
        return np.einsum("mij,mj->mi", coef, basis) + mean
