"""Seed 001's set of runs (Figs. 3-10 and 12) and the comparison with computed torque: data only.

:func:`seed001_runs` runs the paper's scenarios (linear and nonlinear, step and
sine, both graphs, torque saturation, three joints); :func:`gait_comparison`
joins the two papers: consensus (exact and relinearize) against computed
torque on the same gait, leg, stop and stride. Writing and drawing are
:mod:`swingleg_pin.reports.seed001`'s.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from swingleg_pin.errors import SimulationError
from swingleg_pin.experiments.consensus import (
    ConsensusRun,
    ConsensusSetup,
    Initial,
    Scenario,
    run_consensus,
)
from swingleg_pin.experiments.tracking import run_tracking
from swingleg_pin.results import Summary

#: Torque limits of the saturation runs (N m; None = no limit).
SATURATION_LIMITS = (None, 60.0, 15.0, 8.0)

#: ``(label, time (m,), error (m, n) in rad)`` of one controller on gait.
Curve = tuple[str, np.ndarray, np.ndarray]


def _run_or_message(setup: ConsensusSetup) -> ConsensusRun | str:
    """The run, or the divergence message (saturation can destabilize)."""
    try:
        return run_consensus(setup)
    except SimulationError as exc:
        return str(exc)


def seed001_runs() -> dict[str, list[ConsensusRun | str]]:
    """Every run of seed 001's figures, by group (a saturated run may be its error message)."""
    base = ConsensusSetup()
    linear_sets = [(a, b) for a in (0.3, 1.0) for b in (20.0, 200.0)]
    runs: dict[str, list[ConsensusRun | str]] = {}
    for scen in ("step", "sine"):
        runs[f"linear_{scen}"] = [
            run_consensus(replace(base, scenario=scen, mode="linear", alpha=a, beta=b))
            for a, b in linear_sets
        ]
    starts: tuple[Initial, ...] = ("offset", "rest")
    runs["nonlinear_step"] = [
        run_consensus(replace(base, scenario="step", initial=ic)) for ic in starts
    ]
    runs["nonlinear_sine"] = [run_consensus(replace(base, scenario="sine"))]
    pairs: tuple[tuple[Scenario, Initial], ...] = (("step", "offset"), ("sine", "rest"))
    runs["exact_vs_relinearize"] = [
        run_consensus(replace(base, scenario=s, mode=m, initial=ic))
        for s, ic in pairs
        for m in ("relinearize", "exact")
    ]
    runs["graphs"] = [
        run_consensus(replace(base, scenario="step", graph=g, initial="offset"))
        for g in ("path", "complete")
    ]
    runs["saturation"] = [
        _run_or_message(replace(base, scenario="step", initial="offset", torque_limit=lim))
        for lim in SATURATION_LIMITS
    ]
    runs["three_joints"] = [
        run_consensus(replace(base, leg="human", ankle=True, scenario=s, graph=g))
        for s in ("step", "sine")
        for g in ("path", "complete")
    ]
    return runs


def gait_comparison(
    case: str = "A",
) -> tuple[Summary, list[Curve], list[tuple[float, float]], int]:
    """Consensus (exact, relinearize) against computed torque on normal gait.

    Returns the metrics by controller (a diverged one as its message), the
    absolute-angle error curves, the stop activations to shade (the first
    consensus run's, else computed torque's) and the knee's coordinate index.
    """
    leg = "fixed" if case == "A" else "movable"
    rows: Summary = {}
    ct = run_tracking(case=case)
    res = ct.result
    amap = ct.plant.absolute_map
    error = amap.to_absolute(res.q) - amap.to_absolute(res.q_des)
    rows["computed_torque"] = {
        "max_error": [float(e) for e in np.abs(error).max(axis=0)],
        "peak_torque": [float(e) for e in np.abs(res.tau).max(axis=0)],
        "stop_activations_s": res.activations,
    }
    curves: list[Curve] = [("computed torque", res.t, error)]
    shading = res.activations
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
        if len(curves) == 1:
            shading = run.activations
        curves.append((f"consensus, {mode}", run.t, run.x - run.delta))
    knee = ct.plant.joints.knee
    assert knee is not None  # the fixed leg has a knee
    return rows, curves, shading, knee
