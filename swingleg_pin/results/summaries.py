"""The typed summaries of runs (``summary.json``): what each key holds, with units."""

from __future__ import annotations

from typing import Any, TypedDict

#: A JSON-ready document (str keys; numbers, strings, lists, dicts, None): the parts of a
#: summary whose shape depends on the run (solver statistics, the fit report, ...).
Summary = dict[str, Any]


class CoordinateMetrics(TypedDict):
    """Tracking metrics of one coordinate (rad and rad/s, or m and m/s; torques in N m or N)."""

    unit: str
    max_error: float
    rms_error: float
    max_error_percent_of_range: float | None  # None when the desired range is round-off
    max_velocity_error: float
    rms_velocity_error: float
    max_velocity_error_percent_of_range: float | None
    range: float
    peak_torque: float
    peak_layer_torque: float


class StopSummary(TypedDict):
    """The knee stop of a tracking run: its parameters and when it pushed."""

    knee_flexion_deg: float | None
    stiffness: float
    damping: float
    sharpness: float
    switch: str
    activations_s: list[list[float]]
    engaged_time_s: float
    peak_stop_torque: float


class _TrackingSummaryRequired(TypedDict):
    case: str
    leg: str
    gait: str
    strides: float | None
    stride_s: float | None
    duration_s: float
    impact_compensation: bool
    mismatch: float
    gains: dict[str, float]
    stop: StopSummary
    coordinates: dict[str, CoordinateMetrics]
    limit_stops: Summary
    saturation_fraction: dict[str, float] | None
    solver: Summary


class TrackingSummary(_TrackingSummaryRequired, total=False):
    """The summary of a tracking run (``summary.json``, less its ``setup``).

    ``speed_m_s``/``speed_source``: the hip origin's speed and where it came from
    (None for a fixed hip); ``reference``: how the reference follows its source
    (:meth:`~swingleg_pin.reference.FitReport.as_dict`).
    """

    speed_m_s: float | None
    speed_source: str | None
    reference: Summary


class _ConsensusSummaryRequired(TypedDict):
    leg: str
    agents: list[str]
    graph: str
    alpha: float
    beta: float
    scenario: str
    mode: str
    duration_s: float
    max_error: list[float]
    rms_error: list[float]
    max_error_after_1s: list[float] | None
    peak_torque: list[float]
    stop_activations_s: list[tuple[float, float]]
    wall_time_s: float
    solver: Summary


class ConsensusSummary(_ConsensusSummaryRequired, total=False):
    """The summary of a consensus run, per agent in agent order (rad, N m).

    ``step``: per agent index, ``settling_time_2pct_s``, ``steady_state_error``,
    ``overshoot`` (step scenarios only).
    """

    step: dict[str, dict[str, float]]


#: Name of the manifest a run directory keeps.
MANIFEST = "swingleg-manifest.json"
