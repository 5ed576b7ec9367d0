"""Seed 001's experiments end to end: leader-follower consensus on a leg.

:func:`run_consensus` builds the graph, the target formation, the controller
and runs one scenario in one mode; :func:`reproduce_seed001` runs the paper's
set (Figs. 3-10 and 12) plus the comparisons asked beyond it.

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
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Literal

import numpy as np

from swingleg_pin.control.consensus import (
    AgentMap,
    ConsensusController,
    Mode,
    consensus_matrices,
    linear_response,
)
from swingleg_pin.control.graphs import make_graph
from swingleg_pin.errors import InvalidParameterError, ResourceLimitError, SimulationError
from swingleg_pin.leg import Leg
from swingleg_pin.limits import (
    CONTROL_PERIOD_RANGE_S,
    MAX_CONTROL_UPDATES,
    MAX_SAMPLES,
    STOP_FLEXION_RANGE_DEG,
)
from swingleg_pin.models.loader import load_leg
from swingleg_pin.reference.gait import gait_reference, normal_gait
from swingleg_pin.results import leg_spec, save_npz, write_json
from swingleg_pin.simulation.simulate import IntegratorOptions, output_samples, simulate
from swingleg_pin.tables import format_table
from swingleg_pin.validation import in_range, positive

Scenario = Literal["step", "sine", "gait"]

#: Seed 001's nonlinear "initial condition 1": (theta_A, theta_B, rates).
SEED001_OFFSET_START = (1.1 * math.pi, -0.05, -0.1, -0.05)


@dataclass(frozen=True)
class ConsensusSetup:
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
    """

    leg: str = "inverted"
    graph: str = "path"
    alpha: float = 0.3
    beta: float = 200.0
    scenario: Scenario = "step"
    mode: Mode = "relinearize"
    duration: float | None = None
    initial: Literal["rest", "offset"] = "rest"
    agents: Literal["absolute", "joint"] = "absolute"
    control_period: float = 1e-3
    torque_limit: float | None = None
    ankle: bool = False
    stop_deg: float = 3.0
    max_samples: int = MAX_SAMPLES
    max_rhs_evaluations: int | None = None

    def __post_init__(self) -> None:
        positive(self.alpha, "alpha")
        positive(self.beta, "beta")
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
    summary: dict[str, object]

    def save(self, out_dir: str | Path) -> dict[str, Path]:
        """Write ``result.npz`` and ``summary.json``."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        paths = {"result": out / "result.npz", "summary": out / "summary.json"}
        spec = leg_spec(self.setup.leg, _leg_options(self.setup), out)
        save_npz(
            paths["result"],
            kind=np.array("consensus"),
            leg=np.array(self.leg.name),
            leg_spec=np.array(json.dumps(spec)),
            q_des=np.array([self.agents.configuration(d) for d in self.delta]),
            stop_engaged=_engaged_samples(self.t, self.activations),
            names=np.array(self.leg.joints.names),
            agent_names=np.array(self.agents.names),
            t=self.t,
            x=self.x,
            xdot=self.xdot,
            delta=self.delta,
            gamma=self.gamma,
            tau=self.tau,
            q=np.array([self.agents.configuration(x) for x in self.x]),
            activations=np.array(self.activations, dtype=float).reshape(-1, 2),
        )
        doc = dict(self.summary)
        doc["setup"] = asdict(self.setup)
        write_json(paths["summary"], doc)
        return paths


def _engaged_samples(t: np.ndarray, activations: list[tuple[float, float]]) -> np.ndarray:
    on = np.zeros(t.size, dtype=bool)
    for a, b in activations:
        on |= (t >= a) & (t <= b)
    return on


def _leg_options(setup: ConsensusSetup) -> dict[str, object]:
    options: dict[str, object] = {}
    if setup.leg == "human" and setup.ankle:
        options["ankle_joint"] = True
    if setup.scenario == "gait" and setup.leg != "inverted":
        options["stop_angle"] = -math.radians(setup.stop_deg)
    return options


def _load(setup: ConsensusSetup) -> Leg:
    return load_leg(setup.leg, **_leg_options(setup))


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
    ref = gait_reference(leg, normal_gait())
    q_mean = ref.series.mean.copy()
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


def _step_metrics(t, x, delta, x0) -> dict[str, object]:
    out = {}
    for i in range(x.shape[1]):
        size = abs(delta[-1, i] - x0[i])
        band = max(0.02 * size, 1e-9)
        outside = np.flatnonzero(np.abs(x[:, i] - delta[-1, i]) > band)
        settle = (
            float(t[outside[-1] + 1])
            if outside.size and outside[-1] + 1 < t.size
            else (float("inf") if outside.size else 0.0)
        )
        over = float(np.max(np.sign(delta[-1, i] - x0[i]) * (x[:, i] - delta[-1, i]), initial=0.0))
        out[str(i)] = {
            "settling_time_2pct_s": settle,
            "steady_state_error": float(abs(x[-1, i] - delta[-1, i])),
            "overshoot": max(over, 0.0),
        }
    return out


def run_consensus(setup: ConsensusSetup | None = None, **kwargs: object) -> ConsensusRun:
    """Run one consensus experiment (keywords are :class:`ConsensusSetup` fields)."""
    setup = setup or ConsensusSetup(**kwargs)  # type: ignore[arg-type]
    start = time.perf_counter()
    leg = _load(setup)
    agents = AgentMap.absolute(leg) if setup.agents == "absolute" else AgentMap.joint(leg)
    graph = make_graph(setup.graph, agents.names)
    F = graph.grounded(setup.beta)
    n = leg.nv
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
    activations: list[tuple[float, float]] = []
    stats: dict[str, object] = {}
    if setup.mode == "linear":
        y0 = np.concatenate((agents.positions(q0), agents.T @ v0))
        res = linear_response(leg, F, setup.alpha, target, y0, duration, dt, agents, q_ref)
        t, x, xdot, tau = res.t, res.y[:, :n], res.y[:, n:], res.tau
        H, _ = consensus_matrices(F, setup.alpha)
        stats["closed_loop_minus_H"] = float(np.abs(res.H - H).max())
        stats["closed_loop_eigenvalues"] = [
            [float(z.real), float(z.imag)] for z in np.linalg.eigvals(res.H)
        ]
    else:
        ctl = ConsensusController(
            leg,
            F,
            setup.alpha,
            target,
            setup.mode,
            agents,
            q_ref=q_ref,
            torque_limit=setup.torque_limit,
        )
        sim = simulate(
            leg,
            ctl,
            duration,
            q0=q0,
            v0=v0,
            options=options,
            control_period=dt,
        )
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
    err = x - delta
    summary: dict[str, object] = {
        "leg": leg.name,
        "agents": list(agents.names),
        "graph": setup.graph,
        "alpha": setup.alpha,
        "beta": setup.beta,
        "scenario": setup.scenario,
        "mode": setup.mode,
        "duration_s": float(t[-1]),
        "max_error": [float(e) for e in np.abs(err).max(axis=0)],
        "rms_error": [float(e) for e in np.sqrt(np.mean(err**2, axis=0))],
        "max_error_after_1s": [float(e) for e in np.abs(err[t >= 1.0]).max(axis=0)]
        if t[-1] > 1.0
        else None,
        "peak_torque": [float(e) for e in np.abs(tau).max(axis=0)],
        "stop_activations_s": activations,
        "wall_time_s": time.perf_counter() - start,
        "solver": stats,
    }
    if setup.scenario == "step":
        summary["step"] = _step_metrics(t, x, delta, x[0])
    return ConsensusRun(setup, leg, agents, t, x, xdot, delta, gamma, tau, activations, summary)


def compare_with_computed_torque(
    case: str = "A", figure: Path | None = None, formats: tuple[str, ...] = ("png",)
) -> dict[str, object]:
    """The two papers joined: consensus (exact and relinearize) vs computed torque on gait.

    Same leg, reference, stop (3 deg) and stride; ``figure``: where to draw the
    knee (shank) angle error of each controller.
    """
    from swingleg_pin.plots import STYLE, _save, plt, shade_activations
    from swingleg_pin.tracking import run_tracking

    leg = "fixed" if case == "A" else "movable"
    rows: dict[str, object] = {}
    ct = run_tracking(case=case)
    res = ct.result
    th = res.q @ ct.plant.absolute_map.matrix.T + ct.plant.absolute_map.offset
    th_d = res.q_des @ ct.plant.absolute_map.matrix.T + ct.plant.absolute_map.offset
    rows["computed_torque"] = {
        "max_error": [float(e) for e in np.abs(th - th_d).max(axis=0)],
        "peak_torque": [float(e) for e in np.abs(res.tau).max(axis=0)],
        "stop_activations_s": res.activations,
    }
    curves = [("computed torque", res.t, th - th_d, res.activations)]
    for mode in ("exact", "relinearize"):
        try:
            run = run_consensus(leg=leg, scenario="gait", mode=mode, alpha=0.3, beta=200.0)
        except SimulationError as exc:  # reported, not hidden: see docs/consensus.md
            rows[f"consensus_{mode}"] = {"diverged": str(exc)}
            continue
        rows[f"consensus_{mode}"] = {
            "max_error": run.summary["max_error"],
            "peak_torque": run.summary["peak_torque"],
            "stop_activations_s": run.activations,
        }
        curves.append((f"consensus, {mode}", run.t, run.x - run.delta, run.activations))
    if figure is not None:
        knee = ct.plant.joints.knee
        with plt.rc_context(STYLE):
            fig, ax = plt.subplots()
            for label, t, err, _ in curves:
                ax.plot(t, np.rad2deg(err[:, knee]), label=label, lw=1.3)
            shade_activations(ax, curves[1][3] if len(curves) > 1 else res.activations)
            ax.set(
                xlabel="time (s)",
                ylabel="shank angle error (deg)",
                title=f"case {case}: computed torque vs consensus (alpha 0.3, beta 200)",
            )
            ax.legend(fontsize=8)
            rows["figure"] = [str(f) for f in _save(fig, figure, formats)]
    return rows


def _run_or_none(setup: ConsensusSetup) -> ConsensusRun | str:
    """The run, or the divergence message (saturation can destabilize)."""
    try:
        return run_consensus(setup)
    except SimulationError as exc:
        return str(exc)


def reproduce_seed001(
    out_dir: str | Path, formats: tuple[str, ...] = ("png",)
) -> dict[str, object]:
    """All of seed 001's runs (and the comparisons beyond it): figures plus summary."""
    from swingleg_pin.plots_consensus import seed001_figures

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    doc: dict[str, object] = {}
    base = ConsensusSetup()
    linear_sets = [(a, b) for a in (0.3, 1.0) for b in (20.0, 200.0)]
    runs: dict[str, object] = {}
    for scen in ("step", "sine"):
        runs[f"linear_{scen}"] = [
            run_consensus(replace(base, scenario=scen, mode="linear", alpha=a, beta=b))
            for a, b in linear_sets
        ]
    runs["nonlinear_step"] = [
        run_consensus(replace(base, scenario="step", initial=ic)) for ic in ("offset", "rest")
    ]
    runs["nonlinear_sine"] = [run_consensus(replace(base, scenario="sine"))]
    runs["exact_vs_relinearize"] = [
        run_consensus(replace(base, scenario=s, mode=m, initial=ic))
        for s, ic in (("step", "offset"), ("sine", "rest"))
        for m in ("relinearize", "exact")
    ]
    runs["graphs"] = [
        run_consensus(replace(base, scenario="step", graph=g, initial="offset"))
        for g in ("path", "complete")
    ]
    runs["saturation"] = [
        _run_or_none(replace(base, scenario="step", initial="offset", torque_limit=lim))
        for lim in (None, 60.0, 15.0, 8.0)
    ]
    runs["three_joints"] = [
        run_consensus(replace(base, leg="human", ankle=True, scenario=s, graph=g))
        for s in ("step", "sine")
        for g in ("path", "complete")
    ]
    saturation = runs["saturation"]
    doc["saturation"] = [
        r.summary if isinstance(r, ConsensusRun) else {"torque_limit": lim, "diverged": r}
        for r, lim in zip(saturation, (None, 60.0, 15.0, 8.0), strict=True)
    ]
    runs["saturation"] = [r for r in saturation if isinstance(r, ConsensusRun)]
    for key, group in runs.items():
        if key != "saturation":
            doc[key] = [r.summary for r in group]  # type: ignore[union-attr]
    for case in ("A", "B"):
        doc[f"gait_comparison_case_{case}"] = compare_with_computed_torque(
            case, out / f"gait_comparison_{case}", formats
        )
    doc["figures"] = [str(p) for p in seed001_figures(runs, out, formats)]  # type: ignore[arg-type]
    write_json(out / "seed001_summary.json", doc)
    return doc


def consensus_table(summaries: list[dict[str, object]]) -> str:
    """Plain-text metrics of consensus runs, one row per agent."""
    rows = [
        (
            "run",
            "agent",
            "max err",
            "RMS err",
            "err after 1 s",
            "settle 2 % (s)",
            "ss err",
            "peak torque",
        )
    ]
    for s in summaries:
        label = (
            f"{s['leg']} {s['scenario']} {s['mode']} {s['graph']} a={s['alpha']:g} b={s['beta']:g}"
        )
        after = s.get("max_error_after_1s") or [float("nan")] * len(s["agents"])  # type: ignore[arg-type]
        for i, name in enumerate(s["agents"]):  # type: ignore[arg-type]
            step = (s.get("step") or {}).get(str(i), {})  # type: ignore[union-attr]
            rows.append(
                (
                    label if i == 0 else "",
                    str(name),
                    f"{s['max_error'][i]:.3e}",  # type: ignore[index]
                    f"{s['rms_error'][i]:.3e}",  # type: ignore[index]
                    f"{after[i]:.3e}",
                    f"{step['settling_time_2pct_s']:.3f}" if step else "-",
                    f"{step['steady_state_error']:.2e}" if step else "-",
                    f"{s['peak_torque'][i]:.3g}",  # type: ignore[index]
                )
            )
    return format_table(rows)
