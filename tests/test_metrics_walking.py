"""The walk summary's numbers by their definitions (docs/metrics.md, issue 31): the step
length from the feet's positions at heel strike (Pinocchio's frames), the speed from the
hip's travel, the period from the event times of a walk, each fall and the impact that needs
a pull from a state built to produce it, and the summary's keys against the documented ones."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp

from swingleg_pin.cli import main
from swingleg_pin.walking.cycles import find_cycles
from swingleg_pin.walking.models import WalkerParameters
from swingleg_pin.walking.step import build_models
from swingleg_pin.walking.walker import section_state

SLOPE = math.radians(3.0)


@pytest.fixture(scope="module")
def compass():
    walker = build_models(WalkerParameters(kind="compass"), SLOPE)
    return walker, find_cycles(walker)[0]


def _feet(walker, x: np.ndarray) -> np.ndarray:
    """Both feet's (x, z) in the slope frame at the floating model's state of ``x``."""
    model, data = walker.floating, walker.floating.createData()
    q, _ = walker.heel_strike.floating_state(x)
    pin.framesForwardKinematics(model, data, q)
    return np.array([data.oMf[f].translation[[0, 2]] for f in walker.heel_strike.feet])


def test_step_length_speed_and_period_by_their_definitions(compass) -> None:
    walker, cycle = compass
    row = cycle.as_dict(walker)
    result = walker.step(section_state(walker, cycle.z))
    feet = _feet(walker, result.x_minus)
    np.testing.assert_allclose(feet[:, 1], 0.0, atol=1e-9)  # both on the slope
    assert row["step_length_m"] == pytest.approx(abs(feet[1, 0] - feet[0, 0]), rel=1e-9)
    # the hip's travel over the step, in the stance foot's frame (Pinocchio's joint placement)
    model, data = walker.stance, walker.stance.createData()
    hip = model.getJointId("hip")

    def hip_x(x: np.ndarray) -> float:
        pin.forwardKinematics(model, data, x[:2])
        return float(data.oMi[hip].translation[0])

    travel = hip_x(result.x_minus) - hip_x(section_state(walker, cycle.z))
    assert row["speed_m_s"] == pytest.approx(travel / result.time, rel=1e-9)
    # the period from the event times of a walk: the heel strikes come a period apart
    x, times = section_state(walker, cycle.z), [0.0]
    for _ in range(4):
        r = walker.step(x)
        times.append(times[-1] + r.time)
        x = r.impact.x_plus
    np.testing.assert_allclose(np.diff(times), row["step_period_s"], rtol=1e-8)


def test_each_fall_from_a_state_built_to_produce_it(compass) -> None:
    walker, cycle = compass
    z = cycle.z
    slow = walker.step(section_state(walker, np.array([z[0], 0.2 * z[1], z[2]])))
    assert slow.outcome == "fell_backward"
    assert slow.x_minus[0] < 0 and abs(slow.x_minus[2]) < 1e-9  # it stopped before the normal
    fast = walker.step(section_state(walker, np.array([z[0], 8.0, -1.0])))
    assert fast.outcome == "hip_below_ground" and abs(math.cos(fast.x_minus[0])) < 1e-9
    short = walker.step(section_state(walker, z), max_time=0.05)
    assert short.outcome == "no_heel_strike" and short.time == pytest.approx(0.05)


def test_an_impact_that_needs_a_pull_is_not_a_step(compass) -> None:
    """A heel strike whose impulse would leave the trailing foot moving into the slope: found
    on the surface, the stance phase integrated back from it, then stepped forward to it."""
    walker, cycle = compass
    rng = np.random.default_rng(0)
    for _ in range(2000):
        t1 = rng.uniform(0.1, 0.4)
        x_minus = np.array([t1, -2 * t1, rng.uniform(-3, 3), rng.uniform(-6, 6)])
        hit = walker.heel_strike(x_minus)
        h_rate = x_minus[3] + 2 * x_minus[2]  # the heel-strike surface crossed upward
        if hit.trailing_normal_velocity < -1e-3 and h_rate > 0.5:
            break
    else:
        pytest.fail("no impact that needs a pull found")
    data = walker.stance.createData()

    def rhs(t, y):
        return np.concatenate([y[2:], pin.aba(walker.stance, data, y[:2], y[2:], np.zeros(2))])

    back = solve_ivp(rhs, (0.0, -0.02), x_minus, rtol=1e-12, atol=1e-13)
    x0 = back.y[:, -1]
    result = walker.step(x0, max_time=0.1)
    assert result.outcome == "impact_needs_pull" and result.time == pytest.approx(0.02, abs=1e-6)
    assert result.impact is not None and result.impact.trailing_normal_velocity < 0


def test_the_walk_summary_holds_exactly_the_documented_keys(tmp_path: Path) -> None:
    from test_metrics import _check_keys

    out = tmp_path / "w"
    assert main(["walk", "--model", "compass", "--slope-deg", "3.8", "--continue-to-deg", "4.6",
                 "--points", "5", "--steps", "5", "--perturb", "0.01", "--basin", "--grid", "5",
                 "--max-steps", "5", "--largest-push", "--replay-steps", "1",
                 "--out", str(out)]) == 0  # fmt: skip
    summary = json.loads((out / "summary.json").read_text())
    # the sections only a powered walker writes, from Kuo's walker continued in its push-off
    kuo = tmp_path / "kuo"
    assert main(["walk", "--model", "simplest", "--slope-deg", "0", "--push-off", "0.1",
                 "--continue-gain", "push_off", "--gain-to", "0.16", "--points", "4",
                 "--no-figures", "--out", str(kuo)]) == 0  # fmt: skip
    powered = json.loads((kuo / "summary.json").read_text())
    assert powered["gain_continuation"]["stability_boundary"] is not None
    _check_keys(summary | {"gain_continuation": powered["gain_continuation"]}, "`swingleg walk`")
