"""Every example runs; the command line prints and fails cleanly."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import write_csv

from swingleg_pin.cli import main

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples").glob("*.py"))


@pytest.mark.parametrize("script", EXAMPLES, ids=lambda p: p.name)
def test_example_runs(script):
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip()


def test_cli_info(capsys):
    assert main(["info"]) == 0
    text = capsys.readouterr().out
    for name in ("fixed", "movable", "inverted", "human"):
        assert f"leg {name!r}" in text
    assert "knee stop: k = 42.0 N m/rad" in text


def test_cli_bad_leg_is_one_line(capsys):
    assert main(["info", "--leg", "nope"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("swingleg: error: unknown leg 'nope'") and "\n" not in err


def test_cli_entry_point_no_traceback():
    out = subprocess.run(
        [sys.executable, "-m", "swingleg_pin", "info", "--leg", "/x/missing.urdf"],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 2
    assert "Traceback" not in out.stderr and "missing.urdf" in out.stderr


def test_cli_track_writes_results_summary_and_figures(tmp_path, capsys):
    import json

    out = tmp_path / "run"
    assert main(["track", "--case", "A", "--out", str(out), "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "case A fixed" in text and "stop engaged" in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stop"]["activations_s"] and summary["case"] == "A"
    assert summary["setup"]["stop_deg"] == 3.0
    data = np.load(out / "result.npz")
    assert data["q"].shape == (1101, 2) and data["activations"].shape == (2, 2)
    figures = sorted(p.name for p in (out / "figures").glob("*.png"))
    assert figures[0].startswith("fig06") and "fig19_knee_torque.png" in figures
    assert len(figures) == 10


def test_cli_track_options_reach_the_run(tmp_path, capsys):
    import json

    out = tmp_path / "b"
    args = ["track", "--case", "B", "--strides", "0.5", "--stop-deg", "2.5", "--mismatch", "0.1"]
    args += ["--no-impact-compensation", "--no-figures", "--out", str(out), "--quiet"]
    assert main(args) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["duration_s"] == pytest.approx(0.55)
    assert s["mismatch"] == 0.1 and not s["impact_compensation"]
    assert s["stop"]["knee_flexion_deg"] == 2.5
    assert not (out / "figures").exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--leg", "nope"], "unknown leg 'nope'"),
        (["--gait", "/no/such/file.mot"], "gait file not found"),
        (["--strides", "0"], "argument --strides: must be > 0, got '0'"),
        (["--omega", "-2"], "argument --omega: must be in [0.001, 10000], got '-2'"),
        (["--case", "B", "--leg", "fixed"], "case B needs hip-origin joints"),
        (["--omega", "fast"], "argument --omega: not a number: 'fast'"),
    ],
)
def test_cli_track_bad_input_is_one_line(tmp_path, capsys, args, message):
    argv = ["track", "--out", str(tmp_path), "--no-figures", *args]
    assert main(argv) == 2  # refused by the parser (at parse time) or before the run
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err and "Traceback" not in err


def _lab_columns() -> dict[str, np.ndarray]:
    """A lab's own CSV layout: time in s, thigh and knee flexion in degrees, 1.1 s stride."""
    t = np.arange(0, 1.2, 1 / 50)
    w = 2 * np.pi * t / 1.1
    return {"t": t, "thigh": 20 * np.sin(w), "knee": 30 + 25 * np.cos(w)}


def test_cli_track_reads_a_users_csv_with_named_columns(tmp_path, capsys):
    import json

    f = write_csv(tmp_path / "lab.csv", _lab_columns())
    out = tmp_path / "run"
    args = ["track", "--gait", str(f), "--hip-column", "thigh", "--knee-column", "knee"]
    args += ["--time-column", "t", "--knee-sign", "1", "--angle-unit", "deg", "--no-figures"]
    assert main([*args, "--quiet", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["stride_s"] == pytest.approx(1.1, abs=5e-3)  # estimated from the file
    assert s["coordinates"]["hip"]["range"] == pytest.approx(np.deg2rad(40), rel=0.02)
    capsys.readouterr()
    assert main(["track", "--gait", str(f), "--no-figures", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "no time column" in err and "columns found: t, thigh, knee" in err


def test_cli_track_pelvis_tilt_option(tmp_path, capsys):
    """--pelvis-tilt-column adds a constant tilt to the thigh: the hip joint's mean moves by it."""
    import json

    f = write_csv(tmp_path / "lab.csv", {**_lab_columns(), "tilt": 5.0})
    args = ["track", "--gait", str(f), "--hip-column", "thigh", "--knee-column", "knee"]
    args += ["--time-column", "t", "--knee-sign", "1", "--angle-unit", "deg", "--no-figures"]
    args += ["--quiet", "--stride-s", "1.1"]
    means = []
    for extra, out in (([], tmp_path / "a"), (["--pelvis-tilt-column", "tilt"], tmp_path / "b")):
        assert main([*args, *extra, "--out", str(out)]) == 0
        s = json.loads((out / "summary.json").read_text())
        with np.load(out / "result.npz") as r:
            means.append(r["q_des"].mean(axis=0))
    assert s["setup"]["gait_columns"]["pelvis_tilt"] == "tilt"
    assert means[1][0] - means[0][0] == pytest.approx(np.deg2rad(5.0), abs=1e-6)  # hip joint
    assert means[1][1] == pytest.approx(means[0][1], abs=1e-12)  # the knee is relative
    capsys.readouterr()


@pytest.mark.slow
def test_cli_figures_gallery(tmp_path, capsys):
    assert main(["figures", "--out", str(tmp_path)]) == 0
    assert "figures (png) in" in capsys.readouterr().out
    for sub, first in (
        ("seed000_case_A", "fig12_hip_angle.png"),
        ("seed000_case_B", "fig33_knee_torque.png"),
        ("seed001", "fig07_nonlinear_step_link1.png"),
        ("studies", "case_A_fixed_knee_error.png"),
    ):
        assert (tmp_path / sub / first).exists(), (sub, first)


def test_cli_track_pelvis_translation_columns(tmp_path, capsys):
    """Case B's hip origin follows the file's pelvis height, with no forward column."""

    columns = _lab_columns()
    w = 2 * np.pi * columns["t"] / 1.1
    f = write_csv(tmp_path / "lab.csv", {**columns, "height": 0.9 + 0.02 * np.cos(2 * w)})
    args = ["track", "--case", "B", "--gait", str(f), "--hip-column", "thigh"]
    args += ["--knee-column", "knee", "--time-column", "t", "--knee-sign", "1"]
    args += ["--angle-unit", "deg", "--no-figures", "--quiet", "--stride-s", "1.1"]
    out = tmp_path / "b"
    assert main([*args, "--pelvis-up-column", "height", "--out", str(out)]) == 0
    with np.load(out / "result.npz") as r:
        names = list(r["names"])
        z = r["q_des"][:, names.index("hip_z")]
        x = r["q_des"][:, names.index("hip_x")]
        tt = r["t"]
    assert z.max() - z.min() == pytest.approx(0.04, rel=0.02)  # 2 cm amplitude, second harmonic
    np.testing.assert_allclose(x, 1.3 * tt, atol=1e-9)  # no forward column: steady progression
    capsys.readouterr()


def test_cli_track_human_ankle(tmp_path, capsys):
    """--leg human --ankle --ankle-column: the ankle joint tracks the file's dorsiflexion."""

    pct = np.arange(0, 100, 2.0)  # one cycle in percent: the fit is exact
    w = 2 * np.pi * pct / 100
    columns = {"cycle_percent": pct, "thigh": 20 * np.sin(w), "knee": 30 + 25 * np.cos(w)}
    f = write_csv(tmp_path / "lab.csv", {**columns, "ankle": 8 * np.sin(w)})
    args = ["track", "--leg", "human", "--ankle", "--gait", str(f), "--hip-column", "thigh"]
    args += ["--knee-column", "knee", "--knee-sign", "1", "--ankle-column", "ankle"]
    args += ["--angle-unit", "deg", "--no-figures", "--quiet", "--stride-s", "1.1"]
    out = tmp_path / "h"
    assert main([*args, "--out", str(out)]) == 0
    with np.load(out / "result.npz") as r:
        names = list(r["names"])
        ankle = r["q_des"][:, names.index("right_ankle_Z")]
        tt = r["t"]
        err = np.abs(r["q"] - r["q_des"]).max()
    np.testing.assert_allclose(ankle, np.deg2rad(8 * np.sin(2 * np.pi * tt / 1.1)), atol=1e-12)
    assert err < 1e-9
    capsys.readouterr()
