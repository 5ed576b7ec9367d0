"""The biped's brain targets from a gait cycle (issue 29, section 2a: computed torque tracking
"the package's normal gait, a user's gait file" as a function of a phase variable): the
reference by its definition, the biped walking level ground on the normal gait, and the
refusals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swingleg_pin.errors import InvalidParameterError
from swingleg_pin.reference.fourier import FourierSeries
from swingleg_pin.reference.gait import TOE_OFF_FRACTION, ClinicalGait, normal_gait
from swingleg_pin.walking.biped import (
    BipedParameters,
    BipedWalker,
    actuation_samples,
)
from swingleg_pin.walking.cycles import find_gait, newton
from swingleg_pin.walking.knee_stop import foot_height
from swingleg_pin.walking.kneed import KneedParameters
from swingleg_pin.walking.run import WalkCell, WalkSetup, gain_continuation
from swingleg_pin.walking.targets import gait_phase_reference
from swingleg_pin.walking.walker import section_state, step_map

LEGS = KneedParameters(knee="stop")


def test_a_gait_reference_by_its_definition() -> None:
    """The targets at the step's ends are the gait's toe-off and heel-strike poses written by
    hand (thigh ``psi_t = -`` hip flexion, knee ``theta3 =`` knee flexion, the walkers' signs);
    mid-step is 80 % of the cycle, and past heel strike the map goes on into the next cycle's
    loading response (10 % of the cycle later at 1.5 theta_e); the heel-strike pose puts the
    swing foot on the ground; the stance rate guessed sweeps the step in the swing's time
    (40 % of the stride)."""
    gait = normal_gait()
    ref = gait_phase_reference(gait, LEGS)
    assert ref.heel_strike is not None
    half, rate = ref.heel_strike
    for theta1, s in ((-half, TOE_OFF_FRACTION), (0.0, 0.8), (half, 1.0), (1.5 * half, 1.1)):
        hip, knee = gait.angles.evaluate(s)[0]
        np.testing.assert_allclose(ref.desired(theta1, 0.0)[0], [-hip, knee], atol=1e-4)
    psi_t, theta3 = ref.desired(half, 0.0)[0]
    assert abs(foot_height(LEGS, np.array([half, psi_t - half, theta3, 0, 0, 0]))) < 1e-5
    stride = gait.stride_s or 1.1
    assert rate == pytest.approx(2 * half / ((1 - TOE_OFF_FRACTION) * stride), rel=1e-12)
    # the rates follow the phase: v_d = S'(theta1) theta1'
    q0 = ref.desired(0.1, 0.0)[0]
    q1 = ref.desired(0.1 + 1e-6, 0.0)[0]
    np.testing.assert_allclose(ref.desired(0.1, 2.0)[1], 2.0 * (q1 - q0) / 1e-6, atol=1e-5)


def test_the_biped_walks_level_ground_tracking_the_normal_gait() -> None:
    """Computed torque on the normal gait's swing, a push-off of 0.6: a stable level gait
    (found from the reference's own heel-strike guess), whose swing leg follows its targets
    within 2 deg once the heel strike's error (about 12 deg at the thigh) has decayed, over
    the last 70 % of the step (not exactly: the targets' acceleration leaves out ``S'(theta1)
    theta1''``, the stance acceleration the torque itself changes; biped.py's docstring)."""
    p = BipedParameters(push_off=0.6, reference="normal")
    walker = BipedWalker(p, 0.0)
    cycle = find_gait(walker, walker.starting_guesses()[0])
    assert cycle is not None and cycle.stable
    assert np.all(np.abs(cycle.multipliers) < 0.9)
    s = actuation_samples(walker, cycle.z)
    late = s["t"] >= 0.3 * s["t"][-1]
    error = np.abs(s["q_swing"] - s["q_target"])
    assert error[0, 0] > math.radians(10.0)  # the heel strike leaves the thigh off its target
    assert error[late].max() < math.radians(2.0), math.degrees(error[late].max())
    assert np.all(np.diff(s["theta1"]) > 0)  # the phase variable grows over the step


def test_gait_references_refuse_what_makes_no_step(tmp_path, capsys) -> None:
    """A gait whose heel-strike pose puts the foot under the hip (all angles 0), a toe-off
    outside [0.3, 0.9], a missing gait file (one line, exit 2) and --reference on another
    walker are refused."""
    zeros = np.zeros((2, 1))
    still = ClinicalGait(FourierSeries(1.0, np.zeros(2), zeros, zeros), name="still")
    with pytest.raises(InvalidParameterError, match="no step"):
        gait_phase_reference(still, LEGS)
    with pytest.raises(InvalidParameterError, match="toe_off_fraction"):
        BipedParameters(toe_off_fraction=0.95)
    assert WalkCell(model="biped", reference="normal").parameters().reference == "normal"
    with pytest.raises(InvalidParameterError, match="reference applies to model biped"):
        WalkCell(model="kneed", reference="normal")
    from swingleg_pin.cli import main

    odd = tmp_path / "gait.txt"  # an extension walk cannot read (it has no --format)
    odd.write_text("time,hip_flexion\n0,0\n")
    for args, message in (
        (["--model", "biped", "--reference", str(tmp_path / "no.csv")], "gait file not found"),
        (["--model", "kneed", "--knee", "stop", "--reference", "normal"], "--reference"),
        (["--model", "biped", "--reference", str(odd)], "reads by extension alone"),
    ):
        code = main(["walk", "--slope-deg", "0", *args, "--no-figures",
                     "--out", str(tmp_path / "w")])  # fmt: skip
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1 and message in err[0], err
        assert not (tmp_path / "w").exists()


def test_the_time_clock_by_its_definition() -> None:
    """On the time clock the targets are the gait's swing at ``s = toe-off + t / stride``
    (hand-written), their rates and accelerations the time derivatives (central differences),
    held at rest after a whole stride; the layer's targets follow the flow's clock."""
    gait = normal_gait()
    ref = gait_phase_reference(gait, LEGS, clock="time", stride_s=1.2)
    assert ref.clock == "time"
    for t in (0.0, 0.2, 0.48, 0.9):
        hip, knee = gait.angles.evaluate(TOE_OFF_FRACTION + t / 1.2)[0]
        q, v, a = ref.at_time(t)[:3]
        np.testing.assert_allclose(q, [-hip, knee], atol=1e-4)
        h = 1e-5
        qp, qm = ref.at_time(t + h)[0], ref.at_time(t - h)[0] if t > 0 else q
        if t > 0:
            np.testing.assert_allclose(v, (qp - qm) / (2 * h), atol=1e-5)
            vp, vm = ref.at_time(t + h)[1], ref.at_time(t - h)[1]
            np.testing.assert_allclose(a, (vp - vm) / (2 * h), atol=1e-3 * max(1, abs(a).max()))
    late = ref.at_time(5.0)
    np.testing.assert_allclose(late[0], ref.at_time(1.2)[0])
    assert not np.any(late[1]) and not np.any(late[2])
    walker = BipedWalker(BipedParameters(reference="normal", clock="time", stride_s=1.2), 0.0)
    control = walker.control
    assert control is not None and walker.clock() == control.set_time
    x = np.array([-0.1, 0.3, 0.5, 1.2, -0.8, 2.0])
    torques = []
    for t in (0.1, 0.3):
        walker._flows[False].f(x, t)  # the flow's clock sets the layer's time
        assert control.time == t
        torques.append(control.swing_torque(x[:3], x[3:]))
    assert not np.allclose(*torques)  # the same state, another time: another target


def test_the_time_clocked_step_map_jacobian_equals_central_differences() -> None:
    """The exact step-map Jacobian of the time-clocked biped (the flow's clock in the
    variational equations and in the event's saltation, ``f`` at the event's time) against
    central differences (steps 1e-5 of each coordinate's size)."""
    walker = BipedWalker(BipedParameters(push_off=0.6, reference="normal", clock="time"), 0.0)
    z = walker.starting_guesses()[0]
    exact = step_map(walker, z, True)
    assert exact.jacobian is not None and exact.step.outcome == "step"
    steps = 1e-5 * np.maximum(np.abs(z), 0.05)
    fd = np.column_stack([(step_map(walker, z + e).z_plus - step_map(walker, z - e).z_plus)
                          / (2 * e[j]) for j, e in enumerate(np.diag(steps))])  # fmt: skip
    np.testing.assert_allclose(exact.jacobian, fd, atol=1e-5 * np.abs(fd).max())
    with pytest.raises(InvalidParameterError, match="--clock phase"):
        walker.step_batch(section_state(walker, z)[None, :])


def test_continuation_in_the_brains_speed() -> None:
    """The time-clocked biped's gait followed over the brain's stride (1.1 to 0.98 s, 3
    points): each point a fixed point of its own walker's step map (Newton afresh from it
    stays put, 1e-8), stable, and the step's period shortening with the brain's stride."""
    p = BipedParameters(push_off=0.6, reference="normal", clock="time")
    walker = BipedWalker(p, 0.0)
    start = find_gait(walker, walker.starting_guesses()[0])
    assert start is not None
    setup = WalkSetup(p, 0.0, continue_gain="stride_s", gain_to=0.98, points=3)
    out = gain_continuation(setup, start)
    points = out["points"]
    assert [pt["value"] for pt in points] == pytest.approx([1.1, 1.04, 0.98])
    assert all(pt.get("found", True) and pt["stable"] for pt in points)
    periods = [pt["step_period_s"] for pt in points]
    assert all(b < a for a, b in zip(periods, periods[1:], strict=False))
    last = BipedWalker(BipedParameters(push_off=0.6, reference="normal", clock="time",
                                       stride_s=0.98), 0.0)  # fmt: skip
    again = newton(last, find_gait(last, start.z).z)
    assert again is not None
    assert again.step_periods_s[0] == pytest.approx(periods[-1], rel=1e-8)


def test_gains_too_fast_for_the_engine_are_refused_up_front() -> None:
    """The commanded error dynamics' fastest mode (computed torque's ``s^2 + kd s + kp``, seed
    001's ``H``) against the engine's limit: the defaults pass, far too stiff gains are
    refused naming the options, before any integration."""
    from swingleg_pin.walking.biped import MAX_CLOSED_LOOP_RATE, closed_loop_rate

    assert closed_loop_rate(BipedParameters()) == pytest.approx(20.0)  # w = 20, zeta = 1
    assert closed_loop_rate(BipedParameters(controller="passive")) == 0.0
    p = BipedParameters(controller="consensus", alpha=0.1, beta=300.0)
    f = 300.0 * (3 + math.sqrt(5)) / 2  # the path graph's larger eigenvalue, times beta
    fastest = (0.1 * f + math.sqrt((0.1 * f) ** 2 - 4 * f)) / 2  # of s^2 + alpha f s + f
    assert closed_loop_rate(p) == pytest.approx(fastest, rel=1e-12)
    too_fast = (({"controller": "consensus", "alpha": 50.0, "beta": 1e6}, "--alpha"),
                ({"natural_frequency": 5e3, "damping_ratio": 20.0}, "--natural"))
    for bad, names in too_fast:
        with pytest.raises(InvalidParameterError, match=names):
            BipedParameters(**bad)
    assert MAX_CLOSED_LOOP_RATE == 5e4


def test_a_phase_over_its_budget_is_an_error_the_no_gait_message_names(monkeypatch) -> None:
    """A stance phase that uses up the engine's budget of right-hand sides raises
    WorkBudgetError; a walk whose every guess does says why in its one no-gait message."""
    from swingleg_pin.errors import NoGaitError, WorkBudgetError
    from swingleg_pin.walking import engine
    from swingleg_pin.walking.run import run_walk

    walker = BipedWalker(BipedParameters(push_off=0.6, reference="normal"), 0.0)
    z = walker.starting_guesses()[0]
    monkeypatch.setattr(engine, "MAX_RHS_PER_PHASE", 500)
    with pytest.raises(WorkBudgetError, match="budget of 500"):
        walker.step(section_state(walker, z))
    with pytest.raises(NoGaitError, match="a step from the first guess fails: .*budget of 500"):
        run_walk(WalkSetup(walker.parameters, 0.0))


def test_a_wild_trial_state_is_quiet() -> None:
    """Newton's wild trial states give huge torques: the integrand's squares overflow to inf
    and the integrator's error estimate of a non-finite stage is non-finite (its step
    rejected), without a numpy warning."""
    import warnings

    from swingleg_pin.simulation.integrator import DOP853_METHOD

    walker = BipedWalker(BipedParameters(push_off=0.6, reference="normal"), 0.0)
    _, integrand = walker.integrand()
    q, v = np.array([0.1, -0.2, 0.3]), np.array([1e120, -1e120, 1e120])
    K = np.zeros((13, 6))
    K[3, 2] = np.inf
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        values = integrand(q, v)
        norm = DOP853_METHOD.error_norm(K, 1e-3, np.ones(6))
    assert math.isinf(values[-1]) and math.isinf(values[-2])
    assert not math.isfinite(norm)


def test_the_batched_biped_step_is_the_scalar_one() -> None:
    """The basins' batched step (the controller's layer in the lockstep flow, member by
    member) against the scalar engine's step from the same states near the normal gait's
    heel strike: the same outcomes, the same times and states after the heel strike (1e-6)."""
    walker = BipedWalker(BipedParameters(push_off=0.6, reference="normal"), 0.0)
    z = walker.starting_guesses()[0]
    X0 = np.array([section_state(walker, z + d) for d in
                   ([0.0, 0.0, 0.0], [0.01, -0.1, 0.05], [-0.02, 0.15, -0.1])])  # fmt: skip
    batch = walker.step_batch(X0)
    for j, x0 in enumerate(X0):
        alone = walker.step(x0)
        assert batch.outcome[j] == alone.outcome == "step"
        assert batch.time[j] == pytest.approx(alone.time, abs=1e-6)
        np.testing.assert_allclose(batch.x_plus[j], alone.impact.x_plus, atol=1e-6)
