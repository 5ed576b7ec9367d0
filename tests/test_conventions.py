"""Sign conventions: stated in swingleg_pin.conventions, checked here on every leg."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import swingleg_pin as sl
from swingleg_pin import conventions as cv


def _foot(leg, q):
    data = leg.model.createData()
    pin.forwardKinematics(leg.model, data, q)
    return data.oMi[leg.model.njoints - 1], data


@pytest.mark.parametrize("name", ["fixed", "movable", "human"])
def test_positive_theta_moves_the_foot_forward(name):
    """theta1 > 0 swings the thigh forward; knee straight means theta2 = theta1."""
    leg = sl.load_leg(name)
    theta = np.zeros(leg.nv)
    hip, knee = leg.joints.hip, leg.joints.knee
    theta[hip] = theta[knee] = 0.3
    q = leg.from_absolute(theta)
    data = leg.model.createData()
    pin.framesForwardKinematics(leg.model, data, q)
    kid = leg.model.getJointId(leg.joints.names[knee])
    hid = leg.model.getJointId(leg.joints.names[hip])
    d = data.oMi[kid].translation - data.oMi[hid].translation
    assert d[0] > 0 and d[2] < 0  # knee ahead of and below the hip
    assert np.arctan2(d[0], -d[2]) == pytest.approx(0.3)
    assert leg.stop.penetration(q, np.zeros(leg.nv))[0] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("name", ["fixed", "movable", "human"])
def test_hyperextension_is_theta2_above_theta1(name):
    leg = sl.load_leg(name)
    theta = np.zeros(leg.nv)
    theta[leg.joints.knee] = 0.02
    q = leg.from_absolute(theta)
    delta, _ = leg.stop.penetration(q, np.zeros(leg.nv))
    assert delta == pytest.approx(0.02)
    assert leg.stop.engaged(q, np.zeros(leg.nv))


def test_inverted_upright_and_swing_down():
    leg = sl.load_leg("inverted")
    data = leg.model.createData()
    q = np.zeros(2)
    pin.framesForwardKinematics(leg.model, data, q)
    hip = data.oMi[2].translation
    foot = data.oMf[leg.model.getFrameId("foot")].translation
    np.testing.assert_allclose(hip, [0, 0, 1.0], atol=1e-12)  # theta_A = pi: upright
    np.testing.assert_allclose(foot, [0, 0, 0.0], atol=1e-12)  # theta_B = 0: hanging
    theta = np.array([np.pi - 0.2, 0.3])
    pin.framesForwardKinematics(leg.model, data, leg.from_absolute(theta))
    hip = data.oMi[2].translation
    foot = data.oMf[leg.model.getFrameId("foot")].translation
    # eq. (23): x1 = l1 sin thA, y1 = -l1 cos thA; x2 = x1 + l2 sin thB, ...
    np.testing.assert_allclose(hip[[0, 2]], [np.sin(theta[0]), -np.cos(theta[0])], atol=1e-12)
    np.testing.assert_allclose(foot[[0, 2]] - hip[[0, 2]], [np.sin(0.3), -np.cos(0.3)], atol=1e-12)


def test_clinical_round_trip():
    hip, knee = np.deg2rad(20.0), np.deg2rad(60.0)
    t1, t2 = cv.clinical_to_absolute(hip, knee)
    assert t1 == pytest.approx(hip) and t2 == pytest.approx(hip - knee)
    h2, k2 = cv.absolute_to_clinical(t1, t2)
    assert h2 == pytest.approx(hip) and k2 == pytest.approx(knee)
    assert cv.opensim_knee_angle_to_flexion(-0.5) == pytest.approx(0.5)
    # a posterior pelvis tilt carries the thigh forward; the knee angle is relative
    tilt = np.deg2rad(5.0)
    t1, t2 = cv.clinical_to_absolute(hip, knee, tilt)
    assert t1 == pytest.approx(hip + tilt) and t2 == pytest.approx(hip + tilt - knee)
    h2, k2 = cv.absolute_to_clinical(t1, t2, tilt)
    assert h2 == pytest.approx(hip) and k2 == pytest.approx(knee)


def test_force_and_matrix_maps_are_consistent(rng):
    """Power is coordinate-free: tau_q . v = tau_theta . theta_dot; M maps as a tensor."""
    leg = sl.load_leg("movable")
    amap = leg.absolute_map
    for _ in range(20):
        q, v = rng.uniform(-1, 1, 4), rng.uniform(-1, 1, 4)
        tau_theta = rng.uniform(-1, 1, 4)
        tau_q = amap.force_to_joint(tau_theta)
        assert tau_q @ v == pytest.approx(tau_theta @ amap.velocity_to_absolute(v))
        np.testing.assert_allclose(amap.force_to_absolute(tau_q), tau_theta)
        m_abs = amap.matrix_to_absolute(leg.mass_matrix(q))
        w = amap.velocity_to_absolute(v)
        assert w @ m_abs @ w == pytest.approx(v @ leg.mass_matrix(q) @ v)
        np.testing.assert_allclose(amap.from_absolute(amap.to_absolute(q)), q)
        np.testing.assert_allclose(amap.velocity_from_absolute(w), v)


def test_walker_swing_angles_from_seed000s(rng):
    """``WALKER_SWING_FROM_ABSOLUTE``: seed 000's thigh and shank angles (distal end forward
    positive, from the downward vertical) put the kneed walker's swing knee and foot where
    seed 000's geometry puts them, ``(l sin theta, -l cos theta)`` from the joint, in the
    walker's own Pinocchio model (stance leg upright on level ground)."""
    from swingleg_pin.walking.knee_stop import KneeStopWalker
    from swingleg_pin.walking.kneed import KneedParameters

    p = KneedParameters(knee="stop")
    leg = KneeStopWalker(p, 0.0).leg
    model, data = leg.model, leg.model.createData()
    knee_frame, shank_frame = model.getFrameId("knee"), model.getFrameId("swing_shank")
    for theta in rng.uniform(-0.8, 0.8, size=(5, 2)):
        psi_t, theta3 = cv.WALKER_SWING_FROM_ABSOLUTE @ theta
        q = np.array([0.0, psi_t, theta3])  # theta1 = 0: psi_t = theta2
        pin.framesForwardKinematics(model, data, q)
        hip = data.oMi[model.getJointId("hip")].translation
        knee = hip + p.thigh_length * np.array([np.sin(theta[0]), 0.0, -np.cos(theta[0])])
        np.testing.assert_allclose(data.oMf[knee_frame].translation, knee, atol=1e-12)
        # the shank's direction from the knee, along its frame's mass centre line
        R = data.oMf[shank_frame].rotation
        np.testing.assert_allclose(R @ np.array([0.0, 0.0, -1.0]),
                                   [np.sin(theta[1]), 0.0, -np.cos(theta[1])], atol=1e-12)
