"""Generator, loader and bad-input errors."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import swingleg_pin as sl
from swingleg_pin.models import generator
from swingleg_pin.models.urdf_files import urdf_directory

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("name", generator.GENERATED_LEGS)
def test_committed_urdfs_are_generator_output(name):
    committed = (ROOT / "urdf" / f"{name}.urdf").read_text()
    assert committed == generator.urdf_string(generator.builtin_spec(name))


def test_generator_check_command():
    out = subprocess.run(
        [
            sys.executable,
            str(ROOT / "scripts" / "generate_urdfs.py"),
            "--check",
            "--out",
            str(ROOT / "urdf"),
        ],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stderr


def test_installed_urdf_directory_has_the_files():
    assert (urdf_directory() / "fixed.urdf").exists()


def test_table1_defaults():
    leg = sl.load_leg("fixed")
    masses = [i.mass for i in leg.model.inertias][1:]
    assert masses == pytest.approx([0.1, 0.1])
    p = leg.stop.params
    assert (p.stiffness, p.damping, p.sharpness) == (42.0, 2.4, 1.0e6)
    inv = sl.load_leg("inverted")
    assert [i.mass for i in inv.model.inertias][1:] == pytest.approx([2.0, 2.0])
    assert inv.stop is None


def test_overrides_regenerate_the_leg(rng):
    import reference as ref

    p = {"m1": 7.0, "l1": 0.4, "m2": 3.0, "l2": 0.45}
    leg = sl.load_leg("fixed", **p)
    for _ in range(10):
        q, v = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2)
        M, C, G = ref.case_a(leg.to_absolute(q), leg.absolute_map.matrix @ v, **p)
        Mp, _, Gp = leg.absolute_dynamics(q, v)
        np.testing.assert_allclose(Mp, M, atol=1e-12)
        np.testing.assert_allclose(Gp, G, atol=1e-12)


def test_user_urdf_three_links(tmp_path):
    spec = generator.LegSpec(
        "three",
        links=(
            generator.LinkSpec.uniform_rod("thigh", 7.0, 0.42),
            generator.LinkSpec.uniform_rod("shank", 3.2, 0.43),
            generator.LinkSpec("foot", 0.2, 1.0, 0.1, 0.004),
        ),
        joints=(
            generator.JointSpec("hip", -1.5, 1.5),
            generator.JointSpec("knee", -2.5, 0.0),
            generator.JointSpec("ankle", -1.0, 1.0),
        ),
        tip="toe",
    )
    path = tmp_path / "three.urdf"
    path.write_text(generator.urdf_string(spec))
    leg = sl.load_leg(path)
    assert leg.joints.ankle == 2 and leg.joints.knee == 1 and leg.nv == 3
    assert leg.stop is not None and leg.stop.stop_position == 0.0


def test_duplicate_names_refused():
    with pytest.raises(sl.InvalidParameterError, match="link names not unique"):
        generator.LegSpec(
            "x",
            (generator.LinkSpec.uniform_rod("foot", 1.0, 0.2),),
            (generator.JointSpec("hip", -1, 1),),
        )


def test_stop_angle_override():
    leg = sl.load_leg("fixed", stop_angle=np.deg2rad(5.0))
    assert leg.stop.stop_position == pytest.approx(np.deg2rad(5.0))
    human = sl.load_leg("human", stop_angle=np.deg2rad(5.0))
    assert human.stop.stop_position == pytest.approx(-np.deg2rad(5.0))
    assert sl.load_leg("fixed", knee_stop=False).layers == []


def _write(tmp_path, text, name="leg.urdf"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_bad_files(tmp_path):
    with pytest.raises(sl.UnknownModelError, match="unknown leg 'fixd'"):
        sl.load_leg("fixd")
    with pytest.raises(sl.LegFileNotFoundError, match="nothere.urdf"):
        sl.load_leg(tmp_path / "nothere.urdf")
    bad = _write(tmp_path, "<robot name='x'><link name='a'>")
    with pytest.raises(sl.ModelFileError, match=r"leg.urdf: malformed URDF"):
        sl.load_leg(bad)
    notrobot = _write(tmp_path, "<sdf/>", "sdf.urdf")
    with pytest.raises(sl.ModelFileError, match="not a URDF"):
        sl.load_leg(notrobot)
    text = generator.urdf_string(generator.seed000_spec())
    noknee = _write(tmp_path, text.replace('name="knee"', 'name="elbow"'), "noknee.urdf")
    with pytest.raises(sl.MissingJointError, match=r"noknee.urdf: no knee joint.*elbow"):
        sl.load_leg(noknee)
    sl.load_leg(noknee, knee="elbow")  # naming it works
    with pytest.raises(sl.MissingJointError, match="no joint named 'shin'"):
        sl.load_leg(noknee, knee="shin")
    tilted = _write(
        tmp_path,
        text.replace('<axis xyz="0.0 -1.0 0.0"/>', '<axis xyz="1.0 0.0 0.0"/>', 1),
        "tilted.urdf",
    )
    with pytest.raises(sl.ModelFileError, match=r"tilted.urdf: joint 'hip' turns about"):
        sl.load_leg(tilted)
    cont = _write(tmp_path, text.replace('type="revolute"', 'type="continuous"', 1), "c.urdf")
    with pytest.raises(sl.ModelFileError, match="continuous"):
        sl.load_leg(cont)


def test_bad_overrides_and_parameters():
    with pytest.raises(sl.InvalidParameterError, match="unknown option"):
        sl.load_leg("fixed", mass=3.0)
    with pytest.raises(sl.InvalidParameterError, match="mass of link 'thigh'"):
        sl.load_leg("fixed", m1=0.0)
    with pytest.raises(sl.InvalidParameterError, match="length of link 'shank'"):
        sl.load_leg("fixed", l2=-0.5)
    with pytest.raises(sl.InvalidParameterError, match="no knee"):
        sl.load_leg("inverted", k=10.0)
    with pytest.raises(sl.InvalidParameterError, match="side"):
        sl.load_leg("human", side="middle")
    with pytest.raises(sl.InvalidParameterError, match="joint damping"):
        sl.load_leg("fixed", joint_damping=-1.0)


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda leg: leg.mass_matrix([0.1]), r"fixed: configuration q must have shape \(2,\)"),
        (lambda leg: leg.gravity([0.1, np.nan]), "configuration q is not finite at 'knee'"),
        (
            lambda leg: leg.forward_dynamics([0, 0], [np.inf, 0], [0, 0]),
            "velocity v is not finite at 'hip'",
        ),
        (
            lambda leg: leg.forward_dynamics([0, 0], [0, 0], [0, 0, 0]),
            r"torque tau must have shape",
        ),
        (
            lambda leg: leg.inverse_dynamics([0, 0], [0, 0], [0, np.nan]),
            "acceleration a is not finite",
        ),
        (
            lambda leg: leg.forward_dynamics_derivatives([0, 0], [0, 0], [np.nan, 0]),
            "torque tau is not finite",
        ),
        (lambda leg: leg.coriolis_matrix("ab", [0, 0]), "configuration q must be a vector"),
        (lambda leg: leg.to_absolute([1, 2, 3]), "shape"),
    ],
)
def test_bad_states(call, match):
    leg = sl.load_leg("fixed")
    with pytest.raises(sl.InvalidStateError, match=match):
        call(leg)


def test_all_errors_are_swinglegerrors():
    for exc in (
        sl.ModelFileError,
        sl.MissingJointError,
        sl.InvalidStateError,
        sl.InvalidParameterError,
        sl.UnknownModelError,
        sl.LegFileNotFoundError,
    ):
        assert issubclass(exc, sl.SwingLegError)
