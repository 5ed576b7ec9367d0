"""models/leg_layers.py by definition (issue 31): which layers ``with_knee_stop`` replaces and
keeps, what ``load_leg``'s limit stops are made of, and every refusal's message."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import swingleg_pin as sl
from swingleg_pin.errors import InvalidParameterError
from swingleg_pin.forces import LimitStop, SelfImpactParameters, ViscousDamping
from swingleg_pin.models.leg_layers import NO_LIMIT_RAD, with_knee_stop

FIXED_URDF = Path(__file__).parents[1] / "urdf" / "fixed.urdf"


def _turned_fixed_urdf() -> str:
    """fixed.urdf with its hip frame turned 0.2 rad and its knee frame 0.1 rad at zero (both
    of the leg's offsets nonzero)."""
    text = FIXED_URDF.read_text()
    for child, xyz, rpy in (("thigh", "0.0 0.0 0.0", "0.0 0.2 0.0"),
                            ("shank", "0.0 0.0 -0.55", "0.0 0.1 0.0")):  # fmt: skip
        origin = f'<child link="{child}"/>\n    <origin xyz="{xyz}" rpy="0.0 -0.0 0.0"/>'
        assert origin in text
        text = text.replace(origin, origin.replace('rpy="0.0 -0.0 0.0"', f'rpy="{rpy}"'))
    return text


def _links_at_the_stop(leg) -> tuple[float, float, np.ndarray]:
    """The thigh's (hip to knee) and shank's (knee to foot) angles from the downward vertical,
    distal end forward positive (rad), from Pinocchio's frames at the knee stop's coordinate,
    and that configuration."""
    model, data = leg.model, leg.model.createData()
    q = pin.neutral(model)
    q[model.joints[model.getJointId("knee")].idx_q] = leg.stop.stop_position
    pin.framesForwardKinematics(model, data, q)
    a = data.oMi[model.getJointId("hip")].translation
    b = data.oMi[model.getJointId("knee")].translation
    c = data.oMf[model.getFrameId("foot")].translation
    return math.atan2(b[0] - a[0], -(b[2] - a[2])), math.atan2(c[0] - b[0], -(c[2] - b[2])), q


def test_with_knee_stop_replaces_the_stop_and_its_twins_and_keeps_the_rest() -> None:
    """The knee stop is replaced (its name, index and direction kept; moved only when a stop
    angle is given); limit stops with the knee stop's law follow it, those with their own law
    and other layers are kept as they are, in their order."""
    own = SelfImpactParameters(stiffness=7.0, damping=0.2)
    leg = sl.load_leg("fixed", limit_stops={"hip:upper": own}, joint_damping=0.3)
    names = [layer.name for layer in leg.layers]
    new = SelfImpactParameters(stiffness=99.0, damping=1.0, sharpness=2e5)
    changed = with_knee_stop(leg, new)
    assert [layer.name for layer in changed.layers] == names
    by_name = {layer.name: layer for layer in changed.layers}
    old = {layer.name: layer for layer in leg.layers}
    stop = by_name["knee_stop"]
    assert stop.params == new and stop.name == leg.stop.name == "knee_stop"
    assert (stop.index, stop.direction) == (leg.stop.index, leg.stop.direction)
    assert stop.stop_position == leg.stop.stop_position and changed.stop is stop
    assert by_name["hip:lower"].params == new and by_name["knee:lower"].params == new
    assert isinstance(by_name["hip:lower"], LimitStop)
    assert by_name["hip:upper"] is old["hip:upper"] and by_name["hip:upper"].params == own
    damping = [layer for layer in changed.layers if isinstance(layer, ViscousDamping)]
    assert damping and damping[0] is next(la for la in leg.layers if isinstance(la, ViscousDamping))
    assert leg.stop.params == SelfImpactParameters()  # the original leg is unchanged
    # a stop angle moves the stop by the knee's geometry (the fixed leg: q = -h)
    moved = with_knee_stop(leg, new, stop_angle=math.radians(3.0))
    offset = leg.absolute_map.offset[leg.joints.knee] - leg.absolute_map.offset[leg.joints.hip]
    assert moved.stop.stop_position == pytest.approx(
        leg.stop.direction * (math.radians(3.0) - offset), abs=1e-15
    )


def test_with_knee_stop_refuses_a_leg_without_a_stop_and_a_bad_angle() -> None:
    bare = sl.load_leg("fixed", knee_stop=False)
    with pytest.raises(InvalidParameterError) as err:
        with_knee_stop(bare, SelfImpactParameters())
    assert str(err.value) == "leg 'fixed' has no knee stop to set"
    with pytest.raises(InvalidParameterError) as err:
        with_knee_stop(sl.load_leg("fixed"), SelfImpactParameters(), stop_angle=math.nan)
    assert str(err.value) == "stop angle (rad) must be a finite number, got nan"


def test_limit_stops_are_made_of_the_finite_limits() -> None:
    """One stop per finite URDF limit (a limit at NO_LIMIT_RAD or beyond is none), each at the
    limit and pushing back into the range, named joint:end; the knee's own end is the knee
    stop."""
    leg = sl.load_leg("fixed", limit_stops=True)
    model = leg.model
    stops = [la for la in leg.layers if isinstance(la, LimitStop)]
    assert [s.name for s in stops] == ["hip:lower", "hip:upper", "knee:lower"]
    for s in stops:
        joint, end = s.name.split(":")
        iq = model.joints[model.getJointId(joint)].idx_q
        limit = model.lowerPositionLimit[iq] if end == "lower" else model.upperPositionLimit[iq]
        assert s.stop_position == float(limit) and s.direction == (-1.0 if end == "lower" else 1.0)
        assert s.index == leg.joints.names.index(joint) and s.params == leg.stop.params
    # a limit pushed out to "no limit" gets no stop
    wide = sl.load_leg("fixed")
    iq = wide.model.joints[wide.model.getJointId("hip")].idx_q
    wide.model.upperPositionLimit[iq] = NO_LIMIT_RAD
    from swingleg_pin.models.leg_layers import _limit_stops

    names = [s.name for s in _limit_stops(wide, wide.stop, True, wide.stop.params)]
    assert names == ["hip:lower", "knee:lower"]


@pytest.mark.parametrize(
    "option, message",
    [
        ("yes", "load_leg option limit_stops must be True, False or a dict {stop name: "
                "SelfImpactParameters}, got 'yes'"),
        ({"hip:lower": 3.0}, "load_leg option limit_stops['hip:lower'] must be "
                             "SelfImpactParameters, got 3.0"),
        ({"ankle:upper": SelfImpactParameters()}, "load_leg option limit_stops names no stop of "
         "leg 'fixed': ['ankle:upper']; its limit stops: ['hip:lower', 'hip:upper', 'knee:lower']"),
    ],
)  # fmt: skip
def test_limit_stop_options_are_checked(option, message) -> None:
    with pytest.raises(InvalidParameterError) as err:
        sl.load_leg("fixed", limit_stops=option)
    assert str(err.value) == message


def test_the_stop_law_from_load_legs_scalar_options() -> None:
    leg = sl.load_leg("fixed", k=50.0, c=3.0, r=2e5, r_force=1e3, switch="exact")
    assert leg.stop.params == SelfImpactParameters(50.0, 3.0, 2e5, 1e3, "exact")
    assert sl.load_leg("fixed").stop.params == SelfImpactParameters()
    law = SelfImpactParameters(stiffness=11.0)
    assert sl.load_leg("fixed", knee_stop=law, k=99.0).stop.params is law  # the object wins


def test_install_layers_directly_its_defaults_and_messages() -> None:
    """``install_layers`` as ``load_leg`` calls it: no limit stops unless asked (a reduced
    robot's loader asks), the knee stop's angle checked with its whole message, and a leg
    without a knee refused when any stop option (``stop_angle`` alone too) is given."""
    import dataclasses

    from swingleg_pin.models.leg_layers import install_layers

    leg = sl.load_leg("anymal")
    signs = {leg.joints.hip: 1.0, leg.joints.knee: leg.stop.direction}
    install_layers(leg, signs, {})
    assert [type(la).__name__ for la in leg.layers] == ["KneeStop"]
    install_layers(leg, signs, {}, default_limit_stops=True)
    assert "LimitStop" in [type(la).__name__ for la in leg.layers]
    with pytest.raises(InvalidParameterError) as info:
        install_layers(leg, signs, {"stop_angle": "0.1"})
    assert str(info.value) == "load_leg option stop_angle (rad) must be a real number, got '0.1'"
    kneeless = dataclasses.replace(leg, joints=dataclasses.replace(leg.joints, knee=None))
    for options in ({"stop_angle": 0.1}, {"k": 10.0}):
        with pytest.raises(InvalidParameterError) as info:
            install_layers(kneeless, signs, options)
        assert str(info.value) == f"leg {leg.name!r} has no knee, so no knee stop to configure"
    install_layers(kneeless, signs, {"joint_damping": 0.2})
    assert [type(la).__name__ for la in kneeless.layers] == ["ViscousDamping"]


@pytest.mark.parametrize("stop_deg", [2.0, -5.0])
def test_the_stop_angle_on_a_leg_whose_zero_pose_is_turned_at_hip_and_knee(tmp_path, stop_deg):
    """A URDF whose hip frame is turned 0.2 rad and knee frame 0.1 rad at zero (both
    offsets nonzero, unlike the built-in legs' hips): at the stop's coordinate the angle
    between the thigh's line (hip to knee) and the shank's (knee to foot), from Pinocchio's
    frames, is the stop angle (1e-9 rad)."""
    path = tmp_path / "turned.urdf"
    path.write_text(_turned_fixed_urdf())
    h = math.radians(stop_deg)
    leg = sl.load_leg(str(path), stop_angle=h)
    o = leg.absolute_map.offset
    assert abs(o[leg.joints.hip]) > 0.1 and abs(o[leg.joints.knee] - o[leg.joints.hip]) > 0.05
    thigh, shank, q = _links_at_the_stop(leg)
    assert shank - thigh == pytest.approx(h, abs=1e-9)
    assert leg.stop.penetration(q, np.zeros(leg.nv))[0] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize(
    ("name", "stops"),
    [
        ("solo12", ["knee_stop", "FL_HFE:lower", "FL_HFE:upper", "FL_KFE:upper"]),
        ("fixed", ["knee_stop", "hip:lower", "hip:upper", "knee:lower"]),
    ],
)
def test_every_limit_but_the_knee_stops_own_end_is_a_stop(name, stops) -> None:
    """The knee stop takes its own end of the knee's range, whichever it is (the lower one on
    Solo's mirrored knee, listed first; the upper on the fixed leg's), and the knee's other
    end is still a limit stop."""
    leg = sl.load_leg(name, limit_stops=True)
    assert [layer.name for layer in leg.layers] == stops


def test_a_joint_limited_on_one_side_has_that_sides_stop(tmp_path) -> None:
    """A hip whose lower limit is "none" (beyond NO_LIMIT_RAD) keeps its upper limit's stop:
    the ends are taken one by one."""
    text = FIXED_URDF.read_text()
    hip = 'lower="-1.5707963267948966" upper="1.5707963267948966"'
    assert text.count(hip) == 1
    path = tmp_path / "one_sided.urdf"
    path.write_text(text.replace(hip, 'lower="-1e12" upper="1.5707963267948966"'))
    leg = sl.load_leg(str(path), limit_stops=True)
    assert [layer.name for layer in leg.layers] == ["knee_stop", "hip:upper", "knee:lower"]


def test_a_knee_without_a_limit_stops_at_the_straight_knee(tmp_path) -> None:
    """A knee whose URDF limits are "none" (beyond NO_LIMIT_RAD): its stop is where the shank
    lines up with the thigh, on a leg turned 0.2 rad at the hip and 0.1 rad at the knee (the
    frames' angle between the two lines there is 0, 1e-12 rad)."""
    text = _turned_fixed_urdf()
    knee_limit = 'lower="-3.141592653589793" upper="0.0"'
    assert text.count(knee_limit) == 1
    path = tmp_path / "free_knee.urdf"
    path.write_text(text.replace(knee_limit, 'lower="-1e12" upper="1e12"'))
    leg = sl.load_leg(str(path))
    thigh, shank, _ = _links_at_the_stop(leg)
    assert shank - thigh == pytest.approx(0.0, abs=1e-12)
    assert abs(leg.stop.stop_position) > 0.05  # not the joint's zero: the turned knee's


def test_a_negative_joint_damping_is_refused_whole() -> None:
    with pytest.raises(InvalidParameterError) as err:
        sl.load_leg("fixed", joint_damping=[0.1, -1.0])
    assert str(err.value) == (
        "joint damping (load_leg option joint_damping, N m s/rad) must be a finite number "
        ">= 0, got -1.0"
    )
