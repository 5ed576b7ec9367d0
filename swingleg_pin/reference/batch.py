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
    """

    def __init__(self, references: Sequence[JointReference | None], nv: int) -> None:
        n = len(references)
        self.nv = nv
        self.references = list(references)
        fourier = [
            j
            for j, ref in enumerate(references)
            if ref is not None and isinstance(ref.series, FourierSeries)
        ]
        self.other = np.array(
            [j for j, ref in enumerate(references) if ref is not None and j not in set(fourier)],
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
        # coefficients of [cos 1..H, sin 1..H] for position, velocity, acceleration rows
        self.coef = np.zeros((n, 3 * nv, 2 * harmonics))
        self.mean = np.zeros((n, 3 * nv))
        self.kw = np.zeros((n, harmonics))
        self.drift = np.zeros((n, nv))
        for j in fourier:
            ref = references[j]
            assert ref is not None
            series = ref.series
            assert isinstance(series, FourierSeries)
            h = series.harmonics
            for block, (c, s) in enumerate(
                ((series.cos, series.sin), (series._vel_cos, series._vel_sin))
                + ((series._acc_cos, series._acc_sin),)
            ):
                rows = slice(block * nv, (block + 1) * nv)
                self.coef[j, rows, :h] = c
                self.coef[j, rows, harmonics : harmonics + h] = s
            self.mean[j, :nv] = series.mean
            self.kw[j, :h] = series._kw
        for j in range(n):
            if references[j] is not None:
                self.drift[j] = references[j]._drift  # type: ignore[union-attr]

    def evaluate(
        self, members: np.ndarray, t: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q_d, v_d, a_d)`` of members ``members`` at times ``t`` (s), each (m, nv)."""
        nv = self.nv
        if self.all_fourier:
            out = self._fourier(members, t)
        else:
            out = np.zeros((members.size, 3 * nv))
            kind = self.kind[members]
            rows = np.flatnonzero(kind == 1)
            if rows.size:
                out[rows] = self._fourier(members[rows], t[rows])
            for r in np.flatnonzero(kind == 2).tolist():
                ref = self.references[int(members[r])]
                assert ref is not None
                q, v, a = ref.evaluate(float(t[r]))
                out[r, :nv], out[r, nv : 2 * nv], out[r, 2 * nv :] = q, v, a
                out[r, :nv] -= ref._drift * t[r]  # added back below with the others
                out[r, nv : 2 * nv] -= ref._drift
        drift = self.drift[members]
        return out[:, :nv] + drift * t[:, None], out[:, nv : 2 * nv] + drift, out[:, 2 * nv :]

    def _fourier(self, members: np.ndarray, t: np.ndarray) -> np.ndarray:
        phase = self.kw[members] * t[:, None]
        basis = np.concatenate((np.cos(phase), np.sin(phase)), axis=1)
        # one small matrix-vector product per member (independent of the others)
        return np.matmul(self.coef[members], basis[:, :, None])[:, :, 0] + self.mean[members]
