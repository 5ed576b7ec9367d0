"""A run's metrics as one row of a sweep's table: the columns, their units, their values.

:func:`metrics` flattens a run's summary into columns (errors and torques per
coordinate or agent, the stop, the solver); every value is the summary's own
number (docs/metrics.md lists the columns). Undefined metrics are None (a null
in the table, never NaN). :data:`UNITS` gives each column's unit by suffix.
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING, Any

from swingleg_pin.experiments.consensus import ConsensusRun
from swingleg_pin.experiments.passive import PassiveRun
from swingleg_pin.experiments.tracking import TrackingRun
from swingleg_pin.walking.basin import BasinCellRun
from swingleg_pin.walking.run import WalkCellRun

if TYPE_CHECKING:  # the optimal floor loads Crocoddyl: only where a solve runs
    from swingleg_pin.optimal.swing import OptimalSwingRun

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
    "effort_optimal": "N^2 m^2 s",
    "effort_computed_torque": "N^2 m^2 s",
    "peak_torque_optimal": "N m",
    "peak_torque_computed_torque": "N m",
    "solve_time_s": "s",
    "last_step_period_s": "s",
}


#: The hip origin's prismatic coordinates (Case B): their columns are in m, m/s and N.
LINEAR_COORDINATES = ("hip_x", "hip_z")
#: An angular unit and its linear counterpart, for those coordinates' columns.
_LINEAR = {"rad": "m", "rad/s": "m/s", "N m": "N"}


def unit_of(column: str, coordinate_units: dict[str, str] | None = None) -> str:
    """The unit of a metric column ("" when it has none).

    ``coordinate_units`` (coordinate name -> ``"m"`` or ``"rad"``) names the linear
    coordinates; by default the hip origin's ``hip_x`` and ``hip_z``, whose errors
    are in m (m/s) and torques in N.
    """
    units = coordinate_units or dict.fromkeys(LINEAR_COORDINATES, "m")
    linear = any(column.startswith(name + "_") and u == "m" for name, u in units.items())
    for suffix in sorted(UNITS, key=len, reverse=True):
        if column.endswith(suffix):
            unit = UNITS[suffix]
            return _LINEAR.get(unit, unit) if linear else unit
    return "s" if column.endswith("_s") else ""


def _solver(out: dict[str, Any], solver: dict[str, Any]) -> None:
    for k in ("rhs_evaluations", "accepted_steps", "rejected_steps", "segments", "events"):
        if k in solver:
            out[k] = int(solver[k])


def _optional(value: float | None) -> float | None:
    """A metric that may be undefined (None: a null in the table, never NaN)."""
    return None if value is None else float(value)


def _optimal_metrics(s: dict[str, Any]) -> dict[str, Any]:
    """An optimal swing's columns: its cost and solve, effort and peak torque against
    computed torque's, the terminal errors (rad, rad/s; m, m/s)."""
    return {
        "duration_s": float(s["duration_s"]),
        "cost": float(s["cost"]),
        "iterations": int(s["iterations"]),
        "converged": bool(s["converged"]),
        "solve_time_s": float(s["solve_time_s"]),
        "terminal_error": float(s["terminal_error"]),
        "replay_terminal_error": float(s["replay_terminal_error"]),
        "effort_optimal": float(s["effort"]["optimal"]),
        "effort_computed_torque": float(s["effort"]["computed_torque"]),
        "peak_torque_optimal": float(s["peak_torque"]["optimal"]),
        "peak_torque_computed_torque": float(s["peak_torque"]["computed_torque"]),
        "stop_engaged_knots": int(s["stop"]["engaged_knots"]),
    }


def metrics(
    run: TrackingRun | ConsensusRun | PassiveRun | OptimalSwingRun | WalkCellRun | BasinCellRun,
) -> dict[str, Any]:
    """A run's metrics as flat columns (errors and torques per coordinate, the stop, solver)."""
    if isinstance(run, WalkCellRun | BasinCellRun):
        return run.row()
    s: dict[str, Any] = dict(run.summary)
    optimal = sys.modules.get("swingleg_pin.optimal.swing")  # loaded if a solve ran here
    if optimal is not None and isinstance(run, optimal.OptimalSwingRun):
        return _optimal_metrics(s)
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
        out["saturated_evaluations"] = int(s["solver"]["saturated_evaluations"])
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
    elif isinstance(run, ConsensusRun):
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
