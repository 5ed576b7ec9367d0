"""The stance knee of the biped (walking/stance_knee.py, issue 29): the four-link chain is the
rigid model, the holding torque is its constraint torque, its sign is the frames', and with the
stop alone the knee buckles where that torque turns to resisting flexion."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from swingleg_pin.errors import InvalidParameterError
from swingleg_pin.walking.biped import (
    BipedParameters,
    BipedWalker,
    actuation_report,
    actuation_samples,
    passive_reference,
)
from swingleg_pin.walking.kneed import KneedParameters
from swingleg_pin.walking.stance_knee import BUCKLED, stance_knee_report


@pytest.fixture(scope="module")
def biped():
    reference = passive_reference(KneedParameters(knee="stop"), math.radians(2.3))
    walker = BipedWalker(BipedParameters(push_off=0.3), 0.0, reference=reference)
    return walker, np.array(reference.gait), reference


def _chain_state(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.array([x[0], 0.0, x[1], x[2]]), np.array([x[3], 0.0, x[4], x[5]])


def test_the_chain_is_the_rigid_model_and_its_knee_torque_the_constraints(biped) -> None:
    """Along a step of the gait: the chain's generalized forces at the rigid model's motion are
    none at the ankle, the controller's at the hip, the controller's and the stop's at the
    swing knee (1e-9 N m); and the chain's forward dynamics (ABA) under them, the stance knee's
    holding torque included, keeps the stance knee still and moves the rest as the rigid
    model (1e-8)."""
    walker, z, _ = biped
    knee = walker.stance_knee
    step = walker.step(walker.embedding @ z, dense=True)
    control, stop = walker.control, walker.stop
    assert control is not None
    data = knee.model.createData()
    for x in step.x[::10]:
        forces = knee.generalized_forces(x)
        hip, swing_knee = control.swing_torque(x[:3], x[3:])
        assert abs(forces[0]) < 1e-9
        assert forces[2] == pytest.approx(hip, abs=1e-9)
        assert forces[3] == pytest.approx(swing_knee + stop.stop_torque(x[:3], x[3:]), abs=1e-9)
        q4, v4 = _chain_state(x)
        a4 = pin.aba(knee.model, data, q4, v4, forces)
        a3 = walker.leg.forward_dynamics(x[:3], x[3:], np.zeros(3))
        np.testing.assert_allclose(a4, [a3[0], 0.0, a3[1], a3[2]], atol=1e-8)
        assert knee.holding_torque(x) == forces[1]


def test_a_positive_torque_pushes_the_knee_toward_hyperextension(biped) -> None:
    """The sign convention from the frames: the stance knee's angle positive puts the knee
    behind the hip-foot line (hyperextended: the swing knee's ``theta3 < 0``), so a positive
    generalized force there resists flexion."""
    walker, _, _ = biped
    model = walker.stance_knee.model
    data = model.createData()
    for kappa in (0.05, -0.05):
        pin.forwardKinematics(model, data, np.array([0.0, kappa, 0.0, 0.0]))
        foot = data.oMi[model.getJointId("stance")].translation
        knee = data.oMi[model.getJointId("stance_knee")].translation
        hip = data.oMi[model.getJointId("hip")].translation
        # the knee's side of the hip-foot line (forward is +x): behind it when hyperextended
        side = (hip - foot)[0] * (knee - foot)[2] - (hip - foot)[2] * (knee - foot)[0]
        assert (side > 0) == (kappa > 0), (kappa, side)
    # the swing leg's hyperextension in the same frames: theta3 < 0 puts its knee behind too
    rigid = walker.leg.model
    d = rigid.createData()
    pin.forwardKinematics(rigid, d, np.array([0.0, 0.0, -0.05]))
    hip = d.oMi[rigid.getJointId("hip")].translation
    knee = d.oMi[rigid.getJointId("knee")].translation
    foot = knee + d.oMi[rigid.getJointId("knee")].rotation @ np.array([0, 0, -0.5])
    side = (hip - foot)[0] * (knee - foot)[2] - (hip - foot)[2] * (knee - foot)[0]
    assert side > 0


def test_held_by_the_stop_the_stance_knee_buckles_where_the_torque_turns(biped) -> None:
    """With ``stance_knee = "stop"`` the gait's step ends as ``stance_knee_buckled`` where
    the holding torque of the same step held by the controller first turns positive (the
    guard located to the integrator's accuracy: the torque there is 0 to 1e-6 N m, and the
    dense samples of the held step change sign around it); a start where it is positive
    already buckles at once."""
    walker, z, reference = biped
    held = walker.step(walker.embedding @ z, dense=True)
    torque = np.array([walker.stance_knee.holding_torque(x) for x in held.x])
    first = int(np.flatnonzero(torque > 0)[0])
    alone = BipedWalker(BipedParameters(push_off=0.3, stance_knee="stop"), 0.0,
                        reference=reference)  # fmt: skip
    fell = alone.step(alone.embedding @ z)
    assert fell.outcome == BUCKLED and fell.impact is None
    assert held.t[first - 1] <= fell.time <= held.t[first]
    assert abs(alone.stance_knee.holding_torque(fell.x_minus)) < 1e-6
    at_once = alone.step(held.x[first])
    assert at_once.outcome == BUCKLED and at_once.time == 0.0


def test_the_reports_stance_knee_section_by_hand(biped) -> None:
    walker, z, _ = biped
    s = actuation_samples(walker, z)
    tau, t = s["stance_knee_torque"], s["t"]
    section = actuation_report(walker, z)["stance_knee"]
    squares = float(np.sum(0.5 * (tau[1:] ** 2 + tau[:-1] ** 2) * np.diff(t)))
    assert section == {
        "held_by": "controller",
        "torque_peak_N_m": pytest.approx(np.abs(tau).max(), rel=1e-12),
        "torque_rms_N_m": pytest.approx(math.sqrt(squares / (t[-1] - t[0])), rel=1e-12),
        "flexion_resisting_peak_N_m": pytest.approx(max(tau.max(), 0.0), rel=1e-12),
        "stop_could_hold": bool(tau.max() <= 0.0),
    }
    # on hand-made samples
    report = stance_knee_report(np.array([-2.0, -1.0, 0.5]), np.array([0.0, 1.0, 3.0]), "stop")
    assert report["torque_peak_N_m"] == 2.0 and report["flexion_resisting_peak_N_m"] == 0.5
    assert report["torque_rms_N_m"] == pytest.approx(math.sqrt((2.5 + 1.25) / 3.0))
    assert report["stop_could_hold"] is False and report["held_by"] == "stop"
    held = stance_knee_report(np.array([-2.0, -1.0]), np.array([0.0, 1.0]), "controller")
    assert held["stop_could_hold"] is True and held["flexion_resisting_peak_N_m"] == 0.0


def test_what_the_stance_knee_option_refuses(tmp_path, capsys) -> None:
    with pytest.raises(InvalidParameterError, match="--stance-knee must be controller or stop"):
        BipedParameters(stance_knee="lock")
    with pytest.raises(InvalidParameterError, match="--stance-knee stop needs --clock phase"):
        BipedParameters(stance_knee="stop", clock="time")
    alone = BipedWalker(BipedParameters(push_off=0.3, stance_knee="stop"), 0.0)
    with pytest.raises(InvalidParameterError, match="needs --stance-knee controller"):
        alone.step_batch(np.zeros((1, 6)))
    from swingleg_pin.cli import main

    code = main(["walk", "--model", "biped", "--slope-deg", "0", "--push-off", "0.3",
                 "--stance-knee", "stop", "--clock", "time", "--no-figures",
                 "--out", str(tmp_path / "w")])  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "--stance-knee stop needs --clock phase" in err[0]
    code = main(["walk", "--model", "kneed", "--knee", "stop", "--slope-deg", "2",
                 "--stance-knee", "stop", "--no-figures", "--out", str(tmp_path / "k")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "--stance-knee applies to --model biped" in err[0]
    from swingleg_pin.walking.run import WalkCell

    assert WalkCell(model="biped", stance_knee="stop").parameters().stance_knee == "stop"
