"""The human leg: gravity in the sagittal plane, dynamics from the file's own numbers."""

from __future__ import annotations

import numpy as np
import pytest
import reference as ref
from conftest import random_states
from lxml import etree

import swingleg_pin as sl
from swingleg_pin.models.human import human_urdf_path


def _inertial(root, link):
    el = root.find(f"link[@name='{link}']/inertial")
    mass = float(el.find("mass").get("value"))
    xyz = [float(x) for x in el.find("origin").get("xyz").split()]
    izz = float(el.find("inertia").get("izz"))
    return mass, xyz, izz


def _joint_xyz(root, joint):
    return [float(x) for x in root.find(f"joint[@name='{joint}']/origin").get("xyz").split()]


def hand_model(side="right"):
    """Planar chain from the URDF text: file (x, y) is the sagittal (x, z)."""
    path, _ = human_urdf_path()
    root = etree.parse(str(path)).getroot()
    m1, c1, i1 = _inertial(root, f"{side}_upperleg")
    m2, c2, i2 = _inertial(root, f"{side}_lowerleg")
    m3, c3, i3 = _inertial(root, f"{side}_foot")
    knee = _joint_xyz(root, f"{side}_knee_Z")
    ankle = _joint_xyz(root, f"{side}_ankle_Z")
    joints = [(0.0, 0.0), (knee[0], knee[1])]
    bodies = [
        (0, m1, (c1[0], c1[1]), i1),
        (1, m2, (c2[0], c2[1]), i2),
        (1, m3, (ankle[0] + c3[0], ankle[1] + c3[1]), i3),
    ]
    return joints, bodies


@pytest.fixture(scope="module")
def human():
    return sl.load_leg("human")


def test_gravity_is_in_the_sagittal_plane(human):
    """A careless fixed-base load gives G = 0; ours gives the hand-computed torque."""
    joints, bodies = hand_model()
    q = np.array([0.5, 0.8])
    th = human.to_absolute(q)
    _, _, g_hand = ref.planar_chain(th, np.zeros(2), joints, bodies)
    g = human.gravity(q)
    assert abs(g[0]) > 10.0  # N m: a 13.7 kg leg flexed by 0.5 rad
    np.testing.assert_allclose(human.absolute_map.force_to_absolute(g), g_hand, atol=1e-10)


def test_dynamics_equal_hand_computation(human, rng):
    joints, bodies = hand_model()
    amap = human.absolute_map
    for q, v, a in random_states(rng, 2, spread=1.0):
        q = np.clip(q, human.model.lowerPositionLimit, human.model.upperPositionLimit)
        th, dth, ddth = amap.to_absolute(q), amap.matrix @ v, amap.matrix @ a
        M, cv, G = ref.planar_chain(th, dth, joints, bodies)
        Mp, Cp, Gp = human.absolute_dynamics(q, v)
        np.testing.assert_allclose(Mp, M, atol=1e-10)
        np.testing.assert_allclose(Cp @ dth, cv, atol=1e-10)
        np.testing.assert_allclose(Gp, G, atol=1e-10)
        tau = human.inverse_dynamics(q, v, a, layers=False)
        np.testing.assert_allclose(tau, amap.force_to_joint(M @ ddth + cv + G), atol=1e-9)


def test_mass_is_thigh_shank_and_foot(human):
    _, bodies = hand_model()
    assert sum(i.mass for i in human.model.inertias) == pytest.approx(sum(b[1] for b in bodies))


def test_knee_sign_and_stop_from_urdf_limit(human):
    """The file's knee angle is positive in flexion; its lower limit 0 is the stop."""
    stop = human.stop
    assert stop is not None and stop.direction == -1.0 and stop.stop_position == 0.0
    th = human.to_absolute([0.2, 0.5])  # knee flexed 0.5 rad: shank behind the thigh
    assert th[1] == pytest.approx(0.2 - 0.5)
    assert human.layer_torque([0.0, -0.01], [0.0, 0.0])[1] > 0  # pushes back into flexion
    assert human.layer_torque([0.0, 0.01], [0.0, 0.0])[1] == 0.0


def test_movable_and_ankle_variants():
    leg = sl.load_leg("human", movable=True, ankle_joint=True)
    assert leg.joints.names[:2] == ("hip_x", "hip_z") and leg.nv == 5
    assert leg.joints.ankle == 4
    g = leg.gravity(np.zeros(5))
    assert g[1] == pytest.approx(sum(i.mass for i in leg.model.inertias) * 9.81)
    left = sl.load_leg("human", side="left")
    np.testing.assert_allclose(
        left.gravity([0.3, 0.2]), sl.load_leg("human").gravity([0.3, 0.2]), rtol=0.2
    )


def test_human_geometry_loads():
    leg = sl.load_leg("human")
    visual, collision = leg.geometry()
    assert visual.ngeoms >= 3
