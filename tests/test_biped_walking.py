"""The actuated kneed biped (issue 29, sections 2-3): the controller layer's exact Jacobian,
the controllers' swing-leg model against the biped with its stance leg held, the passive
biped as the knee-stop walker, the energy over a cycle, and the closed-loop step map's
Jacobian against central differences, for each controller."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from swingleg_pin.errors import InvalidParameterError
from swingleg_pin.walking.biped import (
    TO_SWING,
    BipedParameters,
    BipedWalker,
    PhaseReference,
    controller_layer,
    passive_reference,
    swing_leg,
)
from swingleg_pin.walking.cycles import newton
from swingleg_pin.walking.knee_stop import KneeStopWalker
from swingleg_pin.walking.kneed import KneedParameters
from swingleg_pin.walking.walker import section_state, step_map

SLOPE = math.radians(2.3)
#: The module's tests on one worker (``--dist loadgroup``): its gaits are found once.
pytestmark = pytest.mark.xdist_group("biped")


@pytest.fixture(scope="module")
def reference() -> PhaseReference:
    return passive_reference(KneedParameters(knee="stop"), SLOPE)


@pytest.fixture(scope="module")
def level_gait(reference):
    """Computed torque with a push-off of 0.3 on level ground: the walker and its gait,
    polished to a map residual of 1e-12 (found first on the same walker integrated at rtol
    1e-8, which takes half the time from the brain's gait)."""
    p = BipedParameters(push_off=0.3)
    coarse = BipedWalker(p, 0.0, tolerance=(1e-8, 1e-10), reference=reference)
    cycle = newton(coarse, np.array(reference.gait), tolerance=1e-7)
    assert cycle is not None
    walker = BipedWalker(p, 0.0, reference=reference)
    polished = newton(walker, cycle.z, tolerance=1e-12)
    assert polished is not None
    return walker, polished


def _central(fn, x: np.ndarray, h: float) -> np.ndarray:
    return np.column_stack([(fn(x + e) - fn(x - e)) / (2 * h) for e in h * np.eye(x.size)])


@pytest.mark.parametrize(
    "options",
    [{"controller": "computed-torque"}, {"controller": "consensus"},
     {"controller": "computed-torque", "compensate_impact": True},
     {"controller": "consensus", "graph": "complete", "alpha": 0.3},
     {"controller": "computed-torque", "torque_limit": 0.05}],
    ids=["computed-torque", "consensus", "compensated", "complete-graph", "clipped"],
)  # fmt: skip
def test_controller_layer_jacobian_equals_central_differences(reference, options) -> None:
    """The layer's exact ``dQ/dq``, ``dQ/dv`` (the control law differentiated) against
    central differences of its torque (step 1e-6), at states with the knee bent and at
    the stop; a clipped torque's rows are zero."""
    p = BipedParameters(**options)
    layer = controller_layer(p, SLOPE, reference)
    assert layer is not None
    for x in ([-0.1, 0.35, 0.4, 1.2, -0.8, 2.0], [0.15, -0.45, -0.002, 1.4, 0.3, -0.5]):
        q, v = np.array(x[:3]), np.array(x[3:])
        jq, jv = layer.jacobians(q, v)
        fq = _central(lambda qq, v=v: layer.torque(qq, v), q, 1e-6)
        fv = _central(lambda vv, q=q: layer.torque(q, vv), v, 1e-6)
        scale = max(1.0, float(np.abs(fq).max()), float(np.abs(fv).max()))
        np.testing.assert_allclose(jq, fq, atol=1e-6 * scale)
        np.testing.assert_allclose(jv, fv, atol=1e-6 * scale)
        assert np.all(layer.torque(q, v)[0] == 0.0)  # no torque at the stance ankle


def test_consensus_layer_is_seed001s_exact_consensus_on_the_swing_leg(reference) -> None:
    """The torque from the package's ConsensusController (exact mode) equals seed 001's
    eq. (18) imposed on the swing leg by hand: ``tau = M_c T^-1 (F (delta - x) + alpha F
    (gamma - x')) + C v + G`` with ``x = T q_c`` the thigh's and shank's absolute angles and
    ``delta, gamma`` the brain's targets (1e-10)."""
    p = BipedParameters(controller="consensus", beta=250.0, alpha=0.2)
    layer = controller_layer(p, SLOPE, reference)
    leg = swing_leg(p, SLOPE, compensate_impact=False)
    T = np.array([[1.0, 0.0], [1.0, 1.0]])
    F = 250.0 * np.array([[2.0, -1.0], [-1.0, 1.0]])  # the path graph: leader - thigh - shank
    q, v = np.array([-0.05, 0.3, 0.5]), np.array([1.1, -1.4, 2.5])
    qd, vd, _ = reference.desired(q[0], v[0])[:3]
    qc, vc = TO_SWING @ q, TO_SWING @ v
    a = np.linalg.solve(T, F @ (T @ qd - T @ qc) + 0.2 * F @ (T @ vd - T @ vc))
    data = leg.model.createData()
    by_hand = pin.rnea(leg.model, data, qc, vc, a)
    np.testing.assert_allclose(layer.swing_torque(q, v), by_hand, atol=1e-10)


def test_with_its_stance_leg_held_the_biped_swings_as_the_controllers_model(reference) -> None:
    """Held at its stance angle (at rest), the biped's hip and knee accelerate under the
    controller's torque exactly as the controller's own swing-leg model does (1e-12): the
    model each controller linearizes is the biped's swing leg."""
    walker = BipedWalker(BipedParameters(controller="consensus"), SLOPE, reference=reference)
    leg = swing_leg(walker.parameters, SLOPE, compensate_impact=False)
    model, data = walker.leg.model, walker.leg.data
    for q, v in (([0.1, 0.2, 0.3], [0.0, 0.7, -1.2]), ([-0.2, 0.5, 0.05], [0.0, -2.0, 0.4])):
        q, v = np.array(q), np.array(v)
        tau = walker.control.torque(q, v)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        h = pin.nonLinearEffects(model, data, q, v)
        held = np.linalg.solve(M[1:, 1:], tau[1:] - h[1:])  # theta1'' = 0
        swing = pin.aba(leg.model, leg.model.createData(), TO_SWING @ q, TO_SWING @ v, tau[1:])
        np.testing.assert_allclose(held, swing, atol=1e-12)


def test_the_passive_biped_is_the_knee_stop_walker(reference) -> None:
    """No controller, no push-off: the passive knee-stop walker's gait (1e-12)."""
    biped = BipedWalker(BipedParameters(controller="passive"), SLOPE, reference=reference)
    walker = KneeStopWalker(KneedParameters(knee="stop"), SLOPE)
    a = newton(walker, np.array(reference.gait))
    b = newton(biped, np.array(reference.gait))
    assert a is not None and b is not None
    np.testing.assert_allclose(b.z, a.z, atol=1e-12)
    np.testing.assert_allclose(np.sort(np.abs(b.multipliers)), np.sort(np.abs(a.multipliers)),
                               atol=1e-10)  # fmt: skip


def test_energy_over_a_cycle_balances(level_gait, reference) -> None:
    """Over a period-one gait the actuators' positive work, the push-off's and gravity's
    (``m g d sin(slope)``) equal the heel strike's loss, the knee stop's dissipation, the
    actuators' negative work and the stance leg's straightening (1e-8 relative): on level
    ground under computed torque and a push-off, and on a slope with no controller."""
    walker, cycle = level_gait
    passive = BipedWalker(BipedParameters(controller="passive"), SLOPE, reference=reference)
    other = newton(passive, np.array(reference.gait), tolerance=1e-12)
    assert other is not None
    for w, c, slope in ((walker, cycle, 0.0), (passive, other, SLOPE)):
        work, lost = c.energy_per_step()
        gravity = w.parameters.total_mass * w.parameters.gravity * c.travel(w) * math.sin(slope)
        total_in = sum(work.values()) + gravity
        assert total_in == pytest.approx(sum(lost.values()), rel=1e-8)
        assert set(lost) >= {"heel", "knee_stop", "reset"}
    assert cycle.stable and set(cycle.energy_per_step()[0]) == {"actuators", "push_off"}


@pytest.mark.parametrize("controller", ["computed-torque", "consensus", "passive"])
def test_closed_loop_step_map_jacobian_equals_central_differences(reference, controller) -> None:
    """The closed loop's exact step-map Jacobian (variational equations through the
    controller's layer, saltation, the push-off and impact) against central differences of
    the map (steps 1e-5 of each coordinate's size), from the brain's gait on level ground
    with a push-off."""
    walker = BipedWalker(BipedParameters(controller=controller, push_off=0.3), 0.0,
                         reference=reference)  # fmt: skip
    z = np.array(reference.gait)
    exact = step_map(walker, z, True)
    assert exact.jacobian is not None
    steps = 1e-5 * np.maximum(np.abs(z), 0.05)
    fd = np.column_stack([(step_map(walker, z + e).z_plus - step_map(walker, z - e).z_plus)
                          / (2 * e[j]) for j, e in enumerate(np.diag(steps))])  # fmt: skip
    np.testing.assert_allclose(exact.jacobian, fd, atol=1e-5 * np.abs(fd).max())


def test_a_level_ground_gait_from_the_package_controller(level_gait) -> None:
    """Computed torque tracking the passive gait's targets, with a push-off, walks on level
    ground: a stable period-one gait whose actuators and push-off both work."""
    walker, cycle = level_gait
    row = cycle.as_dict(walker)
    assert row["stable"] and row["cost_of_transport"] > 0
    assert row["work_per_step_J"]["push_off"] > 0 and row["work_per_step_J"]["actuators"] > 0
    x = section_state(walker, cycle.z)
    assert walker.step(x).outcome == "step"


@pytest.mark.parametrize(
    "bad",
    [{"controller": "pid"}, {"knee": "lock"}, {"alpha": 0.0}, {"beta": -1.0},
     {"natural_frequency": math.nan}, {"torque_limit": 0.0}, {"push_off": -0.1},
     {"reference_slope_deg": 0.0}],
)  # fmt: skip
def test_biped_parameters_refuse_bad_values(bad) -> None:
    with pytest.raises(InvalidParameterError):
        BipedParameters(**bad)


def test_the_actuation_report_by_its_definitions(reference) -> None:
    """The summary's ``actuation`` section from one step of the brain's gait: its keys are
    docs/metrics.md's; the peak torques from the controller object's law evaluated again at
    the step's dense samples; the RMS (the squared torques integrated with the step) against
    Simpson's rule on those samples (2e-2 relative: 2 ms samples of the torque's spike where
    the targets' knee is caught); the cadence from the step's duration; the stop's
    engagement from its penetration at the samples."""
    from scipy.integrate import simpson
    from test_metrics import _check_keys

    from swingleg_pin.walking.biped import actuation_report

    walker = BipedWalker(BipedParameters(controller="consensus", push_off=0.3), 0.0,
                         reference=reference)  # fmt: skip
    z = np.array(reference.gait)
    report = walker.report(z)
    _check_keys(report, "`actuation`: the biped's section of `swingleg walk`'s summary")
    a = report["actuation"]
    assert a == actuation_report(walker, z)
    step = walker.step(walker.embedding @ z, dense=True)
    assert a["cadence_steps_per_min"] == pytest.approx(60.0 / step.time, rel=1e-12)
    assert walker.control is not None
    law = walker.control.law
    tau = np.array([law(TO_SWING @ x[:3], TO_SWING @ x[3:], reference.desired(x[0], x[3])[:3])
                    for x in step.x])  # fmt: skip
    assert a["torque_peak_N_m"]["hip"] == pytest.approx(np.abs(tau[:, 0]).max(), rel=1e-12)
    assert a["torque_peak_N_m"]["knee"] == pytest.approx(np.abs(tau[:, 1]).max(), rel=1e-12)
    for i, joint in enumerate(("hip", "knee")):
        rms = math.sqrt(simpson(tau[:, i] ** 2, x=step.t) / step.time)
        assert a["torque_rms_N_m"][joint] == pytest.approx(rms, rel=2e-2)
    delta = -step.x[:, 2]  # the stop's penetration: hyperextension
    assert a["knee_stop"]["max_penetration_rad"] == pytest.approx(max(delta.max(), 0.0), abs=1e-15)
    first = step.t[np.flatnonzero(delta > 0)[0]]
    assert a["knee_stop"]["engaged_at_s"] == pytest.approx(first, abs=1e-15)


@pytest.mark.parametrize(
    "args, message",
    [
        (("--model", "compass", "--slope-deg", "1", "--controller", "consensus"),
         "--controller applies to --model biped"),
        (("--model", "biped", "--slope-deg", "0", "--alpha", "0.2"),
         "--alpha needs --controller consensus"),
        (("--model", "biped", "--slope-deg", "0", "--controller", "consensus",
          "--natural-frequency", "5"), "--natural-frequency needs --controller computed-torque"),
        (("--model", "biped", "--slope-deg", "0", "--controller", "passive"),
         "--slope-deg must be > 0 deg"),
        (("--model", "biped", "--slope-deg", "0", "--leg", "inverted"), "has no knee"),
        (("--model", "biped", "--slope-deg", "0", "--controller", "consensus", "--beta", "1e9"),
         "beta must be in"),
        (("--model", "biped", "--slope-deg", "0", "--knee", "lock"),
         "--knee applies to --model kneed"),
        (("--model", "biped", "--slope-deg", "0", "--controller", "consensus", "--alpha", "50",
          "--beta", "1e6"), "faster than the 5e+04 1/s"),
    ],
)  # fmt: skip
def test_walk_command_refuses_what_the_biped_cannot_do(tmp_path, capsys, args, message) -> None:
    """One line, exit 2, nothing written, before any gait is sought."""
    from swingleg_pin.cli import main

    code = main(["walk", *args, "--no-figures", "--out", str(tmp_path / "w")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and message in err[0], err
    assert not (tmp_path / "w").exists()


def test_a_held_stance_biped_reproduces_the_swing_leg_consensus_run(tmp_path) -> None:
    """``swingleg consensus`` on seed 000's fixed leg (gait scenario, exact mode, its knee
    stop at full extension) against the biped built from that leg (``kneed_from_leg``, the
    route of ``swingleg walk --model biped --leg fixed``) with its stance leg held upright:
    at every controller update of the run, the biped's consensus law on the run's state and
    targets, mapped by :data:`~swingleg_pin.conventions.WALKER_SWING_FROM_ABSOLUTE`, gives the
    run's recorded joint torques (1e-9 N m). The last sample, which holds the previous
    update's torque, is left out."""
    from dataclasses import fields

    from swingleg_pin.cli import main
    from swingleg_pin.conventions import WALKER_SWING_FROM_ABSOLUTE
    from swingleg_pin.experiments.consensus import ConsensusSetup, plan_consensus
    from swingleg_pin.models.loader import load_leg
    from swingleg_pin.walking.kneed import kneed_from_leg

    out = tmp_path / "c"
    args = ["consensus", "--leg", "fixed", "--scenario", "gait", "--mode", "exact",
            "--alpha", "0.2", "--beta", "250", "--stop-deg", "0", "--no-figures",
            "--out", str(out)]  # fmt: skip
    assert main(args) == 0
    run = np.load(out / "result.npz")
    leg = load_leg("fixed", stop_angle=0.0)
    stop = leg.layers[0].params
    legs = kneed_from_leg(leg, 5.0, knee="stop", stop_stiffness=stop.stiffness,
                          stop_damping=stop.damping, stop_sharpness=stop.sharpness)  # fmt: skip
    own = {f.name: getattr(legs, f.name) for f in fields(KneedParameters)} | {"kind": "biped"}
    p = BipedParameters(**own, controller="consensus", alpha=0.2, beta=250.0,
                        compensate_impact=True)  # fmt: skip
    layer = controller_layer(p, 0.0, PhaseReference(np.linspace(-0.3, 0.3, 10), np.zeros((10, 2))))
    assert layer is not None
    S = leg.absolute_map.matrix  # the fixed leg: absolute angles (theta1, theta2) = S q
    A = WALKER_SWING_FROM_ABSOLUTE @ S  # q_c = A q (no offsets on either side)
    T = np.array([[1.0, 0.0], [1.0, 1.0]])  # the run's agents: absolute angles, x = S q
    np.testing.assert_allclose(S, T)
    v = run["xdot"] @ np.linalg.inv(S).T
    for k in range(run["t"].size - 1):
        qd = np.linalg.solve(S, run["delta"][k])
        vd = np.linalg.solve(S, run["gamma"][k])
        tau_c = layer.law(A @ run["q"][k], A @ v[k], (A @ qd, A @ vd, np.zeros(2)))
        np.testing.assert_allclose(A.T @ tau_c, run["tau"][k], atol=1e-9)  # tau_q = A^T tau_c
    # the normal gait keeps the knee off its stop: the run's own controller, at states with
    # the knee hyperextended into it, for the stop's compensation
    plan = plan_consensus(ConsensusSetup(leg="fixed", scenario="gait", mode="exact",
                                         alpha=0.2, beta=250.0, stop_deg=0.0))  # fmt: skip
    assert plan.controller is not None
    for t, q, qdot in ((0.3, [0.2, 0.01], [1.0, 2.0]), (0.7, [-0.1, 0.004], [-0.5, 0.3])):
        q, qdot = np.array(q), np.array(qdot)
        assert leg.layers[0].torque(q, qdot)[1] != 0.0  # the stop pushes back
        delta, gamma = plan.target(t)
        qd, vd = np.linalg.solve(S, delta), np.linalg.solve(S, gamma)
        tau_c = layer.law(A @ q, A @ qdot, (A @ qd, A @ vd, np.zeros(2)))
        np.testing.assert_allclose(A.T @ tau_c, plan.controller(t, q, qdot), atol=1e-9)
