"""Seed 001's comparison of consensus with computed torque on normal gait (issue 31's older
item): the errors it reports are the thigh's and shank's *absolute* angle errors, recomputed
here from Pinocchio's frames of the runs' own trajectories."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from swingleg_pin.experiments.consensus import run_consensus
from swingleg_pin.experiments.seed001 import gait_comparison
from swingleg_pin.experiments.tracking import run_tracking


def _absolute_angles(leg, q: np.ndarray) -> np.ndarray:
    """The thigh's and shank's angles from the downward vertical (distal end forward
    positive) of configurations ``q`` (m, nv), from the frames' positions, (m, 2)."""
    model, data = leg.model, leg.model.createData()
    hip = model.getJointId(leg.joints.names[leg.joints.hip])
    knee = model.getJointId(leg.joints.names[leg.joints.knee])
    foot = model.getFrameId("foot")
    out = np.zeros((q.shape[0], 2))
    for i, qi in enumerate(q):
        pin.framesForwardKinematics(model, data, qi)
        a, b, c = data.oMi[hip].translation, data.oMi[knee].translation, data.oMf[foot].translation
        out[i] = [math.atan2(b[0] - a[0], a[2] - b[2]), math.atan2(c[0] - b[0], b[2] - c[2])]
    return out


def test_the_comparison_reports_absolute_angle_errors() -> None:
    """Case A: computed torque's and each consensus mode's max |error| per link equal the
    frames' absolute angles of the run minus its targets' (1e-9 rad); under consensus the
    shank's differs from the knee joint's error (so joint angles would be caught; computed
    torque tracks the gait from its own start to 1e-15)."""
    rows, curves, shading, knee = gait_comparison()  # Case A by default: the fixed leg
    ct = run_tracking(case="A")
    res, leg = ct.result, ct.plant
    assert knee == leg.joints.knee == 1
    error = _absolute_angles(leg, res.q) - _absolute_angles(leg, res.q_des)
    row = rows["computed_torque"]
    assert set(row) == {"max_error", "peak_torque", "stop_activations_s"}
    np.testing.assert_allclose(row["max_error"], np.abs(error).max(axis=0), atol=1e-9)
    assert row["peak_torque"] == list(np.abs(res.tau).max(axis=0))  # per joint, over time
    assert row["stop_activations_s"] == res.activations
    label, t, curve = curves[0]
    np.testing.assert_array_equal(t, res.t)
    np.testing.assert_allclose(curve, error, atol=1e-9)
    assert set(rows) == {"computed_torque", "consensus_exact", "consensus_relinearize"}
    checked = 0
    first = None
    for mode in ("exact", "relinearize"):
        row = rows[f"consensus_{mode}"]
        if "diverged" in row:
            continue
        run = run_consensus(leg="fixed", scenario="gait", mode=mode, alpha=0.3, beta=200.0)
        q = np.array([run.agents.configuration(x) for x in run.x])
        q_des = np.array([run.agents.configuration(d) for d in run.delta])
        err = _absolute_angles(run.leg, q) - _absolute_angles(run.leg, q_des)
        assert row["max_error"] == pytest.approx(list(np.abs(err).max(axis=0)), abs=1e-9)
        assert set(row) == {"max_error", "peak_torque", "stop_activations_s"}
        assert row["peak_torque"] == pytest.approx(list(np.abs(run.tau).max(axis=0)), rel=1e-12)
        assert row["stop_activations_s"] == run.activations
        first = run.activations if first is None else first
        label, t, curve = next(c for c in curves if c[0] == f"consensus, {mode}")
        np.testing.assert_array_equal(t, run.t)
        np.testing.assert_allclose(curve, run.x - run.delta, atol=1e-12)
        joint = np.abs(q - q_des).max(axis=0)  # the knee joint's error is another number
        assert abs(joint[knee] - np.abs(err[:, 1]).max()) > 1e-3
        checked += 1
    assert checked >= 1
    assert [c[0] for c in curves][0] == "computed torque" and len(curves) == checked + 1
    assert shading == first  # the first consensus run's stop activations are shaded


@pytest.mark.slow
def test_seed001s_figure_runs_are_the_figures_conditions() -> None:
    """``seed001_runs`` runs what each of seed 001's figures shows (the groups the report
    draws): the linear closed loop at alpha 0.3 and 1 with beta 20 and 200 on step and sine;
    the nonlinear plant from an offset and from rest; relinearized against exact, the two
    graphs, the torque limits, the human leg's three joints; every other setting the default,
    on the inverted double pendulum. A saturated run that diverges is its message."""
    from swingleg_pin.experiments.consensus import ConsensusSetup
    from swingleg_pin.experiments.seed001 import SATURATION_LIMITS, seed001_runs

    runs = seed001_runs()
    base = ConsensusSetup()

    def setups(group: str) -> list[tuple]:
        return [(r.setup.scenario, r.setup.mode, r.setup.alpha, r.setup.beta, r.setup.initial,
                 r.setup.graph, r.setup.torque_limit, r.setup.leg, r.setup.ankle)
                for r in runs[group]]  # fmt: skip

    d = (base.alpha, base.beta, "rest", "path", None, "inverted", False)
    assert list(runs) == [
        "linear_step",
        "linear_sine",
        "nonlinear_step",
        "nonlinear_sine",
        "exact_vs_relinearize",
        "graphs",
        "saturation",
        "three_joints",
    ]
    for scen in ("step", "sine"):
        assert setups(f"linear_{scen}") == [
            (scen, "linear", a, b, *d[2:]) for a in (0.3, 1.0) for b in (20.0, 200.0)
        ]
    assert setups("nonlinear_step") == [("step", base.mode, *d[:2], ic, *d[3:])
                                        for ic in ("offset", "rest")]  # fmt: skip
    assert setups("nonlinear_sine") == [("sine", base.mode, *d)]
    assert setups("exact_vs_relinearize") == [
        (s, m, *d[:2], ic, *d[3:]) for s, ic in (("step", "offset"), ("sine", "rest"))
        for m in ("relinearize", "exact")]  # fmt: skip
    assert setups("graphs") == [("step", base.mode, *d[:2], "offset", g, *d[4:])
                                for g in ("path", "complete")]  # fmt: skip
    saturation = runs["saturation"]
    assert len(saturation) == len(SATURATION_LIMITS) == 4
    for limit, run in zip(SATURATION_LIMITS, saturation, strict=True):
        if isinstance(run, str):
            assert run and limit is not None  # a message, of a limited run
            continue
        assert (run.setup.scenario, run.setup.initial, run.setup.torque_limit) == (
            "step", "offset", limit)  # fmt: skip
    human = [(s, base.mode, *d[:3], g, None, "human", True)
             for s in ("step", "sine") for g in ("path", "complete")]  # fmt: skip
    assert setups("three_joints") == human
    assert all(r.x.shape[1] == 3 for r in runs["three_joints"])


def test_case_b_compares_on_the_movable_leg() -> None:
    """Case B: the movable-hip leg (4 coordinates: the hip's travel, then the thigh's and
    shank's absolute angles from the frames, 1e-9); a consensus mode that diverges is
    reported by the simulation's own message; the first consensus run that ran is shaded."""
    from swingleg_pin.errors import SimulationError

    rows, curves, shading, knee = gait_comparison("B")
    ct = run_tracking(case="B")
    res, leg = ct.result, ct.plant
    assert leg.nv == 4 and knee == leg.joints.knee == 3
    j = leg.joints
    error = np.zeros((res.q.shape[0], 4))
    error[:, [j.hip_x, j.hip_z]] = (res.q - res.q_des)[:, [j.hip_x, j.hip_z]]
    error[:, 2:] = _absolute_angles(leg, res.q) - _absolute_angles(leg, res.q_des)
    np.testing.assert_allclose(rows["computed_torque"]["max_error"], np.abs(error).max(axis=0),
                               atol=1e-9)  # fmt: skip
    first = None
    for mode in ("exact", "relinearize"):
        row = rows[f"consensus_{mode}"]
        try:
            run = run_consensus(leg="movable", scenario="gait", mode=mode, alpha=0.3, beta=200.0)
        except SimulationError as exc:
            assert row == {"diverged": str(exc)}
            continue
        assert row["peak_torque"] == pytest.approx(list(np.abs(run.tau).max(axis=0)), rel=1e-12)
        assert row["stop_activations_s"] == run.activations
        first = run.activations if first is None else first
    assert first is not None and shading == first


def test_a_run_that_diverges_is_its_message() -> None:
    """``_run_or_message``: a run, or the SimulationError's own message (a saturated or
    unstable run of the figures is reported, not hidden)."""
    from swingleg_pin.errors import SimulationError
    from swingleg_pin.experiments.consensus import ConsensusSetup
    from swingleg_pin.experiments.seed001 import _run_or_message

    setup = ConsensusSetup(leg="movable", scenario="gait", mode="relinearize", alpha=0.3,
                           beta=200.0)  # fmt: skip
    with pytest.raises(SimulationError) as err:
        run_consensus(setup)
    assert _run_or_message(setup) == str(err.value) and "diverged" in str(err.value)
