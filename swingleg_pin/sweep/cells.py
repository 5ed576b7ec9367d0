"""Running a chunk of a sweep's cells, and a run's metrics as one table row.

:func:`run_chunk` is what a Dask task runs: the chunk's cells through the
batched simulator (``run_tracking_batch``, ``run_consensus_batch``,
``run_passive_batch``; one batch per leg structure; ``run_optimal_swing`` per
cell), each cell a row: its key, parameters, ``status`` (``"ok"`` or ``"error"``
with the message) and the metrics of its summary (:func:`swingleg_pin.sweep.rows.metrics`).
A cell that raises is an error row; the others are not affected.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any, cast

from swingleg_pin.errors import SwingLegError
from swingleg_pin.experiments.consensus import ConsensusSetup, run_consensus_batch
from swingleg_pin.experiments.passive import PassiveSetup, run_passive_batch
from swingleg_pin.experiments.tracking import TrackingSetup, run_tracking_batch
from swingleg_pin.optimal.setup import OptimalSetup
from swingleg_pin.sweep.rows import metrics
from swingleg_pin.sweep.spec import Setup
from swingleg_pin.walking.basin import BasinCell, run_basin_cells
from swingleg_pin.walking.run import WalkCell, run_walk_cell


def _run_batch(kind: str, setups: list[Setup]) -> list[Any]:
    # a chunk's setups are all of its kind's class (built by the spec for that kind)
    if kind == "track":
        return run_tracking_batch(cast(list[TrackingSetup], setups))
    if kind == "consensus":
        return run_consensus_batch(cast(list[ConsensusSetup], setups))
    if kind == "walk":  # one walker per cell
        return [run_walk_cell(cell) for cell in cast(list[WalkCell], setups)]
    if kind == "basin":  # a group's cells share a walker: stepped together
        return run_basin_cells(cast(list[BasinCell], setups))
    if kind == "optimal":  # one solve per cell (no batch); Crocoddyl loaded only here
        from swingleg_pin.optimal.swing import run_optimal_swing

        outcomes: list[Any] = []
        for setup in cast(list[OptimalSetup], setups):
            try:
                outcomes.append(run_optimal_swing(setup))
            except SwingLegError as exc:
                outcomes.append(exc)
        return outcomes
    return run_passive_batch(cast(list[PassiveSetup], setups))


def _structures(kind: str, setups: list[Setup]) -> list[list[int]]:
    """Cells grouped so that each group's legs share a structure (one batch each)."""
    groups: dict[tuple, list[int]] = {}
    for i, s in enumerate(setups):
        if isinstance(s, TrackingSetup):
            key: tuple = (s.leg_name, s.case, s.ankle)
        elif isinstance(s, OptimalSetup):
            key = (s.leg_name,)
        elif isinstance(s, WalkCell):
            key = (s.model,)
        elif isinstance(s, BasinCell):
            key = s.walker_key()
        else:
            key = (s.leg, getattr(s, "ankle", False))
        groups.setdefault(key, []).append(i)
    return list(groups.values())


def run_chunk(
    kind: str,
    cells: list[tuple[str, dict[str, Any], Setup]],
    keep_runs: str | None = None,
) -> list[dict[str, Any]]:
    """Run ``(key, params, setup)`` cells; one row each (see the module docstring).

    ``keep_runs``: a directory where each finished cell's run is saved as
    ``KEY/result.npz`` and ``KEY/summary.json`` (as the commands write them).
    """
    setups = [setup for _, _, setup in cells]
    rows: list[dict[str, Any] | None] = [None] * len(cells)
    pid = os.getpid()
    for group in _structures(kind, setups):
        start = time.perf_counter()
        try:
            outcomes = _run_batch(kind, [setups[i] for i in group])
        except SwingLegError as exc:  # pragma: no cover - a batch-wide refusal
            outcomes = [exc] * len(group)
        share = (time.perf_counter() - start) / len(group)
        for i, outcome in zip(group, outcomes, strict=True):
            key, params, _ = cells[i]
            row: dict[str, Any] = {"key": key, **params, "worker_pid": pid}
            if isinstance(outcome, Exception):
                row.update(status="error", error=str(outcome))
            else:
                try:
                    row.update(status="ok", error=None, **metrics(outcome))
                    row["wall_time_s"] = share  # the cell's share of its batch's time
                    if keep_runs is not None:
                        outcome.save(Path(keep_runs) / key)
                except SwingLegError as exc:
                    row.update(status="error", error=str(exc))
            rows[i] = row
    return [r for r in rows if r is not None]
