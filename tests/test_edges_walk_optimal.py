"""Bad input to the newest commands, walk and optimal, and to their sweep specs (issue 30):
each case one line on stderr, exit code 2 (1 for a run that cannot succeed), nothing
written; options that would be ignored are refused; every exception from errors.py."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from swingleg_pin.cli import main

WALK = ["walk", "--model", "compass", "--slope-deg", "3"]


def _run(capsys, argv: list[str]) -> tuple[int, list[str]]:
    code = main(argv)
    return code, capsys.readouterr().err.strip().splitlines()


@pytest.mark.parametrize(
    "args, message",
    [
        (["walk", "--model", "kneed", "--leg", "urdf/single_joint.urdf", "--slope-deg", "3"],
         "a kneed walker needs a leg with a hip and a knee"),
        ([*WALK, "--continue-to-deg", "3"], "is the starting slope (3 deg)"),
        (["walk", "--model", "compass", "--slope-deg", "0"], "must be > 0 deg (downhill)"),
        (["walk", "--model", "compass", "--slope-deg", "-100"], "(-90, 90) deg, got -100"),
        (["walk", "--model", "compass", "--slope-rad", "7"], "(-1.5708, 1.5708) rad, got 7"),
        ([*WALK, "--period", "50"], "--period must be at most 16"),
        ([*WALK, "--replay-steps", "100000"], "--replay-steps must be at most 1000"),
        ([*WALK, "--continue-to-deg", "4", "--points", "100000"], "--points must be at most 2001"),
        ([*WALK, "--steps", "1000000"], "--steps must be at most 100000"),
        ([*WALK, "--perturb", "0.1"], "--perturb needs --steps"),
        ([*WALK, "--serve-s", "3"], "--serve-s needs --view"),
        ([*WALK, "--points", "5"], "--points needs --continue-to-deg"),
        ([*WALK, "--no-figures", "--replay-steps", "3"], "--replay-steps needs figures"),
        ([*WALK, "--thigh-mass", "2"],
         "--thigh-mass applies to --model kneed or biped, not compass"),
        ([*WALK, "--mass-ratio", "0.1"], "--mass-ratio applies to --model simplest"),
        (["walk", "--model", "simplest", "--slope-deg", "0.5", "--leg-mass", "2"],
         "--leg-mass applies to --model compass"),
        (["walk", "--model", "kneed", "--slope-rad", "0.04", "--stop-damping", "3"],
         "--stop-damping needs --knee stop"),
        (["walk", "--model", "kneed", "--slope-rad", "0.04", "--knee", "stop",
          "--stop-stiffness", "1e12"], "stop_stiffness must be in (0, 1e+06] N m/rad"),
        (["optimal", "--case", "A", "--problem", "frequency", "--frequencies", "1e4,1e5"],
         "10000 Hz is outside 0.05 to 10 Hz"),
        (["optimal", "--case", "A", "--frequencies", "0.5,0.6"],
         "--frequencies needs --problem frequency"),
        (["optimal", "--case", "A", "--stiffness-grid", "10,20"],
         "--stiffness-grid needs --problem codesign"),
        (["optimal", "--case", "A", "--knots", "100000"], "--knots must be at most 5000"),
    ],
)  # fmt: skip
def test_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys, args, message) -> None:
    out = tmp_path / "out"
    code, err = _run(capsys, [*args, "--out", str(out)])
    assert code == 2
    assert len(err) == 1 and message in err[0], err
    assert not out.exists()


def test_a_rerun_replaces_what_the_last_run_wrote(tmp_path, capsys) -> None:
    out = tmp_path / "w"
    assert main([*WALK, "--replay-steps", "1", "--out", str(out)]) == 0
    assert (out / "figures" / "walk_gait.png").is_file() and (out / "walk_replay.html").is_file()
    assert main([*WALK, "--no-figures", "--out", str(out)]) == 0
    assert not (out / "figures").exists() and not (out / "walk_replay.html").exists()
    assert (out / "summary.json").is_file()


def test_an_optimum_whose_replay_misses_the_target_is_no_success(tmp_path, capsys) -> None:
    """--torque-limit 0.5: the solver converges at the knots, but the torques replayed in
    simulate end far from the target: exit 1, the summary says why; --accept-unconverged
    exits 0 with the same summary."""
    out = tmp_path / "o"
    code, err = _run(capsys, ["optimal", "--case", "A", "--torque-limit", "0.5", "--no-figures",
                              "--out", str(out)])  # fmt: skip
    s = json.loads((out / "summary.json").read_text())
    assert code == 1 and len(err) == 1 and "the replay of the optimal torques" in err[0], err
    assert s["converged"] and not s["success"] and s["replay_terminal_error"] > 0.05
    assert "ends" in s["failure"] and s["replay_tolerance"] == 0.05
    code, _ = _run(capsys, ["optimal", "--case", "A", "--torque-limit", "0.5", "--no-figures",
                            "--accept-unconverged", "--out", str(out)])  # fmt: skip
    assert code == 0


@pytest.mark.parametrize(
    "spec, message",
    [
        ('kind = "optimal"\n[base]\nknots = "many"\n', "knots = 'many': must be a whole number"),
        ('kind = "walk"\n[base]\nsteps = "thirty"\n', "steps = 'thirty': must be a whole number"),
        ('kind = "walk"\n[base]\nsteps = true\n', "steps = true: must be a whole number"),
        ('kind = "walk"\n[base]\nlargest_push = 1\n', "largest_push = 1: must be true or false"),
        ('kind = "walk"\n[grid]\nmass_ratio = [1e-3, 1e-4]\n',
         "mass_ratio applies to model simplest, not 'compass'"),
        ('kind = "walk"\n[grid]\nslope_deg = [0.0, 3.0]\n', "slope_deg must be in (0, 90) deg"),
        ('kind = "basin"\n[grid]\ntheta1 = [0.1]\n', "outside the section"),
    ],
)  # fmt: skip
def test_bad_spec_values_are_one_line(tmp_path, capsys, spec, message) -> None:
    path = tmp_path / "spec.toml"
    path.write_text(spec)
    code, err = _run(capsys, ["sweep", str(path), "--dry-run"])
    assert code == 2 and len(err) == 1 and message in err[0] and str(path) in err[0], err


def test_every_exception_is_defined_in_errors() -> None:
    import inspect

    import swingleg_pin
    from swingleg_pin import errors

    for name in swingleg_pin.__all__:
        obj = getattr(swingleg_pin, name)
        if inspect.isclass(obj) and issubclass(obj, Exception):
            assert obj.__module__ == errors.__name__, name
    from swingleg_pin.sweep.spec import SpecError
    from swingleg_pin.walking.run import NoGaitError

    assert SpecError is errors.SpecError and NoGaitError is errors.NoGaitError
    assert Path(inspect.getsourcefile(errors.NoGaitError) or "").name == "errors.py"


def test_an_unwritable_out_is_one_line_naming_it(tmp_path, capsys, monkeypatch) -> None:
    """As root every directory is writable, so the refusal is simulated where the run
    probes its directory: the message names --out, not a temporary file."""
    from swingleg_pin.results import run_directory

    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(run_directory.tempfile, "mkstemp", refuse)
    out = tmp_path / "ro"
    code, err = _run(capsys, [*WALK, "--no-figures", "--out", str(out)])
    assert code == 2 and len(err) == 1, err
    assert f"--out {out}: cannot write there (Permission denied)" in err[0]
    assert ".part" not in err[0]
