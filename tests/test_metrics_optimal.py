"""The optimal swing's numbers by their definitions (docs/metrics.md, issue 31): the effort
integrals recomputed from the knot torques and, by a second quadrature, from computed
torque's samples; the terminal and replay errors from the trajectories; the peaks; and the
summary's keys against the documented ones."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import simpson

pytest.importorskip("crocoddyl")

from swingleg_pin.cli import main  # noqa: E402
from swingleg_pin.optimal.setup import OptimalSetup  # noqa: E402
from swingleg_pin.optimal.swing import run_optimal_swing  # noqa: E402


@pytest.fixture(scope="module")
def swing():
    return run_optimal_swing(OptimalSetup(case="A", problem="effort"))


def test_efforts_peaks_and_errors_by_their_definitions(swing) -> None:
    s, sol, plan, rerun = swing.summary, swing.solution, swing.plan, swing.replay
    dt = plan.task.dt
    assert s["dt_s"] == pytest.approx(plan.task.duration / s["knots"], rel=1e-12)
    knots = sum(float(u @ u) for u in sol.us) * dt  # the knot-held torques, exactly
    assert s["effort"]["optimal"] == pytest.approx(knots, rel=1e-12)
    ct = plan.computed_torque
    power = np.sum(ct.tau**2, axis=1)
    trapezoid = float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(ct.t)))
    assert s["effort"]["computed_torque"] == pytest.approx(trapezoid, rel=1e-12)
    # a second quadrature of the same samples: they resolve the integral to 1 % (the stop's
    # engagement kinks the torque)
    assert s["effort"]["computed_torque"] == pytest.approx(simpson(power, x=ct.t), rel=1e-2)
    assert s["peak_torque"]["optimal"] == pytest.approx(np.abs(sol.us).max(), rel=1e-15)
    assert s["peak_torque"]["computed_torque"] == pytest.approx(np.abs(ct.tau).max(), rel=1e-15)
    per = s["peak_torque_per_coordinate"]["optimal"]
    assert list(per.values()) == pytest.approx(np.abs(sol.us).max(axis=0).tolist(), rel=1e-15)
    target = np.asarray(plan.task.x_target)
    assert s["terminal_error"] == pytest.approx(np.abs(sol.xs[-1] - target).max(), rel=1e-12)
    end = np.concatenate([rerun.q[-1], rerun.v[-1]])
    assert s["replay_terminal_error"] == pytest.approx(np.abs(end - target).max(), rel=1e-12)
    assert rerun.t[-1] == pytest.approx(plan.task.duration, abs=1e-9)
    assert s["start_state"] == pytest.approx(np.asarray(plan.task.x0).tolist())


def test_the_optimal_summary_holds_exactly_the_documented_keys(tmp_path: Path) -> None:
    from test_metrics import _check_keys

    out = tmp_path / "o"
    assert main(["optimal", "--case", "A", "--problem", "effort", "--no-figures",
                 "--out", str(out)]) == 0  # fmt: skip
    summary = json.loads((out / "summary.json").read_text())
    _check_keys(summary, "`swingleg optimal`")
    assert summary["success"] and summary["failure"] is None
