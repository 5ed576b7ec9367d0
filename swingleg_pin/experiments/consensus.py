"""Seed 001's experiment: leader-follower consensus on a leg, one scenario in one mode.

:func:`run_consensus` builds the graph, the target formation, the controller
and runs one scenario in one mode (data only; the paper's whole set is
:mod:`swingleg_pin.experiments.seed001`).

Scenarios (agent coordinates, absolute angles by default):

``step``
    A constant formation. Inverted leg: seed 001's targets, (0.94 pi, 0.06 pi)
    for the linear model and (0.9 pi, 0.05 pi) for the nonlinear one, from
    the upright state or seed 001's "initial condition 1" (``--initial
    offset``: theta_A = 1.1 pi, theta_B = -0.05, rates -0.1 and -0.05 rad/s).
    Other legs: ``x_ref + 0.2 / (i + 1)`` (rad or m) for agent ``i``.
``sine``
    Inverted leg: (pi + 0.1 pi sin 2 pi t, 0.1 pi sin 4 pi t) linear, (pi +
    0.1 pi sin 2 pi t, 0.05 pi sin 2 pi t) nonlinear. Other legs: ``x_ref +
    0.1 pi sin 2 pi t`` for agent 0 and ``0.05 pi sin 2 pi t`` for the others.
    As in the paper the velocity target ``gamma`` is 0 for step and sine.
``gait``
    The normal-gait reference of the tracking runs (seed 000's swing leg):
    ``delta(t)`` its agent positions, ``gamma(t)`` their rates.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from swingleg_pin.control.consensus import (
    AgentMap,
    ConsensusController,
    Mode,
    consensus_matrices,
    linear_response,
)
from swingleg_pin.control.graphs import make_graph
from swingleg_pin.conventions import stop_angle_from_flexion_deg
from swingleg_pin.errors import (
    InvalidParameterError,
    ResourceLimitError,
    SimulationError,
    SwingLegError,
)
from swingleg_pin.experiments.legs import LegShapeFields, check_ankle, setup_from
from swingleg_pin.experiments.summaries import consensus_summary
from swingleg_pin.leg import Leg
from swingleg_pin.limits import (
    CONSENSUS_ALPHA_RANGE,
    CONSENSUS_BETA_RANGE,
    CONTROL_PERIOD_RANGE_S,
    MAX_CONTROL_UPDATES,
    MAX_SAMPLES,
    STOP_FLEXION_RANGE_DEG,
)
from swingleg_pin.models.loader import load_leg
from swingleg_pin.reference.fourier import FourierSeries
from swingleg_pin.reference.gait import gait_reference, normal_gait
from swingleg_pin.results import ConsensusSummary, Summary, leg_spec, save_run
from swingleg_pin.results.metrics import engaged_samples
from swingleg_pin.simulation.batch import BatchMember, simulate_by_structure
from swingleg_pin.simulation.records import IntegratorOptions, SimulationResult, output_samples
from swingleg_pin.simulation.simulate import simulate
from swingleg_pin.validation import in_range, positive
from swingleg_pin.writing import save_npz

Scenario = Literal["step", "sine", "gait"]
Initial = Literal["rest", "offset"]

#: Seed 001's nonlinear "initial condition 1": (theta_A, theta_B, rates).
SEED001_OFFSET_START = (1.1 * math.pi, -0.05, -0.1, -0.05)


@dataclass(frozen=True)
class ConsensusSetup(LegShapeFields):
    """One consensus run.

    Attributes:
        leg: built-in name or URDF (``human`` keeps its ankle with ``ankle=True``).
        graph: ``"path"``, ``"complete"`` or a graph file.
        alpha, beta: velocity coupling and the Laplacian's scale (both > 0).
        scenario: ``"step"``, ``"sine"`` or ``"gait"``.
        mode: ``"linear"``, ``"relinearize"`` or ``"exact"``.
        duration: s (default 5 for step and sine, one stride for gait).
        initial: ``"rest"`` (the default point, or the gait's start) or ``"offset"``.
        agents: ``"absolute"`` (seed angles) or ``"joint"``.
        control_period: sampling period of the controller (s).
        torque_limit: symmetric torque limit (N m), or None.
        ankle: keep the human leg's ankle (3 agents).
        stop_deg: knee stop at this flexion (deg) for the gait scenario.
        max_samples, max_rhs_evaluations: the run's limits (see
            :class:`~swingleg_pin.simulation.IntegratorOptions`).
        hip_joint, knee_joint: the chain of a URDF file or robot leg (``--hip``, ``--knee``).
        subject_height, subject_mass, subject_sex, subject_table: the subject of
            ``leg="anthropometric"`` (:mod:`swingleg_pin.experiments.legs`).
    """

    leg: str = "inverted"
    graph: str = "path"
    alpha: float = 0.3
    beta: float = 200.0
    scenario: Scenario = "step"
    mode: Mode = "relinearize"
    duration: float | None = None
    initial: Initial = "rest"
    agents: Literal["absolute", "joint"] = "absolute"
    control_period: float = 1e-3
    torque_limit: float | None = None
    ankle: bool = False
    stop_deg: float = 3.0
    max_samples: int = MAX_SAMPLES
    max_rhs_evaluations: int | None = None
    subject_height: float | None = None
    subject_mass: float | None = None
    subject_sex: str = "male"
    subject_table: str = "de_leva"
    hip_joint: str | None = None
    knee_joint: str | None = None

    def __post_init__(self) -> None:
        in_range(self.alpha, CONSENSUS_ALPHA_RANGE, "alpha")
        in_range(self.beta, CONSENSUS_BETA_RANGE, "beta")
        in_range(self.control_period, CONTROL_PERIOD_RANGE_S, "control period (s)")
        in_range(self.stop_deg, STOP_FLEXION_RANGE_DEG, "stop angle (deg of knee flexion)")
        positive(self.max_samples, "max_samples")
        if self.max_rhs_evaluations is not None:
            positive(self.max_rhs_evaluations, "max_rhs_evaluations")
        if self.scenario not in ("step", "sine", "gait"):
            raise InvalidParameterError(
                f"scenario must be step, sine or gait, not {self.scenario!r}"
            )
        if self.mode not in ("linear", "relinearize", "exact"):
            raise InvalidParameterError(
                f"mode must be linear, relinearize or exact, not {self.mode!r}"
            )
        if self.duration is not None:
            positive(self.duration, "duration (s)")
        if self.torque_limit is not None:
            positive(self.torque_limit, "torque limit (N m)")
        check_ankle(self.ankle, self.leg)
        self.shape_options()


@dataclass
class ConsensusRun:
    """A finished consensus run: arrays in agent coordinates plus the summary."""

    setup: ConsensusSetup
    leg: Leg
    agents: AgentMap
    t: np.ndarray
    x: np.ndarray  # agent positions (m, n)
    xdot: np.ndarray  # agent rates (m, n)
    delta: np.ndarray  # target positions (m, n)
    gamma: np.ndarray  # target rates (m, n)
    tau: np.ndarray  # joint torques (m, n)
    activations: list[tuple[float, float]]
    summary: ConsensusSummary

    def save(self, out_dir: str | os.PathLike[str]) -> dict[str, Path]:
        """Write ``result.npz`` and then ``summary.json`` (:func:`save_consensus_run`)."""
        return save_consensus_run(self, out_dir)


def save_consensus_run(run: ConsensusRun, out_dir: str | os.PathLike[str]) -> dict[str, Path]:
    """Write a consensus run's ``result.npz`` and then its ``summary.json`` into ``out_dir``."""
    spec = leg_spec(run.setup.leg, leg_options(run.setup), out_dir)

    def write_result(path: Path) -> None:
        save_npz(
            path,
            kind=np.array("consensus"),
            leg=np.array(run.leg.name),
            leg_spec=np.array(json.dumps(spec)),
            q_des=np.array([run.agents.configuration(d) for d in run.delta]),
            stop_engaged=engaged_samples(run.t, run.activations),
            names=np.array(run.leg.joints.names),
            agent_names=np.array(run.agents.names),
            t=run.t,
            x=run.x,
            xdot=run.xdot,
            delta=run.delta,
            gamma=run.gamma,
            tau=run.tau,
            q=np.array([run.agents.configuration(x) for x in run.x]),
            activations=np.array(run.activations, dtype=float).reshape(-1, 2),
        )

    return save_run(out_dir, write_result, run.summary, asdict(run.setup))


def leg_options(setup: ConsensusSetup) -> dict[str, Any]:
    options: dict[str, Any] = setup.shape_options()
    if setup.ankle:
        options["ankle_joint"] = True
    if setup.scenario == "gait" and setup.leg != "inverted":
        options["stop_angle"] = stop_angle_from_flexion_deg(setup.stop_deg)
    return options


def _load(setup: ConsensusSetup) -> Leg:
    return load_leg(setup.leg, **leg_options(setup))


def _targets(setup: ConsensusSetup, leg: Leg, agents: AgentMap, x_ref: np.ndarray):
    """``(target(t) -> (delta, gamma), duration)`` of a scenario."""
    n = leg.nv
    linear = setup.mode == "linear"
    seed = leg.name == "inverted" and n == 2
    if setup.scenario == "step":
        if seed:
            delta = np.array(
                [0.94 * math.pi, 0.06 * math.pi] if linear else [0.9 * math.pi, 0.05 * math.pi]
            )
        else:
            delta = x_ref + 0.2 / (np.arange(n) + 1.0)
        zero = np.zeros(n)
        return (lambda t: (delta, zero)), setup.duration or 5.0
    if setup.scenario == "sine":
        if seed:
            a2, w2 = (0.1 * math.pi, 4 * math.pi) if linear else (0.05 * math.pi, 2 * math.pi)
            amp = np.array([0.1 * math.pi, a2])
            w = np.array([2 * math.pi, w2])
        else:
            amp = np.full(n, 0.05 * math.pi)
            amp[0] = 0.1 * math.pi
            w = np.full(n, 2 * math.pi)
        zero = np.zeros(n)
        return (lambda t: (x_ref + amp * np.sin(w * t), zero)), setup.duration or 5.0
    ref = gait_reference(leg, normal_gait())
    T = agents.T

    def gait(t: float) -> tuple[np.ndarray, np.ndarray]:
        q, v, _ = ref.evaluate(t)
        return T @ q + agents.c, T @ v

    return gait, setup.duration or ref.duration


def _default_point(setup: ConsensusSetup, leg: Leg) -> np.ndarray:
    """The linearization's default point: q = 0 (upright inverted pendulum, hanging
    swing leg), or for the gait the reference's mean posture, which keeps the
    knee out of the stop (a stop at 3 deg of flexion is engaged at q = 0)."""
    if setup.scenario != "gait":
        return np.zeros(leg.nv)
    series = gait_reference(leg, normal_gait()).series
    assert isinstance(series, FourierSeries)  # the normal gait is a cycle
    q_mean = series.mean.copy()
    if leg.joints.hip_x is not None:
        q_mean[leg.joints.hip_x] = 0.0
    return q_mean


def _initial_state(
    setup: ConsensusSetup, leg: Leg, agents: AgentMap, target
) -> tuple[np.ndarray, np.ndarray]:
    n = leg.nv
    if setup.initial == "offset":
        if leg.name != "inverted" or n != 2:
            raise InvalidParameterError("initial='offset' is seed 001's start of the inverted leg")
        y = np.array(SEED001_OFFSET_START)
        return agents.configuration(y[:2]), np.linalg.solve(agents.T, y[2:])
    if setup.scenario == "gait":
        delta, gamma = target(0.0)
        return agents.configuration(delta), np.linalg.solve(agents.T, gamma)
    return np.zeros(n), np.zeros(n)


@dataclass
class ConsensusPlan:
    """A consensus run set up and ready to simulate (:func:`plan_consensus`).

    Attributes:
        setup, leg, agents: the run's setup, leg and agent coordinates.
        F: the grounded graph matrix; q_ref: the linearization's default point.
        target: the target ``(delta, gamma)`` of the agents at a time.
        duration (s), q0, v0: the run's length and initial state.
        options: integrator settings; controller: the nonlinear modes' controller
            (None in linear mode, which is solved, not simulated).
        started: ``time.perf_counter()`` when planning began.
    """

    setup: ConsensusSetup
    leg: Leg
    agents: AgentMap
    F: np.ndarray
    q_ref: np.ndarray
    target: Any
    duration: float
    q0: np.ndarray
    v0: np.ndarray
    options: IntegratorOptions
    controller: ConsensusController | None
    started: float

    def member(self) -> BatchMember:
        """The run as a member of :func:`~swingleg_pin.simulation.simulate_batch` (nonlinear
        modes only): the controller sampled every control period."""
        if self.controller is None:
            raise InvalidParameterError("a linear-mode consensus run is solved, not simulated")
        return BatchMember(
            self.leg,
            self.controller,
            self.duration,
            q0=self.q0,
            v0=self.v0,
            control_period=self.setup.control_period,
            options=self.options,
        )


def plan_consensus(setup: ConsensusSetup) -> ConsensusPlan:
    """Load, check and build everything a consensus run needs, short of simulating it."""
    start = time.perf_counter()
    leg = _load(setup)
    agents = AgentMap.absolute(leg) if setup.agents == "absolute" else AgentMap.joint(leg)
    graph = make_graph(setup.graph, agents.names)
    F = graph.grounded(setup.beta)
    q_ref = _default_point(setup, leg)
    x_ref = agents.positions(q_ref)
    target, duration = _targets(setup, leg, agents, x_ref)
    q0, v0 = _initial_state(setup, leg, agents, target)
    dt = setup.control_period
    options = IntegratorOptions(
        rtol=1e-8,
        atol=1e-10,
        output_dt=dt,
        max_samples=setup.max_samples,
        max_rhs_evaluations=setup.max_rhs_evaluations,
    )
    updates = duration / dt
    if updates > MAX_CONTROL_UPDATES:
        raise ResourceLimitError(
            f"duration {duration:g} s / control period {dt:g} s = {updates:.3g} controller "
            f"updates, more than the limit of {MAX_CONTROL_UPDATES} (--duration, --control-period)"
        )
    output_samples(duration, options)
    controller = None
    if setup.mode != "linear":
        controller = ConsensusController(
            leg,
            F,
            setup.alpha,
            target,
            setup.mode,
            agents,
            q_ref=q_ref,
            torque_limit=setup.torque_limit,
        )
    return ConsensusPlan(
        setup, leg, agents, F, q_ref, target, duration, q0, v0, options, controller, start
    )


def run_consensus(setup: ConsensusSetup | None = None, **kwargs: Any) -> ConsensusRun:
    """Run one consensus experiment (keywords are :class:`ConsensusSetup` fields)."""
    setup = setup or setup_from(ConsensusSetup, kwargs)
    plan = plan_consensus(setup)
    if plan.controller is None:
        return finish_consensus(plan, None)
    sim = simulate(
        plan.leg,
        plan.controller,
        plan.duration,
        q0=plan.q0,
        v0=plan.v0,
        options=plan.options,
        control_period=setup.control_period,
    )
    return finish_consensus(plan, sim)


def run_consensus_batch(
    setups: Sequence[ConsensusSetup], threads: int = 1
) -> list[ConsensusRun | SwingLegError]:
    """Many consensus runs; the nonlinear ones simulated together (:func:`simulate_batch`).

    Each entry is what :func:`run_consensus` returns for that setup, or the
    error it raises. The per-step gains of the consensus controllers are
    computed member by member at their control instants (Pinocchio's
    ``computeABADerivatives`` has no batched version); the plant between them
    is one batched ABA per stage. Linear-mode runs are solved one by one.
    """
    plans: list[ConsensusPlan | SwingLegError] = []
    for setup in setups:
        try:
            plans.append(plan_consensus(setup))
        except SwingLegError as exc:
            plans.append(exc)
    simulated = [p for p in plans if isinstance(p, ConsensusPlan) and p.controller is not None]
    results = simulate_by_structure([s.member() for s in simulated], threads)
    outcomes = {id(s): r for s, r in zip(simulated, results, strict=True)}
    out: list[ConsensusRun | SwingLegError] = []
    for p in plans:
        if isinstance(p, SwingLegError):
            out.append(p)
            continue
        try:
            if p.controller is None:
                out.append(finish_consensus(p, None))
                continue
            sim = outcomes[id(p)]
            out.append(sim if isinstance(sim, SwingLegError) else finish_consensus(p, sim))
        except SwingLegError as exc:
            out.append(exc)
    return out


def finish_consensus(plan: ConsensusPlan, sim: SimulationResult | None) -> ConsensusRun:
    """The :class:`ConsensusRun` of a planned run: its simulation (None: linear mode, solved
    here) in agent coordinates, with the summary."""
    setup, leg, agents, F = plan.setup, plan.leg, plan.agents, plan.F
    target, duration = plan.target, plan.duration
    q0, v0, dt, q_ref = plan.q0, plan.v0, setup.control_period, plan.q_ref
    n = leg.nv
    start = plan.started
    activations: list[tuple[float, float]] = []
    stats: Summary = {}
    if sim is None:
        y0 = np.concatenate((agents.positions(q0), agents.T @ v0))
        try:
            res = linear_response(leg, F, setup.alpha, target, y0, duration, dt, agents, q_ref)
        except (np.linalg.LinAlgError, FloatingPointError) as exc:
            raise SimulationError(
                f"{leg.name}: the linear closed loop cannot be evaluated (alpha "
                f"{setup.alpha:g}, beta {setup.beta:g}): {exc}"
            ) from None
        t, x, xdot, tau = res.t, res.y[:, :n], res.y[:, n:], res.tau
        H, _ = consensus_matrices(F, setup.alpha)
        stats["closed_loop_minus_H"] = float(np.abs(res.H - H).max())
        stats["closed_loop_eigenvalues"] = [
            [float(z.real), float(z.imag)] for z in np.linalg.eigvals(res.H)
        ]
    else:
        ctl = plan.controller
        assert ctl is not None
        t = sim.t
        x = sim.q @ agents.T.T + agents.c
        xdot = sim.v @ agents.T.T
        tau = sim.tau
        activations = sim.activations
        stats = dict(sim.stats)
        stats["gain_updates"] = ctl.gain_updates
        stats["saturated_steps"] = ctl.saturations
    targets = [target(ti) for ti in t]
    delta = np.array([d for d, _ in targets])
    gamma = np.array([g for _, g in targets])
    wall = time.perf_counter() - start
    summary = consensus_summary(
        setup, leg, agents.names, t, x, delta, tau, activations, wall, stats
    )
    return ConsensusRun(setup, leg, agents, t, x, xdot, delta, gamma, tau, activations, summary)
