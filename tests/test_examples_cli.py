"""Every example runs; the command line prints and fails cleanly."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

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
