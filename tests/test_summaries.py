"""What the summaries and results claim, checked against independent computations.

The metrics of a saved run are recomputed from its own arrays; the per-sample
outputs are checked against the force layers' own state; the integrator is run
where rtol and atol matter separately; every evaluation path of a reference is
checked against every other.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import swingleg_pin as sl
from swingleg_pin.experiments.tracking import run_tracking, save_tracking_run
from swingleg_pin.reference.gait import gait_reference, load_gait, normal_gait
from swingleg_pin.simulation import IntegratorOptions, simulate
from swingleg_pin.simulation.integrator import IntegrationStats, integrate


@pytest.fixture(scope="module", params=["A", "B"])
def saved(request, tmp_path_factory):
    """A saved run (Case A or B, not compensated so that the stop really pushes)."""
    run = run_tracking(case=request.param, impact_compensation=False, strides=1.5)
    out = tmp_path_factory.mktemp(f"run{request.param}")
    save_tracking_run(run, out)
    with np.load(out / "result.npz") as data:
        arrays = {k: data[k] for k in data.files}
    return run, json.loads((out / "summary.json").read_text()), arrays


def test_coordinate_metrics_equal_their_definitions(saved):
    run, summary, a = saved
    for i, name in enumerate(a["names"]):
        c = summary["coordinates"][str(name)]
        e = a["q"][:, i] - a["q_des"][:, i]
        ev = a["v"][:, i] - a["v_des"][:, i]
        span, vspan = np.ptp(a["q_des"][:, i]), np.ptp(a["v_des"][:, i])
        assert c["max_error"] == pytest.approx(np.abs(e).max(), rel=1e-12)
        assert c["rms_error"] == pytest.approx(np.sqrt(np.mean(e**2)), rel=1e-12)
        assert c["range"] == pytest.approx(span, rel=1e-12)
        if span > 1e-9:  # a % of the desired position's range (not the velocity's, not of |q|)
            assert c["max_error_percent_of_range"] == pytest.approx(
                100 * np.abs(e).max() / span, rel=1e-12
            )
        assert c["max_velocity_error"] == pytest.approx(np.abs(ev).max(), rel=1e-12)
        assert c["rms_velocity_error"] == pytest.approx(np.sqrt(np.mean(ev**2)), rel=1e-12)
        assert c["max_velocity_error_percent_of_range"] == pytest.approx(
            100 * np.abs(ev).max() / vspan, rel=1e-12
        )
        assert c["peak_torque"] == pytest.approx(np.abs(a["tau"][:, i]).max(), rel=1e-12)
        assert c["peak_layer_torque"] == pytest.approx(
            np.abs(a["tau_layers"][:, i]).max(), rel=1e-12
        )
        assert c["unit"] == ("m" if str(name).startswith("hip_") else "rad")


def test_run_metrics_equal_their_definitions(saved):
    run, summary, a = saved
    stop = summary["stop"]
    assert summary["duration_s"] == pytest.approx(a["t"][-1])
    np.testing.assert_allclose(np.array(stop["activations_s"]), a["activations"], rtol=1e-15)
    assert stop["engaged_time_s"] == pytest.approx(np.sum(np.diff(a["activations"], axis=1)))
    assert stop["peak_stop_torque"] == pytest.approx(a["stop_torque"].max())
    assert summary["stride_s"] * summary["strides"] == pytest.approx(a["t"][-1], abs=1e-12)
    assert summary["solver"]["rhs_evaluations"] == run.result.stats["rhs_evaluations"]
    assert stop["stiffness"] == run.plant.stop.params.stiffness


def test_per_sample_outputs_follow_the_layers_own_state(saved):
    run, _, a = saved
    leg = run.plant
    stop = leg.stop
    for n in range(0, a["t"].size, 7):
        q, v = a["q"][n], a["v"][n]
        assert a["stop_engaged"][n] == stop.engaged(q, v)
        assert a["stop_torque"][n] == pytest.approx(stop.stop_torque(q, v), abs=1e-12)
        np.testing.assert_allclose(a["tau_layers"][n], leg.layer_torque(q, v), atol=1e-12)
        delta, _ = stop.penetration(q, v)
        assert a["penetration"][n] == pytest.approx(delta, abs=1e-15)


def test_the_engaged_flag_honours_the_no_adhesion_release():
    # a shank swung onto the stop with damping: it releases (k delta + c delta_dot = 0)
    # while still past the stop (delta > 0); those samples are not engaged
    leg = sl.load_leg("fixed", c=6.0, r=1e8)
    result = simulate(leg, None, 0.6, q0=np.array([0.0, -0.6]), v0=np.array([0.0, 0.0]))
    stop = leg.stop
    delta = result.penetration
    lin = stop.params.stiffness * delta + stop.params.damping * stop.direction * result.v[:, 1]
    released = (delta > 0) & (lin <= 0)
    assert released.sum() > 3  # the situation occurs on this grid
    assert not result.stop_engaged[released].any()
    assert result.stop_engaged[(delta > 0) & (lin > 0)].all()
    np.testing.assert_array_equal(result.stop_engaged, stop.engaged_mask(result.q, result.v))


def _decay(rtol: float, atol: float) -> tuple[float, int]:
    """Relative error and steps of y' = -y from y(0) = 1e-6 over 5 s."""
    stats = IntegrationStats()
    t = np.linspace(0.0, 5.0, 51)
    out = np.empty((51, 1))
    integrate(
        lambda _, y: -y, 0.0, np.array([1e-6]), 5.0, t, out, rtol=rtol, atol=atol, stats=stats
    )
    exact = 1e-6 * np.exp(-t)
    return float(np.max(np.abs(out[:, 0] - exact) / exact)), stats.accepted_steps


def test_rtol_and_atol_play_their_own_roles():
    # |y| ~ 1e-6: a relative tolerance must keep the relative error, an absolute one of
    # 1e-8 lets it go to percents (a swap of the two in the error norm fails both)
    rel_err, steps = _decay(rtol=1e-8, atol=1e-20)
    assert rel_err < 1e-7 and steps > 30
    rel_err, steps = _decay(rtol=1e-20, atol=1e-8)
    assert rel_err > 1e-3 and steps < 15


@pytest.mark.parametrize("case", ["A", "B"])
def test_every_reference_evaluation_path_agrees(case, tmp_path):
    leg = sl.load_leg("fixed" if case == "A" else "movable")
    t = np.linspace(0.0, 2.3, 37)
    refs = [gait_reference(leg, normal_gait(), 1.1, 2.0, 1.3)]
    trial = tmp_path / "w.csv"
    tt = np.arange(0.0, 3.0, 0.01)
    trial.write_text(
        "time,hip_flexion_r_deg,knee_angle_r_deg\n"
        + "".join(f"{a},{20 * np.sin(6 * a)},{-30 + 25 * np.cos(6 * a)}\n" for a in tt)
    )
    refs.append(gait_reference(leg, load_gait(trial, follow="trial"), speed=1.3))
    for ref in refs:
        q, v, acc = ref.sample(t)
        for k, tk in enumerate(t):
            qk, vk, ak = ref.evaluate(float(tk))
            np.testing.assert_allclose(qk, q[k], atol=1e-12)
            np.testing.assert_allclose(vk, v[k], atol=1e-10)
            np.testing.assert_allclose(ak, acc[k], atol=1e-8)
            for i in range(leg.nv):  # one coordinate alone, as the stop's event reads it
                ci, vi, _ = ref.coordinate(i).evaluate(float(tk))
                assert ci[0] == pytest.approx(qk[i], abs=1e-12)
                assert vi[0] == pytest.approx(vk[i], abs=1e-10)
        if case == "B":  # the hip origin's drift is in every path
            assert v[:, leg.joints.hip_x].mean() == pytest.approx(1.3, abs=0.05)


def test_the_integrator_default_is_the_trackings():
    assert run_tracking(strides=0.1).setup.integrator == IntegratorOptions()
