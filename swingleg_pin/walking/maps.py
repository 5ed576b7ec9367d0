"""A walk sweep's stability map: over two of its axes (a controller's gains), where the
period-one gait exists, walks and is stable, beside seed 001's consensus condition on the
same cells (issue 29's gain map: does a consensus-stable gain pair make a stable gait?).

Computing only (the figure is :func:`swingleg_pin.figures.walking.stability_map_figure`):
rows are a sweep table's (columns as :meth:`swingleg_pin.walking.run.WalkCellRun.row` writes
them, with the cell's keys), failed cells left out.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from swingleg_pin.errors import InvalidParameterError


@dataclass(frozen=True)
class StabilityMap:
    """The grid of a two-axis walk sweep, rows ``ys`` by columns ``xs``.

    Attributes:
        x, y: the axes' names; xs (nx,), ys (ny,): their values, increasing.
        multiplier: the gait's largest multiplier modulus (ny, nx); NaN without a gait.
        outcome: the walk's outcome per cell ("walking", "fell", "no_gait"; "" for no cell).
        condition: seed 001's largest real part of the consensus matrix's eigenvalues
            (ny, nx; NaN unless the cell's controller is consensus).
    """

    x: str
    y: str
    xs: np.ndarray
    ys: np.ndarray
    multiplier: np.ndarray
    outcome: np.ndarray
    condition: np.ndarray

    @property
    def stable(self) -> np.ndarray:
        """Cells whose gait is stable (largest multiplier modulus < 1) and walked its steps,
        (ny, nx)."""
        with np.errstate(invalid="ignore"):
            return (self.outcome == "walking") & (self.multiplier < 1.0)

    @property
    def consensus_stable(self) -> np.ndarray:
        """Cells where seed 001's condition holds (max Re eig < 0), (ny, nx)."""
        with np.errstate(invalid="ignore"):
            return self.condition < 0.0

    def agreement(self) -> float | None:
        """The fraction of the cells with a consensus condition where it and the gait agree
        on stability, or None when no cell has the condition."""
        known = np.isfinite(self.condition)
        if not known.any():
            return None
        return float(np.mean(self.stable[known] == self.consensus_stable[known]))


def _value(row: Mapping[str, Any], name: str) -> float:
    value = row.get(name)
    return float("nan") if value is None else float(value)


def stability_map(rows: Sequence[Mapping[str, Any]], x: str, y: str) -> StabilityMap:
    """The :class:`StabilityMap` of a walk sweep's finished rows over axes ``x`` and ``y``
    (raises :class:`InvalidParameterError` when a column is missing or two rows share a
    cell: the other axes must have one value)."""
    ok = [r for r in rows if r.get("status", "ok") == "ok"]
    if not ok:
        raise InvalidParameterError("the table has no finished cells to map")
    for name in (x, y, "outcome", "max_abs_multiplier"):
        if name not in ok[0]:
            raise InvalidParameterError(f"column {name!r} is not in the walk table")
    xs = np.unique([float(r[x]) for r in ok])
    ys = np.unique([float(r[y]) for r in ok])
    shape = (ys.size, xs.size)
    multiplier = np.full(shape, np.nan)
    condition = np.full(shape, np.nan)
    outcome = np.full(shape, "", dtype=object)
    for r in ok:
        i, j = int(np.searchsorted(ys, float(r[y]))), int(np.searchsorted(xs, float(r[x])))
        if outcome[i, j]:
            raise InvalidParameterError(
                f"two cells at {x} = {r[x]}, {y} = {r[y]}: a stability map needs a sweep "
                "over these two axes alone"
            )
        outcome[i, j] = str(r["outcome"])
        multiplier[i, j] = _value(r, "max_abs_multiplier")
        condition[i, j] = _value(r, "consensus_max_real_eigenvalue")
    return StabilityMap(x, y, xs, ys, multiplier, outcome, condition)
