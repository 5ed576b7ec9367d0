"""Running a chunk of a sweep's cells, and a run's metrics as one table row.

:func:`run_chunk` is what a Dask task runs: the chunk's cells through the
batched simulator (``run_tracking_batch``, ``run_consensus_batch``,
``run_passive_batch``; one batch per leg structure), each cell a row: its key,
parameters, ``status`` (``"ok"`` or ``"error"`` with the message) and the
metrics of its summary (:func:`metrics`), with their units in :data:`UNITS`.
A cell that raises is an error row; the others are not affected.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any, cast

from swingleg_pin.errors import SwingLegError
from swingleg_pin.experiments.consensus import ConsensusRun, ConsensusSetup, run_consensus_batch
from swingleg_pin.experiments.passive import PassiveRun, PassiveSetup, run_passive_batch
from swingleg_pin.experiments.tracking import TrackingRun, TrackingSetup, run_tracking_batch
from swingleg_pin.sweep.spec import Setup

#: Units of the metric columns, by suffix (longest match first); others are unitless.
UNITS = {
    "_max_error": "rad",
    "_rms_error": "rad",
    "_max_velocity_error": "rad/s",
    "_rms_velocity_error": "rad/s",
    "_peak_torque": "N m",
    "_range": "rad",
    "_peak_velocity": "rad/s",
    "_settling_time_2pct_s": "s",
    "_steady_state_error": "rad",
    "_overshoot": "rad",
    "_max_error_after_1s": "rad",
    "peak_stop_torque": "N m",
    "stop_engaged_time_s": "s",
    "max_penetration_rad": "rad",
    "energy_lost_j": "J",
    "wall_time_s": "s",
    "duration_s": "s",
}


def unit_of(column: str, coordinate_units: dict[str, str] | None = None) -> str:
    """The unit of a metric column ("" when it has none)."""
    if coordinate_units:
        for name, unit in coordinate_units.items():
            if column.startswith(name + "_") and column.endswith(("_max_error", "_rms_error")):
                return unit
    for suffix in sorted(UNITS, key=len, reverse=True):
        if column.endswith(suffix):
            return UNITS[suffix]
    return "s" if column.endswith("_s") else ""


def _solver(out: dict[str, Any], solver: dict[str, Any]) -> None:
    for k in ("rhs_evaluations", "accepted_steps", "rejected_steps", "segments", "events"):
        if k in solver:
            out[k] = int(solver[k])
    out["wall_time_s"] = float(solver.get("wall_time_s", 0.0))


def _optional(value: float | None) -> float | None:
    """A metric that may be undefined (None: a null in the table, never NaN)."""
    return None if value is None else float(value)


def metrics(run: TrackingRun | ConsensusRun | PassiveRun) -> dict[str, Any]:
    """A run's metrics as flat columns (errors and torques per coordinate, the stop, solver)."""
    s: dict[str, Any] = dict(run.summary)
    out: dict[str, Any] = {"duration_s": float(s["duration_s"])}
    if isinstance(run, TrackingRun):
        for name, c in s["coordinates"].items():
            for k in ("max_error", "rms_error", "max_velocity_error", "rms_velocity_error",
                      "peak_torque"):  # fmt: skip
                out[f"{name}_{k}"] = float(c[k])
        stop = s["stop"]
        out["stop_engagements"] = len(stop["activations_s"])
        out["stop_engaged_time_s"] = float(stop["engaged_time_s"])
        out["peak_stop_torque"] = float(stop["peak_stop_torque"])
        out["saturated_evaluations"] = int(s["solver"].get("saturated_evaluations", 0))
    elif isinstance(run, PassiveRun):
        for name, c in s["coordinates"].items():
            out[f"{name}_range"] = float(c["range"])
            out[f"{name}_peak_velocity"] = float(c["peak_velocity"])
        stop = s["stop"]
        out["stop_engagements"] = int(stop["engagements"])
        out["stop_engaged_time_s"] = float(stop["engaged_time_s"])
        out["peak_stop_torque"] = float(stop["peak_stop_torque"])
        out["max_penetration_rad"] = _optional(stop["max_penetration_rad"])
        out["energy_lost_j"] = float(s["energy_j"]["lost"])
    else:
        for i, agent in enumerate(s["agents"]):
            out[f"{agent}_max_error"] = float(s["max_error"][i])
            out[f"{agent}_rms_error"] = float(s["rms_error"][i])
            if s.get("max_error_after_1s") is not None:
                out[f"{agent}_max_error_after_1s"] = float(s["max_error_after_1s"][i])
        for i, name in enumerate(run.leg.joints.names):
            out[f"{name}_peak_torque"] = float(s["peak_torque"][i])
        out["stop_engagements"] = len(s["stop_activations_s"])
        for i, step in (s.get("step") or {}).items():
            agent = s["agents"][int(i)]
            out[f"{agent}_settling_time_2pct_s"] = _optional(step["settling_time_2pct_s"])
            out[f"{agent}_steady_state_error"] = float(step["steady_state_error"])
            out[f"{agent}_overshoot"] = _optional(step["overshoot"])
    _solver(out, s["solver"])
    return out


def _run_batch(kind: str, setups: list[Setup]) -> list[Any]:
    # a chunk's setups are all of its kind's class (built by the spec for that kind)
    if kind == "track":
        return run_tracking_batch(cast(list[TrackingSetup], setups))
    if kind == "consensus":
        return run_consensus_batch(cast(list[ConsensusSetup], setups))
    return run_passive_batch(cast(list[PassiveSetup], setups))


def _structures(kind: str, setups: list[Setup]) -> list[list[int]]:
    """Cells grouped so that each group's legs share a structure (one batch each)."""
    groups: dict[tuple, list[int]] = {}
    for i, s in enumerate(setups):
        if isinstance(s, TrackingSetup):
            key: tuple = (s.leg_name, s.case, s.ankle)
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
