"""The leg a result stores (results/leg_spec.py, issue 31): a spec written and read back
gives the same leg, its knee stop's switch and law included."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from swingleg_pin.forces import SelfImpactParameters
from swingleg_pin.models.loader import load_leg
from swingleg_pin.results.leg_spec import leg_spec, parse_leg_spec


@pytest.mark.parametrize(
    "law",
    [SelfImpactParameters(stiffness=80.0, damping=3.0, sharpness=2e5, switch="exact"),
     SelfImpactParameters(sharpness=5e4, force_sharpness=2e3),
     SelfImpactParameters()],
    ids=["exact", "smooth-own-force-sharpness", "table1"],
)  # fmt: skip
def test_a_leg_spec_round_trip_keeps_the_stop(tmp_path, law) -> None:
    """Written to JSON and read back, the spec loads a leg whose stop has the same law
    (switch, k, c, r, r_force) and the same torque, also inside the smooth switch's band
    (a penetration of 1 / r, where the exact and smooth switches differ)."""
    original = load_leg("fixed", knee_stop=law)
    spec = leg_spec("fixed", {"knee_stop": law}, tmp_path)
    assert all(isinstance(v, (str, float, int)) for v in spec["options"].values())
    name, options = parse_leg_spec(json.dumps(spec), Path(tmp_path) / "result.npz")
    again = load_leg(name, **options)
    assert again.layers[0].params == original.layers[0].params
    stop = original.layers[0]
    for pen in (0.3 / law.sharpness, 1.0 / law.sharpness, 0.02):
        q = np.array([0.1, stop.stop_position + stop.direction * pen])
        v = np.array([0.5, 1.5])
        np.testing.assert_array_equal(again.layers[0].torque(q, v), stop.torque(q, v))
    other = "smooth" if law.switch == "exact" else "exact"
    flipped = load_leg("fixed", **{**options, "switch": other})
    q = np.array([0.1, stop.stop_position + stop.direction * 0.3 / law.sharpness])
    assert not np.allclose(flipped.layers[0].torque(q, np.zeros(2)), stop.torque(q, np.zeros(2)))


def test_a_urdf_is_stored_relative_to_the_result_and_resolved_back(tmp_path) -> None:
    """A URDF beside or above the result is stored as a POSIX path relative to the result's
    folder, and read back against the folder of the result file it is read from; a built-in
    name stays a name; plain options are kept as they are."""
    (tmp_path / "legs").mkdir()
    urdf = tmp_path / "legs" / "my_leg.urdf"
    out = tmp_path / "runs" / "r1"
    out.mkdir(parents=True)
    spec = leg_spec(str(urdf), {"foot_mass": 0.5, "knee": "stop"}, out)
    assert spec == {"leg": "../../legs/my_leg.urdf", "options": {"foot_mass": 0.5, "knee": "stop"}}
    name, options = parse_leg_spec(json.dumps(spec), out / "result.npz")
    assert Path(name).resolve() == urdf.resolve() and options == spec["options"]
    assert leg_spec("fixed", {}, out) == {"leg": "fixed", "options": {}}
    assert parse_leg_spec('{"leg": "fixed"}', out / "r.npz") == ("fixed", {})
    # an absolute path in a stored spec is kept
    absolute = json.dumps({"leg": str(urdf), "options": {}})
    assert parse_leg_spec(absolute, out / "r.npz")[0] == str(urdf)


@pytest.mark.parametrize(
    "text",
    ["not json", "[1, 2]", '{"leg": "fixed", "extra": 1}', '{"leg": 3}', "{}",
     '{"leg": "fixed", "options": [1]}', '{"leg": "fixed", "options": {"k": [1, 2]}}',
     '{"leg": "fixed", "options": {"k": {"a": 1}}}'],
)  # fmt: skip
def test_a_malformed_spec_is_refused_naming_the_file(tmp_path, text) -> None:
    from swingleg_pin.errors import ResultFileError

    with pytest.raises(ResultFileError) as err:
        parse_leg_spec(text, tmp_path / "result.npz")
    assert str(err.value) == f"{tmp_path / 'result.npz'}: malformed leg spec {text[:80]!r}"


def test_a_long_malformed_spec_is_quoted_to_80_characters(tmp_path) -> None:
    """The message quotes the spec's first 80 characters, and an absolute URDF path in a
    spec is kept as it is (a relative one is taken from the result's folder)."""
    from swingleg_pin.errors import ResultFileError
    from swingleg_pin.results.leg_spec import parse_leg_spec

    text = '{"leg": 3, "options": {"k": "' + "x" * 100 + '"}}'
    where = tmp_path / "run.npz"
    with pytest.raises(ResultFileError) as err:
        parse_leg_spec(text, where)
    assert str(err.value) == f"{where}: malformed leg spec {text[:80]!r}"
    assert len(text[:80]) == 80 < len(text)
    absolute = tmp_path / "legs" / "mine.urdf"
    assert parse_leg_spec(json.dumps({"leg": str(absolute)}), where) == (str(absolute), {})
    relative = parse_leg_spec(json.dumps({"leg": "legs/mine.urdf"}), where)
    assert relative == (str(tmp_path / "legs" / "mine.urdf"), {})
