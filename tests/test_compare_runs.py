"""scripts/compare_runs.py: the check that a refactoring left a command's results unchanged."""

from __future__ import annotations

import importlib.util
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from swingleg_pin.cli import main

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "compare_runs.py"
spec = importlib.util.spec_from_file_location("compare_runs", SCRIPT)
compare_runs = importlib.util.module_from_spec(spec)
spec.loader.exec_module(compare_runs)


@pytest.fixture(scope="module")
def swing(tmp_path_factory):
    out = tmp_path_factory.mktemp("swing") / "run"
    assert main(["swing", "--duration", "0.3", "--no-figures", "--out", str(out)]) == 0
    return out


def test_a_run_equals_its_rerun(swing, tmp_path):
    again = tmp_path / "again"
    assert main(["swing", "--duration", "0.3", "--no-figures", "--out", str(again)]) == 0
    assert compare_runs.compare(swing, again, by_bytes=False) == []


def test_a_changed_number_or_array_is_a_difference(swing, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(swing, copy)
    doc = json.loads((copy / "summary.json").read_text())
    doc["stop"]["peak_stop_torque"] *= 1 + 1e-12
    (copy / "summary.json").write_text(json.dumps(doc))
    found = compare_runs.compare(swing, copy)
    assert len(found) == 1 and "peak_stop_torque" in found[0]
    assert compare_runs.compare(swing, copy, rtol=1e-9) == []
    with np.load(copy / "result.npz") as data:
        arrays = dict(data)
    arrays["q"][5, 1] += 1e-9
    np.savez(copy / "result.npz", **arrays)
    assert any("result.npz:q" in d for d in compare_runs.compare(swing, copy, rtol=1e-9))
    (copy / "extra.txt").write_text("x")
    assert any("only in" in d for d in compare_runs.compare(swing, copy, rtol=1e-9))
