"""What the summaries of runs say: each key computed from the run's own output arrays.

:func:`tracking_summary`, :func:`passive_summary` and :func:`consensus_summary`
build the ``summary.json`` documents of the three kinds of run, every number
through :mod:`swingleg_pin.results.metrics` (docs/metrics.md lists every key
with its formula, units and samples). Undefined metrics are ``None``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from swingleg_pin.forces import KneeStop
from swingleg_pin.leg import Leg
from swingleg_pin.results import (
    ConsensusSummary,
    CoordinateMetrics,
    StopSummary,
    Summary,
    TrackingSummary,
)
from swingleg_pin.results import metrics as m
from swingleg_pin.simulation.records import SimulationResult

#: The first second of a consensus run is its transient: ``max_error_after_1s`` leaves it out.
TRANSIENT_S = 1.0


def coordinate_units(leg: Leg) -> list[str]:
    """Per coordinate: ``"m"`` for the hip origin's prismatic joints, ``"rad"`` otherwise."""
    return ["m" if i in (leg.joints.hip_x, leg.joints.hip_z) else "rad" for i in range(leg.nv)]


def tracking_coordinates(leg: Leg, result: SimulationResult) -> dict[str, CoordinateMetrics]:
    """Per coordinate of a tracking run: its errors against the reference, its range, its peak
    torques (every sample of the output grid)."""
    units = coordinate_units(leg)
    coords: dict[str, CoordinateMetrics] = {}
    for i, name in enumerate(result.names):
        e = result.q[:, i] - result.q_des[:, i]
        ev = result.v[:, i] - result.v_des[:, i]
        value_range, rate_range = m.span(result.q_des[:, i]), m.span(result.v_des[:, i])
        coords[name] = {
            "unit": units[i],
            "max_error": m.max_abs(e),
            "rms_error": m.rms(e),
            "max_error_percent_of_range": m.percent_of_range(m.max_abs(e), value_range),
            "max_velocity_error": m.max_abs(ev),
            "rms_velocity_error": m.rms(ev),
            "max_velocity_error_percent_of_range": m.percent_of_range(m.max_abs(ev), rate_range),
            "range": value_range,
            "peak_torque": m.max_abs(result.tau[:, i]),
            "peak_layer_torque": m.max_abs(result.tau_layers[:, i]),
        }
    return coords


def stop_section(stop: KneeStop, result: SimulationResult, stop_deg: float | None) -> StopSummary:
    """The knee stop of a run: its parameters and every contact (``activations_s``)."""
    return {
        "knee_flexion_deg": stop_deg,
        "stiffness": stop.params.stiffness,
        "damping": stop.params.damping,
        "sharpness": stop.params.sharpness,
        "switch": stop.params.switch,
        "activations_s": [list(a) for a in result.activations],
        "engaged_time_s": m.engaged_time(result.activations),
        "peak_stop_torque": m.max_abs(result.stop_torque),
    }


def limit_stop_section(leg: Leg, result: SimulationResult) -> Summary:
    """Per joint-limit stop of the leg (by name): every located contact and the time engaged."""
    knee = leg.stop.name if leg.stop is not None else None
    return {
        name: {
            "contacts_s": [list(c) for c in contacts],
            "engaged_time_s": m.engaged_time(contacts),
        }
        for name, contacts in result.stop_contacts.items()
        if name != knee
    }


def tracking_summary(
    setup: Any,
    leg: Leg,
    result: SimulationResult,
    stride_s: float | None,
    gait_name: str,
    strides: float | None,
    torque_limit: np.ndarray | None,
) -> TrackingSummary:
    """The summary of a tracking run (a ``TrackingSetup``'s, on the plant ``leg``); the
    saturation fractions use the controller's ``torque_limit`` (None: no limit)."""
    names = list(result.names)
    saturation = None
    if torque_limit is not None:
        saturation = {
            n: m.saturation_fraction(result.tau[:, i], float(torque_limit[i]))
            for i, n in enumerate(names)
        }
    stop = leg.stop
    assert stop is not None  # a tracking plant has a knee stop (checked when planned)
    return {
        "case": setup.case,
        "leg": leg.name,
        "gait": gait_name,
        "strides": strides,
        "stride_s": stride_s,
        "duration_s": float(result.t[-1]),
        "impact_compensation": setup.impact_compensation,
        "mismatch": setup.mismatch,
        "gains": {
            "natural_frequency_rad_s": setup.natural_frequency,
            "damping_ratio": setup.damping_ratio,
        },
        "stop": stop_section(stop, result, setup.stop_deg),
        "coordinates": tracking_coordinates(leg, result),
        "limit_stops": limit_stop_section(leg, result),
        "saturation_fraction": saturation,
        "solver": dict(result.stats),
    }


def passive_summary(setup: Any, leg: Leg, result: SimulationResult) -> Summary:
    """The summary of a passive swing (a ``PassiveSetup``'s): per coordinate its excursion,
    the stop's contacts, and the energy the swing lost (J, > 0 when the stop dissipates)."""
    theta = leg.absolute_map.to_absolute(result.q)
    coords: dict[str, Any] = {}
    for i, name in enumerate(result.names):
        coords[name] = {
            "unit": "rad",
            "range": m.span(result.q[:, i]),
            "min": float(result.q[:, i].min()),
            "max": float(result.q[:, i].max()),
            "peak_velocity": m.max_abs(result.v[:, i]),
            "final_absolute_angle": float(theta[-1, i]),
        }
    energy0 = leg.energy(result.q[0], result.v[0])
    energy1 = leg.energy(result.q[-1], result.v[-1])
    stop = leg.stop
    assert stop is not None  # a passive swing's leg has a knee stop (checked when planned)
    section: Summary = dict(stop_section(stop, result, setup.stop_deg))
    section["engagements"] = len(result.activations)
    section["max_penetration_rad"] = m.peak_penetration(result.penetration)
    return {
        "kind": "passive",
        "leg": leg.name,
        "duration_s": float(result.t[-1]),
        "theta0_rad": list(setup.theta0),
        "thetadot0_rad_s": list(setup.thetadot0 or (0.0,) * leg.nv),
        "stop": section,
        "limit_stops": limit_stop_section(leg, result),
        "coordinates": coords,
        "energy_j": {"initial": energy0, "final": energy1, "lost": energy0 - energy1},
        "solver": dict(result.stats),
    }


def step_metrics(t: np.ndarray, x: np.ndarray, delta: np.ndarray, x0: np.ndarray) -> Summary:
    """Per agent (by index) of a step response ``x`` (m, n) to the targets ``delta`` (m, n)
    from ``x0`` (n,): the 2 % settling time, the steady-state error and the overshoot."""
    out: Summary = {}
    for i in range(x.shape[1]):
        target = float(delta[-1, i])
        out[str(i)] = {
            "settling_time_2pct_s": m.settling_time(t, x[:, i], target, float(x0[i])),
            "steady_state_error": m.steady_state_error(x[:, i], target),
            "overshoot": m.overshoot(x[:, i], target, float(x0[i])),
        }
    return out


def consensus_summary(
    setup: Any,
    leg: Leg,
    agent_names: Sequence[str],
    t: np.ndarray,
    x: np.ndarray,
    delta: np.ndarray,
    tau: np.ndarray,
    activations: list[tuple[float, float]],
    wall_time_s: float,
    solver: Summary,
) -> ConsensusSummary:
    """The summary of a consensus run (a ``ConsensusSetup``'s), per agent in agent order:
    errors of the agents' positions ``x`` against their targets ``delta``, peak joint torques."""
    err = x - delta
    n = x.shape[1]
    after = t >= TRANSIENT_S
    summary: ConsensusSummary = {
        "leg": leg.name,
        "agents": list(agent_names),
        "graph": setup.graph,
        "alpha": setup.alpha,
        "beta": setup.beta,
        "scenario": setup.scenario,
        "mode": setup.mode,
        "duration_s": float(t[-1]),
        "max_error": [m.max_abs(err[:, i]) for i in range(n)],
        "rms_error": [m.rms(err[:, i]) for i in range(n)],
        "max_error_after_1s": [m.max_abs(err[after, i]) for i in range(n)]
        if t[-1] > TRANSIENT_S
        else None,
        "peak_torque": [m.max_abs(tau[:, i]) for i in range(tau.shape[1])],
        "stop_activations_s": activations,
        "wall_time_s": wall_time_s,
        "solver": solver,
    }
    if setup.scenario == "step":
        summary["step"] = step_metrics(t, x, delta, x[0])
    return summary
