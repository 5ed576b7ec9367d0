"""Legs from anywhere: anthropometric legs, robots reduced to one sagittal leg, limit stops.

References are independent of the loader: the full Pinocchio model of each robot with
the other joints locked (its M, C, G restricted to the chain), masses read from the
URDF text, segment parameters computed by hand from de Leva's and Winter's tables,
and finite differences.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from lxml import etree

import swingleg_pin as sl
from swingleg_pin.errors import (
    InvalidParameterError,
    MissingJointError,
    ModelFileError,
    SwingLegError,
)
from swingleg_pin.experiments.legs import dynamically_similar_stride, leg_length
from swingleg_pin.experiments.tracking import TrackingSetup, run_tracking
from swingleg_pin.forces import SelfImpactParameters
from swingleg_pin.models.robots import ROBOT_LEGS, robot_files

G = 9.81


def _full(name):
    files = robot_files(name)
    full = pin.buildModelFromUrdf(str(files.urdf))
    q_ref = pin.neutral(full)
    if files.srdf is not None:
        pin.loadReferenceConfigurations(full, str(files.srdf), False)
        q_ref = np.array(full.referenceConfigurations[ROBOT_LEGS[name].posture])
    full.gravity = pin.Motion(np.array([0.0, 0.0, -G]), np.zeros(3))
    return full, q_ref, files


def _full_state(full, q_ref, leg, q, v):
    """Full configuration and velocity: the leg's chain at (q, v), the rest locked at q_ref."""
    qf, vf = q_ref.copy(), np.zeros(full.nv)
    rows = []
    for i, name in enumerate(leg.joints.names):
        joint = full.joints[full.getJointId(name)]
        qf[joint.idx_q] = q[i]
        vf[joint.idx_v] = v[i]
        rows.append(joint.idx_v)
    return qf, vf, np.array(rows)


def _full_forward(full, q_ref, leg, q, v, tau):
    """The chain's acceleration in the full model with every other joint held still."""
    data = full.createData()
    qf, vf, rows = _full_state(full, q_ref, leg, q, v)
    m = pin.crba(full, data, qf)
    m = np.triu(m) + np.triu(m, 1).T
    h = pin.nonLinearEffects(full, data, qf, vf)
    return np.linalg.solve(m[np.ix_(rows, rows)], tau - h[rows])


ROBOT_CASES = [(robot, leg) for robot, entry in ROBOT_LEGS.items() for leg in entry.legs]


@pytest.mark.parametrize(("robot", "which"), ROBOT_CASES)
def test_every_table_entry_loads_a_sagittal_leg(robot, which):
    leg = sl.load_leg(robot, leg=which)
    hip, knee, _ = ROBOT_LEGS[robot].legs[which]
    assert leg.joints.names == (hip, knee)
    assert leg.name == f"{robot}:{which}"
    assert leg.stop is not None and leg.stop.name == "knee_stop"
    # same leg through the "robot:LEG" spelling
    assert sl.load_leg(f"{robot}:{which}").joints.names == leg.joints.names


@pytest.mark.parametrize("robot", list(ROBOT_LEGS))
def test_reduced_dynamics_equal_the_locked_full_model(robot):
    full, q_ref, _ = _full(robot)
    rng = np.random.default_rng(7)
    for which in ROBOT_LEGS[robot].legs:
        leg = sl.load_leg(robot, leg=which)
        data = full.createData()
        for _ in range(3):
            q = rng.uniform(-1.0, 1.0, leg.nq)
            v = rng.uniform(-2.0, 2.0, leg.nv)
            tau = rng.uniform(-3.0, 3.0, leg.nv)
            qf, vf, rows = _full_state(full, q_ref, leg, q, v)
            m_full = pin.crba(full, data, qf)
            m_full = np.triu(m_full) + np.triu(m_full, 1).T
            scale = max(1.0, float(np.abs(m_full[np.ix_(rows, rows)]).max()))
            np.testing.assert_allclose(
                leg.mass_matrix(q), m_full[np.ix_(rows, rows)], atol=1e-12 * scale
            )
            g_full = pin.computeGeneralizedGravity(full, data, qf)[rows]
            np.testing.assert_allclose(
                leg.gravity(q), g_full, atol=1e-10 * max(1, abs(g_full).max())
            )
            c_full = pin.computeCoriolisMatrix(full, data, qf, vf)[np.ix_(rows, rows)]
            np.testing.assert_allclose(leg.coriolis_matrix(q, v), c_full, atol=1e-10 * scale)
            a = leg.forward_dynamics(q, v, tau, layers=False)
            a_ref = _full_forward(full, q_ref, leg, q, v, tau)
            np.testing.assert_allclose(a, a_ref, rtol=1e-9, atol=1e-9 * max(1, abs(a_ref).max()))
        # derivatives: Pinocchio's on the reduced leg against central differences of the
        # locked full model's forward dynamics
        d = leg.forward_dynamics_derivatives(q, v, tau, layers=False)
        eps = 1e-6
        for j in range(leg.nv):
            e = np.zeros(leg.nv)
            e[j] = eps
            fq = (
                _full_forward(full, q_ref, leg, q + e, v, tau)
                - _full_forward(full, q_ref, leg, q - e, v, tau)
            ) / (2 * eps)
            fv = (
                _full_forward(full, q_ref, leg, q, v + e, tau)
                - _full_forward(full, q_ref, leg, q, v - e, tau)
            ) / (2 * eps)
            tol = 1e-5 * max(1.0, float(np.abs(d.da_dq).max()), float(np.abs(d.da_dv).max()))
            np.testing.assert_allclose(d.da_dq[:, j], fq, atol=tol)
            np.testing.assert_allclose(d.da_dv[:, j], fv, atol=tol)


def _urdf_leg_mass(urdf_text: str, hip: str) -> float:
    """Sum of the <mass> of every link below joint ``hip``, read from the URDF text."""
    root = etree.fromstring(urdf_text.encode())
    children: dict[str, list[str]] = {}
    start = None
    for joint in root.findall("joint"):  # not the <joint> of a <transmission>
        parent, child = joint.find("parent").get("link"), joint.find("child").get("link")
        children.setdefault(parent, []).append(child)
        if joint.get("name") == hip:
            start = child
    masses = {
        link.get("name"): float(link.find("inertial/mass").get("value"))
        for link in root.iter("link")
        if link.find("inertial/mass") is not None
    }
    total, todo, seen = 0.0, [start], set()
    while todo:
        link = todo.pop()
        if link in seen:
            continue
        seen.add(link)
        total += masses.get(link, 0.0)
        todo += children.get(link, [])
    return total


@pytest.mark.parametrize("robot", list(ROBOT_LEGS))
def test_gravity_acts_in_the_sagittal_plane(robot):
    """At the posture that puts the leg's centre of mass level with the hip, the hip's
    gravity torque is the in-plane weight times the lever, from the URDF's own masses."""
    leg = sl.load_leg(robot)
    files = robot_files(robot)
    mass = _urdf_leg_mass(files.urdf.read_text(), leg.joints.names[0])
    model, data = leg.model, leg.model.createData()
    assert sum(i.mass for i in model.inertias) == pytest.approx(mass, rel=1e-12)
    tilt = leg.mount.tilt
    np.testing.assert_allclose(model.gravity.linear[[0, 2]], [0.0, -G * math.cos(tilt)], atol=1e-12)
    # turn the hip until the centre of mass is level with the hip, in front of it
    q = np.zeros(leg.nq)
    com = pin.centerOfMass(model, data, q)
    angle = math.atan2(com[0], -com[2])  # from the downward vertical, forward positive
    sign = leg.absolute_map.matrix[0, 0]  # d theta_hip / d q_hip
    q[0] = (math.pi / 2 - angle) / sign
    com = pin.centerOfMass(model, data, q)
    assert abs(com[2]) < 1e-9 and com[0] > 0
    expected = G * math.cos(tilt) * mass * com[0]  # the weight's moment about the hip
    # the joint torque that holds it is +expected about the hip axis (forward = about -y)
    assert leg.gravity(q)[0] * sign == pytest.approx(expected, rel=1e-9)
    if robot in ("go1", "a1", "talos"):
        assert tilt == 0.0  # their reference postures keep the legs vertical


def test_a_urdf_file_is_reduced_like_the_named_robot():
    path = robot_files("solo12").urdf
    by_file = sl.load_leg(path, hip="FL_HFE", knee="FL_KFE")  # the issue's example
    by_name = sl.load_leg("solo12", leg="FL", lock="zero")
    q, v = np.array([0.3, -0.7]), np.array([0.5, 1.0])
    np.testing.assert_allclose(by_file.mass_matrix(q), by_name.mass_matrix(q), rtol=1e-12)
    np.testing.assert_allclose(by_file.gravity(q), by_name.gravity(q), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(
        by_file.coriolis_matrix(q, v), by_name.coriolis_matrix(q, v), rtol=1e-12, atol=1e-15
    )
    assert by_file.mount.tilt == 0.0 and by_name.mount.tilt == 0.0  # HAA locked at zero
    # a robot by name with a chain of one's own: the table's leg when it is the same chain
    own = sl.load_leg("solo12", hip="FL_HFE", knee="FL_KFE")
    np.testing.assert_array_equal(own.mass_matrix(q), sl.load_leg("solo12").mass_matrix(q))
    with pytest.raises(InvalidParameterError, match="name both hip= and knee="):
        sl.load_leg("solo12", hip="FL_HFE")
    # the robot's own file finds its SRDF: its reference posture, as by name
    posed = sl.load_leg(path, hip="FL_HFE", knee="FL_KFE", lock="reference")
    named = sl.load_leg("solo12")
    assert posed.mount.locked == named.mount.locked and posed.mount.tilt == 0.1
    np.testing.assert_allclose(posed.gravity(q), named.gravity(q), rtol=1e-12)


def test_lock_values_and_their_errors():
    leg = sl.load_leg("solo12", lock={"FL_HAA": 0.2})
    assert leg.mount.locked["FL_HAA"] == 0.2
    assert leg.mount.tilt == pytest.approx(0.2, abs=1e-12)
    with pytest.raises(MissingJointError, match="no joint 'FL_NOPE'"):
        sl.load_leg("solo12", lock={"FL_NOPE": 0.1})
    with pytest.raises(InvalidParameterError, match="'FL_KFE', a joint of the leg's chain"):
        sl.load_leg("solo12", lock={"FL_KFE": 0.1})
    with pytest.raises(
        InvalidParameterError, match="lock value 3 of joint 'FL_calf_joint'|outside"
    ):
        sl.load_leg("go1", leg="FR", lock={"FL_calf_joint": 3.0})
    with pytest.raises(InvalidParameterError, match="reference posture"):
        sl.load_leg("solo12", lock="sitting")
    with pytest.raises(InvalidParameterError, match="base must be 'fixed' or 'movable'"):
        sl.load_leg("solo12", base="floating")
    with pytest.raises(InvalidParameterError, match="no leg 'XX'.*FL"):
        sl.load_leg("solo12:XX")


def test_chain_axes_must_be_parallel():
    with pytest.raises(ModelFileError) as info:
        sl.load_leg(robot_files("solo12").urdf, hip="FL_HAA", knee="FL_KFE")
    text = str(info.value)
    assert "'FL_KFE'" in text and "'FL_HAA'" in text and "rad apart" in text


def test_movable_base_is_case_b():
    leg = sl.load_leg("talos", base="movable")
    assert leg.joints.hip_x == 0 and leg.joints.hip_z == 1
    m = leg.mass_matrix(np.zeros(leg.nq))
    total = sum(i.mass for i in leg.model.inertias)
    np.testing.assert_allclose(np.diag(m)[:2], [total, total], rtol=1e-12)
    g = leg.gravity(np.zeros(leg.nq))
    assert g[1] == pytest.approx(total * G, rel=1e-12)  # the hip origin carries the leg
    fixed = sl.load_leg("talos")
    q = np.array([0.2, 0.5])
    np.testing.assert_allclose(m[2:, 2:], fixed.mass_matrix(np.zeros(2)), rtol=1e-12)
    np.testing.assert_allclose(
        leg.gravity(np.r_[0.0, 0.0, q])[2:], fixed.gravity(q), rtol=1e-12, atol=1e-14
    )


def test_talos_keeps_its_ankle_and_rigid_foot():
    without = sl.load_leg("talos")
    with_ankle = sl.load_leg("talos", ankle_joint=True)
    assert with_ankle.joints.names[2] == "leg_left_5_joint"
    total = sum(i.mass for i in without.model.inertias)
    assert sum(i.mass for i in with_ankle.model.inertias) == pytest.approx(total, rel=1e-12)
    with pytest.raises(InvalidParameterError, match="no ankle"):
        sl.load_leg("solo12", ankle_joint=True)


# ------------------------------------------------------------------ limit stops
def test_limits_become_stops_at_both_ends():
    leg = sl.load_leg("go1", r=1e3)  # a gentle switch, to take finite differences
    names = [layer.name for layer in leg.layers]
    assert names[0] == "knee_stop"
    lo, hi = leg.model.lowerPositionLimit, leg.model.upperPositionLimit
    # the knee stop guards the knee's limit on the hyperextension side, the other end too
    knee = leg.joints.knee
    assert leg.stop.stop_position in (lo[knee], hi[knee])
    other_end = f"FL_calf_joint:{'upper' if leg.stop.direction < 0 else 'lower'}"
    assert other_end in names and "FL_thigh_joint:lower" in names
    assert "FL_thigh_joint:upper" in names and "urdf_damping" in names
    stops = {layer.name: layer for layer in leg.layers if isinstance(layer, sl.KneeStop)}
    v0 = np.zeros(2)
    for name, stop in stops.items():
        i, pos = stop.index, stop.stop_position
        inside = np.zeros(2)
        inside[i] = pos - stop.direction * 0.05
        beyond = np.zeros(2)
        beyond[i] = pos + stop.direction * 0.01
        assert stop.torque(inside, v0)[i] == 0.0, name
        push = stop.torque(beyond, v0)[i]
        assert -stop.direction * push > 0.0, name  # pushes back into the range
        # no adhesion: leaving fast enough that k delta + c delta_dot < 0 pulls nothing
        leaving = np.zeros(2)
        leaving[i] = -stop.direction * 10.0
        assert stop.torque(beyond, leaving)[i] == 0.0, name
        # Jacobians against central differences, engaged and approaching
        for v in (np.array([0.3, -0.2]), np.array([0.0, 0.0])):
            jq, jv = stop.jacobians(beyond, v)
            eps = 1e-7
            for j in range(2):
                e = np.zeros(2)
                e[j] = eps
                dq = (stop.torque(beyond + e, v) - stop.torque(beyond - e, v)) / (2 * eps)
                dv = (stop.torque(beyond, v + e) - stop.torque(beyond, v - e)) / (2 * eps)
                np.testing.assert_allclose(jq[:, j], dq, rtol=1e-5, atol=1e-6)
                np.testing.assert_allclose(jv[:, j], dv, rtol=1e-5, atol=1e-6)
    # through the leg's derivative interface, every layer at once
    q = np.array([hi[0] + 0.005, lo[1] - 0.004])
    v, tau = np.array([0.4, -0.3]), np.array([0.1, 0.2])
    d = leg.forward_dynamics_derivatives(q, v, tau)
    eps = 1e-7
    for j in range(2):
        e = np.zeros(2)
        e[j] = eps
        fq = (leg.forward_dynamics(q + e, v, tau) - leg.forward_dynamics(q - e, v, tau)) / (2 * eps)
        fv = (leg.forward_dynamics(q, v + e, tau) - leg.forward_dynamics(q, v - e, tau)) / (2 * eps)
        np.testing.assert_allclose(d.da_dq[:, j], fq, rtol=1e-5, atol=1e-4)
        np.testing.assert_allclose(d.da_dv[:, j], fv, rtol=1e-5, atol=1e-4)


def test_limit_stop_parameters_per_stop_and_errors():
    soft = SelfImpactParameters(stiffness=5.0, damping=0.1)
    leg = sl.load_leg("talos", limit_stops={"leg_left_3_joint:upper": soft})
    stops = {layer.name: layer for layer in leg.layers}
    assert stops["leg_left_3_joint:upper"].params == soft
    assert stops["leg_left_3_joint:lower"].params == leg.stop.params  # the knee stop's
    assert "leg_left_4_joint:lower" not in stops  # that end is the knee stop itself
    assert [la.name for la in sl.load_leg("talos", limit_stops=False).layers] == ["knee_stop"]
    with pytest.raises(InvalidParameterError, match="names no stop.*leg_left_3_joint:upper"):
        sl.load_leg("talos", limit_stops={"hip:upper": soft})
    # the built-in legs keep their single stop unless asked
    assert [la.name for la in sl.load_leg("fixed").layers] == ["knee_stop"]
    fixed = sl.load_leg("fixed", limit_stops=True)
    assert [la.name for la in fixed.layers] == ["knee_stop", "hip:lower", "hip:upper", "knee:lower"]


def test_a_limit_stop_stops_a_passive_swing():
    """Thrown toward its upper limit, a hip is caught by the limit stop and sent back; the
    overshoot stays within the energy bound ``k delta^2 / 2 <= kinetic energy + gravity's
    work``."""
    k = 2000.0
    leg = sl.load_leg("talos", knee_stop=False, k=k, c=20.0)
    upper = leg.model.upperPositionLimit[0]
    q0, v0 = np.array([upper - 0.05, 0.0]), np.array([6.0, 0.0])
    result = sl.simulate(leg, None, 0.5, q0=q0, v0=v0)
    overshoot = result.q[:, 0].max() - upper
    assert overshoot > 0.0  # it reached the stop
    weight = sum(i.mass for i in leg.model.inertias) * G * 0.5  # m g times a lever < 0.5 m
    energy = leg.kinetic_energy(q0, v0) + weight * (0.05 + 0.2)
    assert overshoot < math.sqrt(2 * energy / k)
    assert result.v[-1, 0] < 0.0 and result.q[-1, 0] < upper  # sent back into the range


def test_urdf_damping_and_friction():
    leg = sl.load_leg("go1")
    damping = next(la for la in leg.layers if la.name == "urdf_damping")
    assert damping.coefficients == (0.01, 0.01)
    np.testing.assert_allclose(damping.torque(np.zeros(2), np.array([2.0, -1.0])), [-0.02, 0.01])
    assert any("friction" in note and "0.2 N m" in note for note in leg.notes)
    overridden = sl.load_leg("go1", joint_damping=0.5)
    assert [la.name for la in overridden.layers][-1] == "joint_damping"
    assert "urdf_damping" not in [la.name for la in overridden.layers]


def test_urdf_torque_limit_works_for_robot_legs():
    setup = TrackingSetup(leg="go1", torque_limit="urdf", stride_s=0.6)
    run = run_tracking(setup)
    peaks = [c["peak_torque"] for c in run.summary["coordinates"].values()]
    limits = sl.load_leg("go1").model.effortLimit
    assert all(p <= lim + 1e-9 for p, lim in zip(peaks, limits, strict=True))


# ------------------------------------------------------------- anthropometric legs
def _hand_segments(height, mass, table, sex):
    """Segment (length, mass, com, centroidal inertia), by hand from the published tables."""
    if table == "de_leva":  # Table 4: length mm of the mean subject, %, %, transverse r %
        stature = 1741.0 if sex == "male" else 1735.0
        rows = {
            "male": {"thigh": (422.2, 14.16, 40.95, 32.9), "shank": (434.0, 4.33, 44.59, 24.9),
                     "foot": (258.1, 1.37, 44.15, 24.5)},
            "female": {"thigh": (368.5, 14.78, 36.12, 36.4), "shank": (432.3, 4.81, 44.16, 26.7),
                       "foot": (228.3, 1.29, 40.14, 27.9)},
        }[sex]  # fmt: skip
        out = {}
        for seg, (l_mm, m_pct, c_pct, r_pct) in rows.items():
            length = l_mm / stature * height
            m = m_pct / 100 * mass
            out[seg] = (length, m, c_pct / 100 * length, m * (r_pct / 100 * length) ** 2)
        return out
    rows = {"thigh": (0.245, 0.100, 0.433, 0.323), "shank": (0.246, 0.0465, 0.433, 0.302),
            "foot": (0.152, 0.0145, 0.50, 0.475)}  # fmt: skip
    return {
        seg: (f * height, mf * mass, c * f * height, mf * mass * (r * f * height) ** 2)
        for seg, (f, mf, c, r) in rows.items()
    }


SUBJECTS = [(1.75, 70.0, "male", "de_leva"), (1.62, 58.0, "female", "winter"),
            (1.68, 61.0, "female", "de_leva")]  # fmt: skip


@pytest.mark.parametrize(("height", "mass", "sex", "table"), SUBJECTS)
def test_anthropometric_leg_matches_the_table_by_hand(height, mass, sex, table):
    seg = _hand_segments(height, mass, table, sex)
    leg = sl.load_leg("anthropometric", height=height, mass=mass, sex=sex, table=table)
    (l1, m1, c1, i1), (l2, m2, c2, i2), (_, mf, cf, i_f) = seg["thigh"], seg["shank"], seg["foot"]
    # the shank carries the welded foot, pointing forward from the ankle
    ms = m2 + mf
    com2 = (m2 * np.array([0.0, -c2]) + mf * np.array([cf, -l2])) / ms  # (x, z) from the knee
    i_knee2 = i2 + m2 * c2**2 + i_f + mf * (cf**2 + l2**2)  # about the knee axis
    i_hip1 = i1 + m1 * c1**2
    l1v = np.array([0.0, -l1])
    # planar two-link mass matrix at q = 0, by hand
    m_hand = np.array(
        [
            [i_hip1 + i_knee2 + ms * (l1**2 + 2 * l1v @ com2), i_knee2 + ms * (l1v @ com2)],
            [i_knee2 + ms * (l1v @ com2), i_knee2],
        ]
    )
    np.testing.assert_allclose(leg.mass_matrix(np.zeros(2)), m_hand, rtol=1e-12)
    inertias = leg.model.inertias
    assert inertias[1].mass == pytest.approx(m1, rel=1e-12)
    assert inertias[2].mass == pytest.approx(ms, rel=1e-12)
    # gravity at q = 0: only the foot's forward lever turns the leg
    expected = ms * G * com2[0]
    sign = leg.absolute_map.matrix[0, 0]
    np.testing.assert_allclose(leg.gravity(np.zeros(2)) * sign, [expected, expected], rtol=1e-12)
    assert leg_length(leg) == pytest.approx(l1 + l2, rel=1e-12)
    # the shank's absolute angle runs knee -> ankle, not to the welded foot's toe
    np.testing.assert_allclose(leg.absolute_map.offset, [0.0, 0.0], atol=1e-15)
    with_ankle = sl.load_leg("anthropometric", height=height, mass=mass, sex=sex, table=table,
                             ankle_joint=True)  # fmt: skip
    assert with_ankle.joints.names == ("hip", "knee", "ankle")
    assert with_ankle.mass_matrix(np.zeros(3))[2, 2] == pytest.approx(i_f + mf * cf**2, rel=1e-12)


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"height": 2.6, "mass": 70.0}, "height \\(--height\\) = 2.6 m is outside 0.5-2.5 m"),
        ({"height": 0.4, "mass": 70.0}, "height"),
        ({"height": 1.7, "mass": 301.0}, "mass \\(--mass\\) = 301 kg is outside 10-300 kg"),
        ({"height": 1.7, "mass": 9.0}, "mass"),
        ({"height": 1.7, "mass": 70.0, "sex": "other"}, "sex \\(--sex\\)"),
        ({"height": 1.7, "mass": 70.0, "table": "dempster"}, "table \\(--table\\)"),
        ({"height": 1.7}, "needs the subject's mass"),
        ({"height": float("nan"), "mass": 70.0}, "height"),
    ],
)
def test_anthropometric_bad_values_are_refused(options, match):
    with pytest.raises(InvalidParameterError, match=match):
        sl.load_leg("anthropometric", **options)


def test_subject_options_are_refused_for_other_legs():
    with pytest.raises(InvalidParameterError, match="--height describes a subject"):
        TrackingSetup(leg="fixed", subject_height=1.7)


# ------------------------------------------------------------------- tracking
def test_tracking_normal_gait_on_an_anthropometric_leg():
    for case in ("A", "B"):
        run = run_tracking(
            TrackingSetup(case=case, leg="anthropometric", subject_height=1.8, subject_mass=80.0)
        )
        errors = [c["max_error"] for c in run.summary["coordinates"].values()]
        assert max(errors) < 1e-9  # compensated computed torque on the exact model
        hip = run.summary["coordinates"]["hip"]["peak_torque"]
        assert 5.0 < hip < 200.0  # N m: a human swing, not the seed leg's 0.1 kg links
    light = run_tracking(
        TrackingSetup(
            leg="anthropometric", subject_height=1.8, subject_mass=40.0, impact_compensation=False
        )  # fmt: skip
    )
    assert max(c["max_error"] for c in light.summary["coordinates"].values()) < 0.2


def test_tracking_normal_gait_on_a_robot_leg_with_a_scaled_stride():
    leg = sl.load_leg("talos")
    length, stride = dynamically_similar_stride(leg)
    assert stride == pytest.approx(1.1 * math.sqrt(length / 1.1), rel=1e-12)
    assert 0.7 < length < 0.9  # Talos's thigh and shank
    # straight leg at q = 0: the shank's angle runs knee -> the locked ankle, not the sole
    np.testing.assert_allclose(leg.absolute_map.offset, [0.0, 0.0], atol=1e-12)
    for case in ("A", "B"):
        run = run_tracking(TrackingSetup(case=case, leg="talos", stride_s=round(stride, 3)))
        assert max(c["max_error"] for c in run.summary["coordinates"].values()) < 1e-9
        assert run.summary["stop"]["activations_s"]  # the knee reached its stop at 3 deg
    uncompensated = run_tracking(
        TrackingSetup(leg="talos", stride_s=round(stride, 3), impact_compensation=False)
    )
    assert 0 < max(c["max_error"] for c in uncompensated.summary["coordinates"].values()) < 0.2


def test_cli_info_and_track_on_new_legs(tmp_path, capsys):
    from swingleg_pin.cli import main

    assert main(["info", "--leg", "anthropometric", "--height", "1.75", "--mass", "70"]) == 0
    out = capsys.readouterr().out
    assert "leg 'anthropometric'" in out and "total mass: 13.9 kg" in out
    assert main(["info", "--leg", "solo12:HR"]) == 0
    out = capsys.readouterr().out
    assert "HR_HFE" in out and "deg from vertical" in out
    code = main(["info", "--leg", "anthropometric", "--height", "3", "--mass", "70"])
    assert code != 0
    assert "--height" in capsys.readouterr().err
    code = main(["track", "--leg", "fixed", "--mass", "70", "--out", str(tmp_path / "x")])
    assert code != 0 and "--mass describes a subject" in capsys.readouterr().err
    out_dir = tmp_path / "anth"
    argv = ["track", "--leg", "anthropometric", "--height", "1.6", "--mass", "55", "--sex",
            "female", "--table", "winter", "--no-figures", "--quiet",
            "--out", str(out_dir)]  # fmt: skip
    assert main(argv) == 0
    run = sl.visualization.load_run(out_dir / "result.npz")
    assert run.leg.name == "anthropometric"
    assert sum(i.mass for i in run.leg.model.inertias) == pytest.approx(
        (0.100 + 0.0465 + 0.0145) * 55.0, rel=1e-12
    )


def test_unknown_names_are_errors():
    with pytest.raises(SwingLegError, match="not one of"):
        sl.load_leg("solo13")
    with pytest.raises(InvalidParameterError, match="unknown option"):
        sl.load_leg("solo12", height=1.7)


def test_a_sweep_over_subjects_and_robot_legs(tmp_path):
    from swingleg_pin.sweep.cells import run_chunk
    from swingleg_pin.sweep.spec import SpecError, read_spec

    spec = tmp_path / "subjects.toml"
    spec.write_text(
        'kind = "track"\n[base]\nleg = "anthropometric"\nmass = 70.0\n'
        '[grid]\nheight = [1.6, 1.8]\nsex = ["male", "female"]\n'
    )
    cells = read_spec(spec).cells()
    assert [c.setup.subject_height for c in cells] == [1.6, 1.6, 1.8, 1.8]
    assert read_spec(spec).axis_units["height"] == "m"
    rows = run_chunk("track", [(c.key, c.params, c.setup) for c in cells])
    single = run_tracking(cells[3].setup)
    assert rows[3]["hip_peak_torque"] == pytest.approx(
        single.summary["coordinates"]["hip"]["peak_torque"], rel=1e-9
    )
    spec.write_text(spec.read_text().replace("1.8]", "2.8]"))
    with pytest.raises(SpecError, match="height = 2.8.*--height"):
        read_spec(spec)
    robots = tmp_path / "robots.toml"
    robots.write_text('kind = "track"\n[grid]\nleg = ["talos", "solo12:HR"]\nstride_s = [0.6]\n')
    cells = read_spec(robots).cells()
    rows = run_chunk("track", [(c.key, c.params, c.setup) for c in cells])
    assert [r["status"] for r in rows] == ["ok", "ok"]


def test_the_generic_reduction_of_human_urdf_is_the_human_leg():
    """Two implementations, one answer: human.urdf (a Y-up file) reduced by the generic
    route with up='y' has the dynamics of the built-in human leg."""
    from swingleg_pin.models.human import human_urdf_path

    path, _ = human_urdf_path()
    generic = sl.load_leg(path, hip="right_hip_Z", knee="right_knee_Z", up="y", limit_stops=False)
    builtin = sl.load_leg("human")
    rng = np.random.default_rng(3)
    for _ in range(3):
        q, v = rng.uniform(-1, 1, 2), rng.uniform(-2, 2, 2)
        np.testing.assert_allclose(generic.mass_matrix(q), builtin.mass_matrix(q), atol=1e-12)
        np.testing.assert_allclose(generic.gravity(q), builtin.gravity(q), atol=1e-12)
        np.testing.assert_allclose(
            generic.coriolis_matrix(q, v), builtin.coriolis_matrix(q, v), atol=1e-12
        )
    np.testing.assert_array_equal(generic.absolute_map.matrix, builtin.absolute_map.matrix)
    assert generic.stop.stop_position == builtin.stop.stop_position
    assert generic.stop.direction == builtin.stop.direction
    with pytest.raises(ModelFileError, match="up='y'"):
        sl.load_leg(path, hip="right_hip_Z", knee="right_knee_Z")  # Z-up assumed: refused


def test_cli_study_and_view_take_the_new_legs(tmp_path, capsys):
    from swingleg_pin.cli import main

    out = tmp_path / "study"
    assert main(["study", "--leg", "anthropometric", "--height", "1.7", "--mass", "60",
                 "--out", str(out)]) == 0  # fmt: skip
    doc = json.loads((out / "studies.json").read_text())
    assert {"case_A_anthropometric", "case_B_anthropometric"} <= set(doc)
    html = tmp_path / "solo.html"
    assert main(["view", "--leg", "solo12:HR", "--html", str(html)]) == 0
    assert html.stat().st_size > 1e6  # the robot's meshes
    html2 = tmp_path / "subject.html"
    assert main(["view", "--leg", "anthropometric", "--height", "1.9", "--mass", "90",
                 "--html", str(html2)]) == 0  # fmt: skip
    assert main(["view", "--leg", "talos", "--height", "1.9", "--html", str(html2)]) != 0
    assert "--height describes a subject" in capsys.readouterr().err


def test_sagittal_files_with_named_joints_are_not_reduced(tmp_path):
    """Naming the hip and knee of a file that already is a sagittal leg keeps its hip-origin
    joints and its ankle, as before: only other joints make a file a full model to reduce."""
    from swingleg_pin.models import generator
    from swingleg_pin.models.anthropometry import Subject, anthropometric_spec
    from swingleg_pin.models.urdf_files import urdf_directory

    movable = sl.load_leg(urdf_directory() / "movable.urdf", hip="hip", knee="knee")
    assert movable.joints.names == ("hip_x", "hip_z", "hip", "knee") and movable.mount is None
    path = tmp_path / "subject.urdf"
    spec = anthropometric_spec(Subject(1.7, 60.0), ankle_joint=True, movable=True)
    path.write_text(generator.urdf_string(spec))
    leg = sl.load_leg(path, hip="hip", knee="knee")
    assert leg.joints.names == ("hip_x", "hip_z", "hip", "knee", "ankle") and leg.mount is None
    assert [la.name for la in leg.layers] == ["knee_stop"]  # no limit stops unless reduced


def test_cli_names_the_chain_of_a_urdf_file(tmp_path, capsys):
    """`--leg FILE --hip J --knee J` on a whole robot's URDF: reduced, run, and replayed from
    its result (the meshes resolved through the file's package:// paths)."""
    from swingleg_pin.cli import main

    urdf = str(robot_files("solo12").urdf)
    out = tmp_path / "run"
    argv = ["track", "--leg", urdf, "--hip", "FL_HFE", "--knee", "FL_KFE", "--stride-s", "0.6",
            "--quiet", "--no-figures", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    run = sl.visualization.load_run(out / "result.npz")
    assert run.leg.joints.names == ("FL_HFE", "FL_KFE")
    html = tmp_path / "replay.html"
    assert main(["view", "--result", str(out / "result.npz"), "--html", str(html)]) == 0
    assert html.stat().st_size > 1e6
    assert main(["info", "--leg", urdf, "--hip", "HR_HFE", "--knee", "HR_KFE"]) == 0
    assert "HR_KFE" in capsys.readouterr().out
    assert main(["track", "--leg", "fixed", "--hip", "hip", "--knee", "knee"]) != 0
    assert "name the joints of a URDF file" in capsys.readouterr().err
    with pytest.raises(InvalidParameterError, match="go together"):
        TrackingSetup(leg=urdf, hip_joint="FL_HFE")


@settings(max_examples=15, deadline=None)
@given(
    haa=st.floats(-0.4, 0.4),
    other=st.floats(-1.0, 1.0),
    q=st.tuples(st.floats(-2.0, 2.0), st.floats(-2.0, 2.0)),
)
def test_any_lock_posture_reduces_exactly(haa, other, q):
    """Whatever the locked joints' values (here Solo's abduction, which tilts the leg's plane,
    and another leg's knee), the reduced leg's M and G are the locked full model's."""
    lock = {"FL_HAA": haa, "FR_KFE": other}
    leg = sl.load_leg("solo12", lock=lock)
    assert leg.mount.tilt == pytest.approx(abs(haa), abs=1e-12)
    full, _, _ = _full("solo12")
    q_ref = pin.neutral(full)
    for name, value in lock.items():
        q_ref[full.joints[full.getJointId(name)].idx_q] = value
    q = np.array(q)
    qf, _, rows = _full_state(full, q_ref, leg, q, np.zeros(2))
    data = full.createData()
    m_full = pin.crba(full, data, qf)
    m_full = np.triu(m_full) + np.triu(m_full, 1).T
    np.testing.assert_allclose(leg.mass_matrix(q), m_full[np.ix_(rows, rows)], atol=1e-14)
    g_full = pin.computeGeneralizedGravity(full, data, qf)[rows]
    np.testing.assert_allclose(leg.gravity(q), g_full, atol=1e-12)


#: Each leg's shank line for the stop angle's geometry: the knee to its distal point (the
#: ankle where the leg keeps or welds one, else the foot), named by the URDF's own frames.
SHANK_ENDS = {"fixed": "foot", "human": "right_ankle_Z", "anymal": "LF_FOOT",
              "solo12": "FL_FOOT", "talos": "leg_left_5_joint"}  # fmt: skip


@pytest.mark.parametrize("name", sorted(SHANK_ENDS))
@pytest.mark.parametrize("stop_deg", [3.0, -6.0])
def test_the_stop_angle_is_the_knees_geometry_on_every_knee(name, stop_deg):
    """``stop_angle`` (hyperextension, rad) placed on the knee coordinate: at the stop's
    coordinate, the angle between the thigh's line (hip to knee) and the shank's (knee to
    its distal point) measured on Pinocchio's frames is the stop angle (1e-9 rad), on legs
    with a knee offset at their URDF's zero (ANYmal's 0.30 rad) and mirrored knees alike;
    there the stop's penetration is 0."""
    h = math.radians(stop_deg)
    leg = sl.load_leg(name, stop_angle=h)
    model, data = leg.model, leg.model.createData()
    hip = model.getJointId(leg.joints.names[leg.joints.hip])
    knee = model.getJointId(leg.joints.names[leg.joints.knee])
    q = pin.neutral(model)
    q[model.joints[knee].idx_q] = leg.stop.stop_position
    pin.framesForwardKinematics(model, data, q)
    p_hip, p_knee = data.oMi[hip].translation, data.oMi[knee].translation
    p_end = data.oMf[model.getFrameId(SHANK_ENDS[name])].translation

    def angle(a, b):  # from the downward vertical, distal end forward positive
        return math.atan2(b[0] - a[0], -(b[2] - a[2]))

    assert angle(p_knee, p_end) - angle(p_hip, p_knee) == pytest.approx(h, abs=1e-9)
    assert leg.stop.penetration(q, np.zeros(leg.nv))[0] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("name", ["solo12", "anymal", "fixed"])
def test_with_knee_stop_is_load_leg_with_that_stop_on_legs_with_limit_stops(name):
    """``with_knee_stop(leg, params, stop_angle)`` gives what ``load_leg(name,
    knee_stop=params, stop_angle=...)`` builds: the same layers in the same order (the limit
    stops that had the knee stop's parameters get the new ones), the same torques at states
    past every limit and inside the knee stop (exactly)."""
    from swingleg_pin.models.leg_layers import with_knee_stop

    params = SelfImpactParameters(stiffness=120.0, damping=4.0, sharpness=3e5, switch="exact")
    h = math.radians(-4.0)
    built = sl.load_leg(name, knee_stop=params, stop_angle=h)
    changed = with_knee_stop(sl.load_leg(name), params, stop_angle=h)
    assert [layer.name for layer in changed.layers] == [layer.name for layer in built.layers]
    for a, b in zip(changed.layers, built.layers, strict=True):
        assert getattr(a, "params", None) == getattr(b, "params", None)
    lower = np.array(built.model.lowerPositionLimit)
    upper = np.array(built.model.upperPositionLimit)
    finite = np.where(np.abs(lower) < 1e10, lower, -1.0), np.where(np.abs(upper) < 1e10, upper, 1.0)
    stop_q = pin.neutral(built.model)
    stop_q[built.stop.index] = built.stop.stop_position + built.stop.direction * 1e-3
    states = [finite[0] - 0.01, finite[1] + 0.01, stop_q]
    for q in states:
        v = np.linspace(-1.0, 1.0, built.nv)
        np.testing.assert_array_equal(changed.forward_dynamics(q, v, np.zeros(built.nv)),
                                      built.forward_dynamics(q, v, np.zeros(built.nv)))
