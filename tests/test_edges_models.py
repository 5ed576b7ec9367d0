"""Trust at the edges, models and the Python API: physically invalid URDFs, wrong types."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import swingleg_pin as sl
from swingleg_pin.errors import InputFileError, InvalidParameterError, InvalidStateError
from swingleg_pin.models.urdf_files import urdf_directory

FIXED = (urdf_directory() / "fixed.urdf").read_text()
THIGH_MASS = '<mass value="0.1"/>'
THIGH_INERTIA = (
    '<inertia ixx="0.0025208333333333337" ixy="0.0" ixz="0.0" '
    'iyy="0.0025208333333333337" iyz="0.0" izz="0.0"/>'
)


def urdf(tmp_path, text, name="leg.urdf"):
    path = tmp_path / name
    path.write_text(text)
    return path


def first(text, old, new):
    assert old in text
    return text.replace(old, new, 1)


@pytest.mark.parametrize(
    "mass, match",
    [("-1.0", "mass must be finite and > 0 kg, got -1.0"), ("nan", "got nan"), ("0", "got 0.0")],
)
def test_bad_masses_are_refused_naming_file_and_link(tmp_path, capfd, mass, match):
    path = urdf(tmp_path, first(FIXED, THIGH_MASS, f'<mass value="{mass}"/>'))
    with pytest.raises(sl.ModelFileError, match=match) as info:
        sl.load_leg(path)
    assert str(path) in str(info.value) and "link 'thigh'" in str(info.value)
    assert "Error" not in capfd.readouterr().err  # refused before Pinocchio prints anything


def test_mass_that_is_not_a_number_is_named(tmp_path):
    path = urdf(tmp_path, first(FIXED, THIGH_MASS, '<mass value="heavy"/>'))
    with pytest.raises(sl.ModelFileError, match="link 'thigh' <mass>: value='heavy'"):
        sl.load_leg(path)


@pytest.mark.parametrize(
    "inertia, match",
    [
        ('ixx="-0.01" iyy="0.01" izz="0.01"', "not positive semi-definite"),
        ('ixx="0.01" iyy="0.01" izz="0.05"', "triangle inequality"),
        ('ixx="0.01" ixy="0.02" iyy="0.01" izz="0.01"', "not positive semi-definite"),
        ('ixx="inf" iyy="0.01" izz="0.01"', "non-finite"),
    ],
)
def test_impossible_inertias_are_refused(tmp_path, inertia, match):
    path = urdf(tmp_path, first(FIXED, THIGH_INERTIA, f"<inertia {inertia}/>"))
    with pytest.raises(sl.ModelFileError, match=match) as info:
        sl.load_leg(path)
    assert "link 'thigh'" in str(info.value)


def test_a_physical_inertia_passes(tmp_path):
    # a solid box 0.1 x 0.2 x 0.3 m of 1 kg: I = m/12 (b^2 + c^2), ...
    ixx, iyy, izz = ((0.2**2 + 0.3**2) / 12, (0.1**2 + 0.3**2) / 12, (0.1**2 + 0.2**2) / 12)
    text = first(FIXED, THIGH_INERTIA, f'<inertia ixx="{ixx}" iyy="{iyy}" izz="{izz}"/>')
    assert sl.load_leg(urdf(tmp_path, text)).nv == 2


def test_a_joint_that_moves_no_mass_is_refused(tmp_path):
    text = FIXED
    start = text.index('<link name="shank">')
    end = text.index("</link>", start) + len("</link>")
    text = text[:start] + '<link name="shank"/>' + text[end:]  # shank without inertial
    with pytest.raises(sl.ModelFileError, match="joint 'knee' moves no mass"):
        sl.load_leg(urdf(tmp_path, text))


@pytest.mark.parametrize("tilt", [1e-5, 1e-3, 0.3])
def test_tilted_axes_are_refused_naming_the_joint(tmp_path, tilt):
    axis = f'<axis xyz="{math.sin(tilt)} {-math.cos(tilt)} 0.0"/>'
    text = FIXED.replace('<axis xyz="0.0 -1.0 0.0"/>', axis, 2)
    with pytest.raises(sl.ModelFileError, match="joint 'hip'.*off the sagittal normal") as info:
        sl.load_leg(urdf(tmp_path, text))
    assert f"{tilt:.3g} rad" in str(info.value)


def test_axes_within_the_tolerance_load_with_exact_signs(tmp_path):
    tilt = 1e-8
    axis = f'<axis xyz="{math.sin(tilt)} {-math.cos(tilt)} 0.0"/>'
    leg = sl.load_leg(urdf(tmp_path, FIXED.replace('<axis xyz="0.0 -1.0 0.0"/>', axis, 2)))
    assert leg.stop.direction == 1.0


def test_missing_meshes_are_refused_at_load(tmp_path):
    mesh = '<mesh filename="meshes/thigh.stl"/>'
    text = first(FIXED, '<cylinder radius="0.025" length="0.55"/>', mesh)
    path = urdf(tmp_path, text)
    with pytest.raises(sl.ModelFileError, match="link 'thigh': visual mesh 'meshes/thigh.stl'"):
        sl.load_leg(path)
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "thigh.stl").write_text("solid empty\nendsolid empty\n")
    assert sl.load_leg(path).nv == 2  # found relative to the URDF


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/urandom"])
def test_devices_are_never_read_as_urdf(device):
    with pytest.raises(sl.ModelFileError, match=f"URDF file {device} is not a regular file"):
        sl.load_leg(device)


def test_directories_and_binary_files_are_refused(tmp_path):
    with pytest.raises(sl.ModelFileError, match="is a directory"):
        sl.load_leg(str(tmp_path) + "/")
    path = tmp_path / "leg.urdf"
    path.write_bytes(b"\x89PNG\x00\x01")
    with pytest.raises(sl.ModelFileError, match="binary"):
        sl.load_leg(path)
    assert isinstance(sl.ModelFileError("x"), sl.SwingLegError)
    assert not issubclass(InputFileError, sl.ModelFileError)


@pytest.mark.parametrize(
    "options, match",
    [
        ({"k": "abc"}, "option k must be a real number, got 'abc'"),
        ({"k": None}, "option k must be a real number, got None"),
        ({"r": "5"}, "option r must be a real number, got '5'"),
        ({"c": 1 + 2j}, "option c must be a real number"),
        ({"k": True}, "option k must be a real number, got True"),
        ({"m1": "5"}, "option m1 must be a real number, got '5'"),
        ({"l1": None}, "option l1 must be a real number"),
        ({"stop_angle": "0.1"}, "stop_angle"),
        ({"joint_damping": [1, 2, 3]}, "joint_damping must be one number or 2"),
        ({"joint_damping": "x"}, "joint_damping must be one number or 2"),
        ({"joint_damping": [0.1, -1.0]}, "joint damping"),
        ({"switch": 3}, "option switch must be a string"),
        ({"knee_stop": "yes"}, "knee_stop must be True, False or SelfImpactParameters"),
    ],
)
def test_every_option_is_a_real_number_or_refused_by_name(options, match):
    with pytest.raises(InvalidParameterError, match=match):
        sl.load_leg("fixed", **options)


def test_human_flags_are_booleans():
    with pytest.raises(InvalidParameterError, match="ankle_joint must be True or False"):
        sl.load_leg("human", ankle_joint="no")


def test_numpy_scalars_and_ints_are_real_numbers():
    leg = sl.load_leg("fixed", k=np.float32(40.0), c=np.int64(2), m1=1, stop_angle=np.array(0.01))
    assert leg.stop.params.stiffness == 40.0


@pytest.mark.parametrize(
    "call",
    [
        lambda leg, x: leg.mass_matrix(x),
        lambda leg, x: leg.gravity(x),
        lambda leg, x: leg.forward_dynamics(x, np.zeros(2), np.zeros(2)),
        lambda leg, x: leg.forward_dynamics_derivatives(x, np.zeros(2), np.zeros(2)),
        lambda leg, x: leg.inverse_dynamics(x, np.zeros(2), np.zeros(2)),
        lambda leg, x: leg.forward_dynamics(np.zeros(2), x, np.zeros(2)),
        lambda leg, x: leg.forward_dynamics_derivatives(np.zeros(2), np.zeros(2), x),
    ],
)
@pytest.mark.parametrize(
    "x, match",
    [
        (np.zeros((2, 1)), "must have shape"),
        (np.zeros(2) + 1j, "real numbers"),
        (np.array(["a", "b"]), "real numbers"),
    ],
)
def test_one_rule_for_state_vectors(call, x, match):
    leg = sl.load_leg("fixed")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no ComplexWarning on the way
        with pytest.raises(InvalidStateError, match=match):
            call(leg, x)
