"""``gait_reference`` against its definition, written out by hand on a cycle with every channel.

The cycle's channels are single harmonics of known amplitude and phase (hip and knee flexion,
the pelvis's forward and vertical oscillation, its tilt, the ankle's dorsiflexion), so each
target is a closed form: ``theta1 = hip + tilt``, ``theta2 = theta1 - knee``, ``theta3 =
theta2 + dorsiflexion``, ``q = S^-1 (theta - o)`` with the leg's absolute map (its signs and
offsets, tested against Pinocchio's frames in test_conventions), the moving hip at ``speed t +
forward`` and ``up``; the cycle fraction at time ``t`` is ``start_fraction + t / stride``.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import swingleg_pin as sl
from swingleg_pin.errors import GaitDataError, InvalidParameterError
from swingleg_pin.reference.fourier import FourierSeries
from swingleg_pin.reference.gait import ClinicalGait, gait_reference

TAU = 2.0 * math.pi

#: (mean, cos, sin) of each channel's first harmonic over the cycle fraction (rad or m).
HIP, KNEE = (0.10, 0.30, -0.05), (0.35, -0.20, 0.25)
FORWARD, UP = (0.0, 0.012, 0.004), (0.0, -0.008, 0.015)
TILT, DORSI = (0.04, 0.01, -0.02), (-0.03, 0.06, 0.09)


def _series(*channels: tuple[float, float, float]) -> FourierSeries:
    rows = np.array(channels)
    return FourierSeries(1.0, rows[:, 0], rows[:, 1:2], rows[:, 2:3])


def _value(channel: tuple[float, float, float], s: np.ndarray, derivative: int = 0) -> np.ndarray:
    """A channel and its derivatives along the cycle fraction ``s`` (per unit fraction)."""
    mean, c, d = channel
    if derivative == 0:
        return mean + c * np.cos(TAU * s) + d * np.sin(TAU * s)
    if derivative == 1:
        return TAU * (-c * np.sin(TAU * s) + d * np.cos(TAU * s))
    return -(TAU**2) * (c * np.cos(TAU * s) + d * np.sin(TAU * s))


def _gait(pelvis: bool = True, tilt: bool = True, ankle: bool = True) -> ClinicalGait:
    return ClinicalGait(
        _series(HIP, KNEE),
        pelvis=_series(FORWARD, UP) if pelvis else None,
        pelvis_tilt=_series(TILT) if tilt else None,
        ankle=_series(DORSI) if ankle else None,
    )


def _absolute_targets(s: np.ndarray, derivative: int, tilt: bool, ankle: bool) -> np.ndarray:
    """``(theta1, theta2, theta3)`` of the definition at fractions ``s``, (3, len(s))."""
    th1 = _value(HIP, s, derivative) + (_value(TILT, s, derivative) if tilt else 0.0)
    th2 = th1 - _value(KNEE, s, derivative)
    th3 = th2 + (_value(DORSI, s, derivative) if ankle else 0.0)
    return np.array([th1, th2, th3])


STRIDE, START, SPEED = 1.3, 0.2, 1.25
TIMES = np.linspace(0.0, 2.0, 9)


@pytest.mark.parametrize(
    ("name", "options", "tilt", "ankle"),
    [
        ("human", {"ankle_joint": True}, True, True),  # an ankle, a negative knee sign
        ("human", {"ankle_joint": True}, True, False),  # an ankle without data: held at 0
        ("anymal", {}, False, False),  # offsets at the URDF's zero, mirrored signs
        ("talos", {}, True, False),
        ("fixed", {}, False, False),
    ],
)
def test_rotational_targets_are_the_definition(name, options, tilt, ankle) -> None:
    """Positions, rates and accelerations of the hip, knee (and ankle) targets equal the
    mapping written by hand, on legs with an ankle, with URDF offsets, and mirrored (1e-12)."""
    leg = sl.load_leg(name, **options)
    ref = gait_reference(leg, _gait(tilt=tilt, ankle=ankle), stride_s=STRIDE, strides=2.0,
                         speed=SPEED, start_fraction=START)  # fmt: skip
    j = leg.joints
    rot = [i for i in (j.hip, j.knee, j.ankle) if i is not None]
    S = leg.absolute_map.matrix[np.ix_(rot, rot)]
    o = leg.absolute_map.offset[rot]
    s = START + TIMES / STRIDE
    q, v, a = ref.sample(TIMES)
    for k, got in enumerate((q, v, a)):
        theta = _absolute_targets(s, k, tilt, ankle)[: len(rot)] / STRIDE**k
        # S q + o = theta for positions; rates and accelerations carry no offset
        want = np.linalg.solve(S, theta - (o[:, None] if k == 0 else 0.0))
        np.testing.assert_allclose(got[:, rot].T, want, atol=1e-12)
    others = [i for i in range(leg.nv) if i not in rot]
    assert np.all(q[:, others] == 0.0)
    assert ref.duration == pytest.approx(2.0 * STRIDE, abs=1e-15)
    assert ref.names == leg.joints.names
    # one time at a time gives the same as the samples
    for t, row in zip(TIMES, q, strict=True):
        np.testing.assert_allclose(ref.evaluate(float(t))[0], row, atol=1e-15)


def test_an_offset_enters_the_positions_only() -> None:
    """ANYmal's knee offset (0.30 rad at its URDF's zero) moves the knee's target coordinate
    by ``-o / s_knee`` against a leg without it: the same gait on the same map without the
    offset differs by exactly that constant."""
    leg = sl.load_leg("anymal")
    o = leg.absolute_map.offset
    assert abs(o[leg.joints.knee] - o[leg.joints.hip]) > 0.1  # the offset this test needs
    ref = gait_reference(leg, _gait(pelvis=False, tilt=False, ankle=False), stride_s=STRIDE)
    q0 = ref.sample(np.array([0.0]))[0][0]
    S = leg.absolute_map.matrix
    theta = S @ q0 + o
    assert theta[leg.joints.hip] == pytest.approx(_value(HIP, np.array(0.0)), abs=1e-12)
    want2 = _value(HIP, np.array(0.0)) - _value(KNEE, np.array(0.0))
    assert theta[leg.joints.knee] == pytest.approx(want2, abs=1e-12)


def test_the_moving_hip_follows_speed_and_the_pelvis() -> None:
    """Case B's hip origin: ``x = speed t + forward(s)``, ``z = up(s)`` (the forward and
    vertical channels not swapped), rates ``speed + forward'(s) / stride``; the angles
    mapped as on a fixed hip."""
    leg = sl.load_leg("movable")
    j = leg.joints
    ref = gait_reference(leg, _gait(tilt=False, ankle=False), stride_s=STRIDE, strides=1.5,
                         speed=SPEED, start_fraction=START)  # fmt: skip
    s = START + TIMES / STRIDE
    q, v, a = ref.sample(TIMES)
    np.testing.assert_allclose(q[:, j.hip_x], SPEED * TIMES + _value(FORWARD, s), atol=1e-12)
    np.testing.assert_allclose(q[:, j.hip_z], _value(UP, s), atol=1e-12)
    np.testing.assert_allclose(v[:, j.hip_x], SPEED + _value(FORWARD, s, 1) / STRIDE, atol=1e-12)
    np.testing.assert_allclose(v[:, j.hip_z], _value(UP, s, 1) / STRIDE, atol=1e-12)
    np.testing.assert_allclose(a[:, j.hip_x], _value(FORWARD, s, 2) / STRIDE**2, atol=1e-11)
    theta = _absolute_targets(s, 0, False, False)
    np.testing.assert_allclose(q[:, j.hip], theta[0], atol=1e-12)
    np.testing.assert_allclose(q[:, j.hip] + q[:, j.knee], theta[1], atol=1e-12)
    assert ref.duration == pytest.approx(1.5 * STRIDE, abs=1e-15)
    # one coordinate alone keeps its drift and the run's length
    x = ref.coordinate(j.hip_x)
    assert x.names == ("hip_x",) and x.duration == ref.duration
    np.testing.assert_allclose(x.sample(TIMES)[0][:, 0], q[:, j.hip_x], atol=1e-15)
    np.testing.assert_allclose(x.sample(TIMES)[1][:, 0], v[:, j.hip_x], atol=1e-15)
    np.testing.assert_allclose(x.evaluate(0.7)[1], ref.evaluate(0.7)[1][[j.hip_x]], atol=1e-15)


def test_no_pelvis_data_holds_the_hip_at_its_height_and_the_defaults() -> None:
    """A cycle without pelvis data moves the hip at ``speed`` alone, ``z = 0``; the defaults
    are one stride from heel strike (fraction 0)."""
    leg = sl.load_leg("movable")
    ref = gait_reference(leg, _gait(pelvis=False, tilt=False, ankle=False), stride_s=STRIDE)
    assert ref.duration == pytest.approx(STRIDE, abs=1e-15)
    q, v, _ = ref.sample(TIMES)
    np.testing.assert_allclose(q[:, 1], 0.0, atol=1e-15)
    s = TIMES / STRIDE
    np.testing.assert_allclose(q[:, 2], _value(HIP, s), atol=1e-12)
    assert np.all(v[:, 0] == pytest.approx(v[0, 0]))  # constant forward speed


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"stride_s": 0.0}, "stride duration (s) must be a finite number > 0, got 0.0"),
        ({"strides": -1.0}, "number of strides must be a finite number > 0, got -1.0"),
        ({"speed": math.inf}, "walking speed (m/s) must be a finite number, got inf"),
        ({"start_fraction": math.nan},
         "start fraction of the gait cycle must be a finite number, got nan"),
    ],
)  # fmt: skip
def test_bad_arguments_get_their_whole_message(kwargs, message) -> None:
    with pytest.raises(InvalidParameterError) as info:
        gait_reference(sl.load_leg("fixed"), _gait(), **kwargs)
    assert str(info.value) == message


def test_a_leg_without_a_knee_is_refused_by_name() -> None:
    leg = sl.load_leg("fixed")
    kneeless = type(leg.joints)(**{**leg.joints.__dict__, "knee": None})
    with pytest.raises(GaitDataError) as info:
        gait_reference(dataclasses.replace(leg, joints=kneeless), _gait())
    assert str(info.value) == "leg 'fixed' has no knee: a gait reference needs hip and knee"
