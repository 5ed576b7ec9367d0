"""Computed-torque control, the event-driven simulator and seed 000's tracking runs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import swingleg_pin as sl
from swingleg_pin.control import ComputedTorque, TrackingGains, perturbed_leg
from swingleg_pin.errors import InvalidParameterError, SimulationError
from swingleg_pin.experiments.tracking import TrackingSetup, run_tracking
from swingleg_pin.reference import gait_reference
from swingleg_pin.simulation import IntegratorOptions, simulate
from swingleg_pin.simulation.integrator import _root, integrate

STOP_DEG = 3.0


def stop_leg(name="fixed", **kw):
    return sl.load_leg(name, stop_angle=-math.radians(STOP_DEG), **kw)


# ---------------------------------------------------------------- controller
@pytest.mark.parametrize("name", ["fixed", "movable", "human"])
def test_control_law_equals_the_hand_formula(name, rng):
    leg = stop_leg(name)
    ref = gait_reference(leg)
    gains = TrackingGains(rng.uniform(10, 900, leg.nv), rng.uniform(1, 60, leg.nv))
    ctl = ComputedTorque(leg, ref, gains)
    for t in rng.uniform(0, 1.1, 25):
        qd, vd, ad = ref.evaluate(t)
        q = qd + rng.normal(scale=0.05, size=leg.nv)
        v = vd + rng.normal(scale=0.5, size=leg.nv)
        # put the knee past the stop half of the time
        if rng.random() < 0.5:
            q[leg.stop.index] = leg.stop.stop_position + 0.01 * leg.stop.direction
        a_cmd = ad - gains.kd * (v - vd) - gains.kp * (q - qd)
        by_hand = (
            leg.mass_matrix(q) @ a_cmd
            + leg.coriolis_matrix(q, v) @ v
            + leg.gravity(q)
            - leg.layer_torque(q, v)
        )
        np.testing.assert_allclose(ctl(t, q, v), by_hand, atol=1e-10)
        no_comp = ComputedTorque(leg, ref, gains, compensate_impact=False)
        np.testing.assert_allclose(
            ctl(t, q, v) - no_comp(t, q, v), -leg.stop.torque(q, v), atol=1e-12
        )


def test_perturbed_leg_equals_the_regenerated_leg():
    f = 0.2
    leg = sl.load_leg("fixed")
    off = perturbed_leg(leg, f)
    regen = sl.load_leg(
        "fixed", m1=0.1 * (1 + f), m2=0.1 * (1 + f), l1=0.55 * (1 + f), l2=0.55 * (1 + f)
    )
    for q in ([0.3, -0.2], [-0.5, -1.0]):
        np.testing.assert_allclose(off.mass_matrix(q), regen.mass_matrix(q), atol=1e-14)
        np.testing.assert_allclose(off.gravity(q), regen.gravity(q), atol=1e-13)
    assert off.stop.params == leg.stop.params
    # the original is untouched
    np.testing.assert_allclose(
        leg.mass_matrix([0.3, -0.2]), sl.load_leg("fixed").mass_matrix([0.3, -0.2])
    )


def test_torque_limits_clip_and_are_counted():
    leg = stop_leg()
    ref = gait_reference(leg)
    ctl = ComputedTorque(leg, ref, TrackingGains.from_frequency(2), torque_limit=0.05)
    qd, vd, _ = ref.evaluate(0.3)
    tau = ctl(0.3, qd + 0.2, vd)
    assert np.all(np.abs(tau) <= 0.05) and ctl.saturations == 1


def test_bad_gains_and_limits_are_refused():
    leg = stop_leg()
    ref = gait_reference(leg)
    with pytest.raises(InvalidParameterError, match="natural frequency"):
        TrackingGains.from_frequency(2, -1.0)
    with pytest.raises(InvalidParameterError, match=r"kp\[1\]"):
        TrackingGains([1.0, float("nan")], [1.0, 1.0])
    with pytest.raises(InvalidParameterError, match="3 entries"):
        ComputedTorque(leg, ref, TrackingGains.from_frequency(3))
    with pytest.raises(InvalidParameterError, match="torque limit of 'hip'"):
        ComputedTorque(leg, ref, TrackingGains.from_frequency(2), torque_limit=[0.0, 1.0])
    with pytest.raises(InvalidParameterError, match="mismatch"):
        perturbed_leg(leg, -1.5)


# ---------------------------------------------------------------- integrator
def test_integrator_matches_an_analytic_solution():
    t_out = np.linspace(0, 2, 41)
    out = np.empty((41, 2))
    w = 3.0
    res = integrate(
        lambda t, y: np.array([y[1], -w * w * y[0]]),
        0.0, np.array([1.0, 0.0]), 2.0, t_out, out, rtol=1e-11, atol=1e-13,
    )  # fmt: skip
    assert not res.event and res.filled == 41
    np.testing.assert_allclose(out[:, 0], np.cos(w * t_out), atol=1e-9)
    np.testing.assert_allclose(out[:, 1], -w * np.sin(w * t_out), atol=1e-8)


def test_integrator_lands_on_events():
    g = 9.81
    t_out = np.linspace(0, 1, 101)
    out = np.empty((101, 2))
    res = integrate(
        lambda t, y: np.array([y[1], -g]),
        0.0, np.array([1.0, 0.0]), 1.0, t_out, out, rtol=1e-10, atol=1e-12,
        event=lambda t, y: y[:, 0], event_direction=-1.0,
    )  # fmt: skip
    t_hit = math.sqrt(2 / g)
    assert res.event and res.t == pytest.approx(t_hit, abs=1e-12)
    assert res.y[0] == pytest.approx(0.0, abs=1e-12)
    assert res.y[1] == pytest.approx(-g * t_hit, abs=1e-10)
    assert res.filled == int(np.sum(t_out <= t_hit))


def test_a_bracket_ending_on_the_surface_is_the_crossing():
    # a step landed on its event: sampled, g > 0 at the end; re-evaluated, exactly 0 there.
    # The crossing is the bracket's end, not its start (the start is 1e-6 s earlier here)
    assert _root(lambda x: x - 1.0, 0.0, 1.0, 1e-6) == 1.0
    assert _root(lambda x: 0.0 if x == 0.0 else x, 0.0, 1.0, 1e-6) == 0.0  # start on it
    assert _root(lambda x: x + 1.0, 0.0, 1.0, 1e-6) == 0.0  # already past at the start
    assert _root(lambda x: x - 0.25, 0.0, 1.0, 1.0) == pytest.approx(0.25, abs=1e-12)


# ---------------------------------------------------------------- simulation
def reference_crossings(leg, ref, duration):
    """Times where the *desired* motion enters and leaves the stop (brentq on the reference)."""
    stop = leg.stop
    k, c = stop.params.stiffness, stop.params.damping

    def g(t):
        qd, vd, _ = ref.evaluate(t)
        d = stop.direction * (qd[stop.index] - stop.stop_position)
        return min(k * d, k * d + c * stop.direction * vd[stop.index])

    ts = np.linspace(0, duration, 2201)
    gs = np.array([g(t) for t in ts])
    idx = np.flatnonzero(np.sign(gs[:-1]) != np.sign(gs[1:]))
    return [brentq(g, ts[i], ts[i + 1], xtol=1e-14) for i in idx]


@pytest.mark.parametrize("case", ["A", "B"])
def test_compensated_tracking_is_exact_and_the_stop_engages(case):
    run = run_tracking(TrackingSetup(case=case, stop_deg=STOP_DEG))
    res = run.result
    assert np.abs(res.q - res.q_des).max() < 1e-10
    assert np.abs(res.v - res.v_des).max() < 1e-9
    crossings = reference_crossings(run.plant, run.reference, res.t[-1])
    assert len(res.activations) == 2
    events = [t for a in res.activations for t in a]
    np.testing.assert_allclose(events, crossings, atol=1e-9)
    assert res.stop_torque.max() > 0.5  # N m: the stop really pushes


PAPER_MAX_ERROR_PERCENT = {
    "A": {"hip": (0.007, 0.15), "knee": (0.013, 0.035)},
    "B": {
        "hip": (0.005, 0.25),
        "knee": (0.0072, 0.25),
        "hip_x": (None, 0.25),
        "hip_z": (None, 0.25),
    },
}


@pytest.mark.parametrize("case", ["A", "B"])
def test_errors_are_at_or_below_the_papers(case):
    summary = run_tracking(case=case).summary
    assert summary["stop"]["activations_s"]
    for name, (pos, vel) in PAPER_MAX_ERROR_PERCENT[case].items():
        c = summary["coordinates"][name]
        if pos is not None:
            assert c["max_error_percent_of_range"] <= pos
        assert c["max_velocity_error_percent_of_range"] <= vel


def test_motor_torque_steps_by_the_stop_torque_at_engagement():
    run = run_tracking(case="A")
    res = run.result
    i = run.plant.stop.index
    t_on = res.activations[0][0]
    n = int(np.searchsorted(res.t, t_on))
    before, after = n - 1, n + 1
    jump_motor = res.tau[after, i] - res.tau[before, i]
    jump_stop = res.tau_layers[after, i] - res.tau_layers[before, i]
    assert abs(jump_stop) > 0.3
    # the controller cancels the stop: motor torque changes by -(stop change),
    # up to the smooth change of the rest of the law over 2 ms
    assert jump_motor == pytest.approx(-jump_stop, abs=0.05)


def test_error_and_state_coordinates_agree():
    leg = stop_leg()
    ref = gait_reference(leg)
    ctl = ComputedTorque(leg, ref, TrackingGains.from_frequency(2), compensate_impact=False)
    runs = [
        simulate(leg, ctl, 1.1, ref, options=IntegratorOptions(error_coordinates=e))
        for e in (True, False)
    ]
    np.testing.assert_allclose(runs[0].q, runs[1].q, atol=1e-8)
    np.testing.assert_allclose(runs[0].activations, runs[1].activations, atol=1e-9)


def test_simulator_agrees_with_scipy_across_the_stop():
    """Independent integrator: scipy's DOP853, no events, very small steps."""
    leg = stop_leg()
    ref = gait_reference(leg)
    ctl = ComputedTorque(leg, ref, TrackingGains.from_frequency(2), compensate_impact=False)
    ours = simulate(leg, ctl, 0.6, ref, options=IntegratorOptions(rtol=1e-10, atol=1e-12))

    def f(t, y):
        q, v = y[:2], y[2:]
        return np.concatenate((v, leg.forward_dynamics(q, v, ctl(t, q, v))))

    qd, vd, _ = ref.evaluate(0.0)
    sol = solve_ivp(
        f, (0, 0.6), np.concatenate((qd, vd)), method="DOP853", rtol=1e-12, atol=1e-14,
        t_eval=ours.t,
    )  # fmt: skip
    assert ours.activations  # the run crosses the stop
    np.testing.assert_allclose(sol.y[:2].T, ours.q, atol=1e-8)


def test_passive_leg_conserves_energy_through_impacts():
    leg = sl.load_leg("fixed", c=0.0)
    q0 = np.array([0.6, -0.9])
    res = simulate(
        leg, None, 1.5, q0=q0, v0=np.zeros(2), options=IntegratorOptions(rtol=1e-11, atol=1e-13)
    )
    assert len(res.activations) >= 2
    energy = np.array([leg.energy(q, v) for q, v in zip(res.q, res.v, strict=True)])
    assert np.ptp(energy) < 1e-8


def test_runs_are_deterministic():
    a = run_tracking(case="B", impact_compensation=False).result
    b = run_tracking(case="B", impact_compensation=False).result
    for name in ("q", "v", "tau", "tau_layers", "stop_torque"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    assert a.activations == b.activations


def test_without_compensation_the_stop_disturbs_tracking():
    run = run_tracking(case="A", impact_compensation=False)
    res = run.result
    i = run.plant.joints.knee
    err = np.abs(res.q[:, i] - res.q_des[:, i])
    a, b = res.activations[0]
    inside = (res.t > a) & (res.t < b + 0.02)
    before = res.t < a - 0.01
    assert err[before].max() < 1e-10  # nothing to correct before the stop engages
    assert err[inside].max() > 1e-2  # the stop holds the knee back by ~1 deg
    # the stop pushes only while engaged
    outside = ~res.stop_engaged
    assert np.abs(res.stop_torque[outside]).max() < 1e-6


def test_mismatch_grows_the_error():
    errs = []
    for f in (0.0, 0.1, 0.2):
        s = run_tracking(case="A", mismatch=f).summary
        errs.append(max(c["max_error"] for c in s["coordinates"].values()))
    assert errs[0] < 1e-10 < errs[1] < errs[2]


def test_divergence_stops_with_time_and_state():
    leg = stop_leg()

    def bad(t, q, v, desired=None):
        return np.array([0.0, np.inf if t > 0.25 else 0.0])

    with pytest.raises(SimulationError, match=r"diverged near t = 0\.25"):
        simulate(leg, bad, 1.0, q0=np.zeros(2), v0=np.zeros(2))


@pytest.mark.parametrize("held", ["overflow", "nan"])
def test_a_sampled_controller_fault_is_one_error_without_warnings(held):
    """A sampled controller whose arithmetic overflows, or that returns NaN, at t = 0.3 s
    ends the run with one SimulationError naming the time, and numpy prints nothing."""
    import warnings

    leg = stop_leg()

    def bad(t, q, v, desired=None):
        if t < 0.3:
            return np.zeros(2)
        if held == "overflow":
            return np.array([0.0, np.exp(1000.0 + q[1])])
        return np.array([0.0, np.nan])

    expected = "controller failed" if held == "overflow" else "torque is not finite"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(SimulationError, match=rf"{expected} at t = 0\.3 s"):
            simulate(leg, bad, 1.0, q0=np.zeros(2), v0=np.zeros(2), control_period=0.01)


def test_bad_setups_are_refused():
    with pytest.raises(InvalidParameterError, match="case A needs a fixed hip"):
        run_tracking(case="A", leg="movable")
    with pytest.raises(InvalidParameterError, match="case must be"):
        TrackingSetup(case="C")
    with pytest.raises(InvalidParameterError, match="number of strides"):
        TrackingSetup(strides=0)


def test_smooth_stop_converges_to_the_exact_switch(monkeypatch):
    from swingleg_pin.experiments import studies

    monkeypatch.setattr(studies, "SHARPNESS_SWEEP", (1e3, 1e5, 1e7))
    rows = studies.sharpness_convergence("A")
    diffs = [r["max_angle_difference_to_exact_rad"] for r in rows[:-1]]
    assert diffs[0] > 1e2 * diffs[1] > 1e4 * diffs[2]  # at least first order in 1/r
    assert diffs[2] < 1e-9
    exact = rows[-1]["activations_s"]
    np.testing.assert_allclose(rows[2]["activations_s"], exact, atol=1e-6)


def test_events_restart_only_when_the_closed_loop_switches():
    compensated = run_tracking(case="A").result.stats
    assert not compensated["events_restart_integration"] and compensated["segments"] == 1
    limited = run_tracking(case="A", torque_limit=50.0).result.stats  # limits: no exact cancel
    assert limited["events_restart_integration"] and limited["segments"] == 5
    blind = run_tracking(case="A", impact_compensation=False).result.stats
    assert blind["events_restart_integration"] and blind["segments"] == 5


def test_torque_limits_are_reported():
    s = run_tracking(case="A", torque_limit=0.5, impact_compensation=False).summary
    assert s["saturation_fraction"]["knee"] > 0.0  # the knee needs more than 0.5 N m at impact
    assert s["coordinates"]["knee"]["peak_torque"] <= 0.5 + 1e-12
    assert s["solver"]["saturated_evaluations"] > 0
