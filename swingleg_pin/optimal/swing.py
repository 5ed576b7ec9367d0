"""An optimal swing of a case's leg, from toe-off to heel strike, against computed torque.

:func:`run_optimal_swing` takes an :class:`OptimalSetup` (Case A or B of seed 000,
the normal gait or any gait file the package reads), and

1. loads the case's leg with its knee stop (the tracking runs' defaults: the stop
   at 3 deg of knee flexion, Table 1's k and c, r = 1e6 1/rad);
2. builds the swing: the gait reference from toe-off (``toe_off_fraction`` of the
   cycle after heel strike; 0.60 for normal walking: Perry & Burnfield 2010, swing =
   40 % of the cycle) to the next heel strike, start and target states the reference's
   there (a gait file's heel strike: :func:`heel_strike_fraction`);
3. simulates computed torque tracking the same reference between the same states
   (:func:`~swingleg_pin.simulation.simulate`): the comparison, and the warm start;
4. solves the problem (:func:`~swingleg_pin.optimal.solve.solve_swing`);
5. replays the optimal torques as a feed-forward input in ``simulate`` (same leg,
   layers and integrator as the rest of the package) and reports its terminal error.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from swingleg_pin.control.computed_torque import ComputedTorque, TrackingGains
from swingleg_pin.control.feedforward import FeedForward
from swingleg_pin.leg import Leg
from swingleg_pin.models.loader import load_leg
from swingleg_pin.optimal.problems import (
    SwingTask,
    check_reachable,
    effort,
    knots_for,
)
from swingleg_pin.optimal.setup import (
    KNOT_SPACING_S,
    OptimalSetup,
)
from swingleg_pin.optimal.solve import Progress, SwingSolution, solve_swing
from swingleg_pin.reference.gait import (
    DEFAULT_STRIDE_S,
    ClinicalGait,
    JointReference,
    gait_reference,
    load_gait,
    normal_gait,
)
from swingleg_pin.results.result_file import save_simulated_run
from swingleg_pin.simulation.records import IntegratorOptions, SimulationResult
from swingleg_pin.simulation.simulate import simulate


@dataclass(frozen=True)
class TorqueTrace:
    """Computed torque's swing on a fine grid: times (s), (m,); q, v, q_des, tau, (m, nv)."""

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    q_des: np.ndarray
    tau: np.ndarray


@dataclass(frozen=True)
class SwingPlan:
    """A swing set up for solving: the leg, the task, computed torque's swing and warm start.

    ``computed_torque`` is computed torque tracking the reference in ``simulate`` (the
    gait's swing), or, for a rest-to-rest swing, the inverse dynamics along a
    minimum-jerk motion between the two postures (exact tracking of it).
    """

    setup: OptimalSetup
    leg: Leg
    gait: ClinicalGait
    reference: JointReference
    task: SwingTask
    computed_torque: TorqueTrace
    warm_start: tuple[np.ndarray, np.ndarray]
    #: further warm starts, by name (:func:`~swingleg_pin.optimal.solve.solve_swing`'s fallbacks)
    fallbacks: tuple[tuple[str, tuple[np.ndarray, np.ndarray]], ...] = ()


#: The integrator of the computed-torque runs and the replays (the package's defaults).
REPLAY_OPTIONS = IntegratorOptions()


def heel_strike_fraction(gait: ClinicalGait) -> float:
    """Where heel strike is in ``gait``'s cycle (fraction in [0, 1)).

    The built-in normal gait starts at heel strike (0: not aligned). A gait file's mean
    cycle starts at the hip's maximum flexion (late swing;
    :mod:`swingleg_pin.reference.strides`): its heel strike is found by aligning its hip
    and knee angles with the normal gait's, the cyclic shift (to 0.1 % of the cycle) of
    least squared difference.
    """
    reference = normal_gait()
    phase = np.linspace(0.0, 1.0, 1000, endpoint=False)
    target = reference.angles.sample(phase)
    shifts = phase
    misfit = [
        float(np.sum((gait.angles.sample((phase + shift) % 1.0) - target) ** 2)) for shift in shifts
    ]
    return float(shifts[int(np.argmin(misfit))])


def _swing_reference(setup: OptimalSetup, leg: Leg) -> tuple[ClinicalGait, JointReference, float]:
    gait = load_gait(setup.gait, follow="cycle")
    assert isinstance(gait, ClinicalGait)
    stride = setup.stride_s or gait.stride_s or DEFAULT_STRIDE_S
    swing = (1.0 - setup.toe_off_fraction) * stride
    heel_strike = 0.0 if str(setup.gait) == "normal" else heel_strike_fraction(gait)
    start = (heel_strike + setup.toe_off_fraction) % 1.0
    reference = gait_reference(leg, gait, stride, 1.0 - setup.toe_off_fraction, setup.speed, start)
    return gait, reference, swing


def plan_swing(setup: OptimalSetup) -> SwingPlan:
    """Load, check and build everything the setup's swing needs, short of solving it.

    Raises :class:`~swingleg_pin.errors.InfeasibleProblemError` before any solving
    when the torque limit cannot hold the start or the end state against gravity.
    """
    leg = load_leg(setup.leg_name, **setup.leg_options())
    gait, reference, swing = _swing_reference(setup, leg)
    nv = leg.nv
    q0, v0, _ = reference.evaluate(0.0)
    q1, v1, _ = reference.evaluate(swing)
    duration = setup.duration or swing
    if setup.rest_to_rest:
        v0, v1 = np.zeros(nv), np.zeros(nv)
    knots = setup.knots or knots_for(duration, KNOT_SPACING_S)
    limit = None if setup.torque_limit is None else np.full(nv, float(setup.torque_limit))
    task = SwingTask(
        np.concatenate([q0, v0]),
        np.concatenate([q1, v1]),
        duration,
        knots,
        reference if not setup.rest_to_rest else None,
        limit,
    )
    check_reachable(leg, task)
    times = task.times
    if setup.rest_to_rest:
        trace = _minimum_jerk_trace(leg, task, np.linspace(0.0, duration, 1001))
        at_knots = _minimum_jerk_trace(leg, task, times)
        xs, us = np.hstack([at_knots.q, at_knots.v]), at_knots.tau[:-1]
    else:
        gains = TrackingGains.from_frequency(nv, 20.0, 1.0)
        controller = ComputedTorque(leg, reference, gains)
        ct = simulate(leg, controller, duration, reference, options=REPLAY_OPTIONS)
        trace = TorqueTrace(ct.t, ct.q, ct.v, ct.q_des, ct.tau)
        # warm start: the reference at the knots, computed torque's torque held from each
        q_ref, v_ref, _ = reference.sample(times)
        xs = np.hstack([q_ref, v_ref])
        us = np.array(
            [controller(t, q, v) for t, q, v in zip(times[:-1], q_ref, v_ref, strict=False)]
        )
    # computed torque's torque averaged over each knot interval (its fine-grid samples)
    edges = np.searchsorted(trace.t, times)
    mean_us = np.array(
        [
            trace.tau[a : max(b, a + 1)].mean(axis=0)
            for a, b in zip(edges[:-1], edges[1:], strict=True)
        ]
    )
    fallbacks = (("computed_torque_mean", (xs, mean_us)),)
    return SwingPlan(setup, leg, gait, reference, task, trace, (xs, us), fallbacks)


def _minimum_jerk_trace(leg: Leg, task: SwingTask, t: np.ndarray) -> TorqueTrace:
    """Rest-to-rest minimum-jerk motion between the task's postures and the torque that
    makes the leg follow it exactly (inverse dynamics, layers included)."""
    nv = leg.nv
    q0, q1 = task.x0[:nv], task.x_target[:nv]
    tau_n = t / task.duration
    s = tau_n**3 * (10.0 - 15.0 * tau_n + 6.0 * tau_n**2)
    ds = 30.0 * tau_n**2 * (1.0 - tau_n) ** 2 / task.duration
    dds = 60.0 * tau_n * (1.0 - tau_n) * (1.0 - 2.0 * tau_n) / task.duration**2
    dq = q1 - q0
    q = q0 + np.outer(s, dq)
    v = np.outer(ds, dq)
    a = np.outer(dds, dq)
    tau = np.array([leg.inverse_dynamics(q[i], v[i], a[i]) for i in range(len(t))])
    return TorqueTrace(t, q, v, q, tau)


@dataclass
class OptimalSwingRun:
    """A solved swing: the plan, the solution, the replay and the summary."""

    plan: SwingPlan
    solution: SwingSolution
    replay: SimulationResult
    summary: dict[str, Any]

    def save(self, out_dir: str | os.PathLike[str]) -> dict[str, Path]:
        """Write ``result.npz`` (the replay in ``simulate`` of the optimal torques: the
        package's usual result file, which ``swingleg view --result`` plays) and then
        ``summary.json``; returns the two paths."""
        setup = self.plan.setup
        record = json.loads(json.dumps(dataclasses.asdict(setup), default=str))
        return save_simulated_run(
            out_dir, self.replay, self.summary, record, setup.leg_name, setup.leg_options()
        )


def replay(leg: Leg, solution: SwingSolution) -> SimulationResult:
    """The solution's torques as a feed-forward input in ``simulate`` (same leg and layers),
    from the task's start state over its duration, held per knot."""
    task = solution.task
    nv = leg.nv
    return simulate(
        leg,
        FeedForward(task.dt, solution.us),
        task.duration,
        task.reference,
        q0=task.x0[:nv],
        v0=task.x0[nv:],
        options=REPLAY_OPTIONS,
        control_period=task.dt,
    )


def _trapezoid_effort(result: TorqueTrace) -> float:
    return float(np.trapezoid(np.sum(result.tau**2, axis=1), result.t))


def _peak(torques: np.ndarray) -> float:
    return float(np.max(np.abs(torques)))


def swing_summary(
    plan: SwingPlan, solution: SwingSolution, rerun: SimulationResult
) -> dict[str, Any]:
    """The contract's summary of one swing (see docs/optimal.md)."""
    task, setup, leg = plan.task, plan.setup, plan.leg
    final = rerun.q[-1], rerun.v[-1]
    replay_error = float(np.max(np.abs(np.concatenate(final) - task.x_target)))
    ct = plan.computed_torque
    names = list(leg.joints.names)
    summary: dict[str, Any] = {
        "problem": setup.problem,
        "case": setup.case,
        "leg": setup.leg_name,
        "gait": setup.gait,
        "knots": task.knots,
        "dt_s": task.dt,
        "duration_s": task.duration,
        "cost": solution.cost,
        "iterations": solution.iterations,
        "converged": solution.converged,
        "solve_time_s": solution.solve_time_s,
        "terminal_error": solution.terminal_error,
        "replay_terminal_error": replay_error,
        "effort": {
            "optimal": effort(solution.us, task.dt),
            "computed_torque": _trapezoid_effort(ct),
        },
        "peak_torque": {"optimal": _peak(solution.us), "computed_torque": _peak(ct.tau)},
        "peak_torque_per_coordinate": {
            "optimal": dict(zip(names, np.max(np.abs(solution.us), axis=0).tolist(), strict=True)),
            "computed_torque": dict(
                zip(names, np.max(np.abs(ct.tau), axis=0).tolist(), strict=True)
            ),
        },
        "torque_limit": setup.torque_limit,
        "stop": {
            "stiffness_n_m_per_rad": setup.stop_stiffness,
            "damping_n_m_s_per_rad": setup.stop_damping,
            "sharpness_per_rad": setup.sharpness,
            "engaged_knots": int(
                sum(bool(leg.stop.engaged(x[: leg.nv], x[leg.nv :])) for x in solution.xs)
            )
            if leg.stop is not None
            else 0,
        },
        "stages": [s.as_dict() for s in solution.stages],
        "start_state": task.x0.tolist(),
        "target_state": task.x_target.tolist(),
        "coordinates": names,
        "units": {
            "effort": "N^2 m^2 s (N^2 s for prismatic coordinates)",
            "peak_torque": "N m (N for prismatic coordinates)",
            "terminal_error": "rad, rad/s (m, m/s for prismatic coordinates)",
        },
    }
    if setup.problem == "track" and task.reference is not None:
        q_ref, _, _ = task.reference.sample(task.times)
        q_opt = solution.xs[:, : leg.nv]
        ct_error = np.max(np.abs(ct.q - ct.q_des))
        summary["tracking_error"] = {
            "optimal": float(np.max(np.abs(q_opt - q_ref))),
            "computed_torque": float(ct_error),
        }
    return summary


def run_optimal_swing(
    setup: OptimalSetup | None = None, progress: Progress | None = None, **fields: Any
) -> OptimalSwingRun:
    """Plan, solve and replay one swing (keyword arguments are :class:`OptimalSetup` fields).

    Example:
        >>> run = run_optimal_swing(case="A", problem="effort")
        >>> effort = run.summary["effort"]
        >>> bool(effort["optimal"] <= effort["computed_torque"]), run.summary["converged"]
        (True, True)
    """
    started = time.perf_counter()
    setup = setup or OptimalSetup(**fields)
    plan = plan_swing(setup)
    solution = solve_swing(
        plan.leg,
        plan.task,
        plan.warm_start,
        setup.problem,
        setup.weights,
        setup.solver,
        progress,
        plan.fallbacks,
    )
    rerun = replay(solution.leg, solution)
    summary = swing_summary(plan, solution, rerun)
    summary["wall_time_s"] = time.perf_counter() - started
    if not math.isfinite(summary["cost"]):
        summary["converged"] = False
    return OptimalSwingRun(plan, solution, rerun, summary)
