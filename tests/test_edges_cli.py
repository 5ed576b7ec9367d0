"""Trust at the edges, commands and files: one-line refusals, limits, results, run directories."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from conftest import write_csv

import swingleg_pin as sl
from swingleg_pin.cli import main
from swingleg_pin.control.graphs import Graph
from swingleg_pin.errors import GaitDataError, GraphError, ResultFileError
from swingleg_pin.models.urdf_files import urdf_directory
from swingleg_pin.reference import GaitColumns, read_gait_file
from swingleg_pin.reference.gait import load_gait
from swingleg_pin.results import MANIFEST, RunDirectory, read_result
from swingleg_pin.visualization import load_run


def refused(capsys, argv, message, code=2):
    """``main(argv)`` exits with ``code`` and one stderr line containing ``message``."""
    assert main(argv) == code
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert message in err, err
    return err


# --------------------------------------------------------------- options
@pytest.mark.parametrize(
    "argv, message",
    [
        (["track", "--fps", "1e9", "--html", "x.html"], "argument --fps: must be in"),
        (["track", "--fps", "nan"], "argument --fps: must be a finite number, got 'nan'"),
        (["track", "--fps", "0", "--html", "x.html"], "argument --fps: must be in"),
        (["track", "--fps", "-5"], "argument --fps"),
        (["view", "--leg", "fixed", "--speed", "1e-6", "--html", "x.html"], "argument --speed"),
        (["view", "--leg", "fixed", "--serve-s", "nan"], "argument --serve-s"),
        (["view", "--leg", "fixed", "--serve-s", "-5"], "argument --serve-s: must be in"),
        (["view", "--leg", "fixed", "--port", "70000"], "argument --port"),
        (["view", "--leg", "fixed", "--port", "1.5"], "must be a whole number"),
        (["track", "--replay-speed", "0", "--html", "x.html"], "argument --replay-speed"),
        (["track", "--strides", "1e9"], "output samples, more than the limit of 500000"),
        (["track", "--dt", "1e-9"], "output samples, more than the limit"),
        (["track", "--dt", "100"], "output spacing 100 s (--dt) is longer than the run"),
        (["track", "--stride-s", "1e-9"], "argument --stride-s: must be in [0.2, 5]"),
        (["track", "--omega", "1e9"], "argument --omega: must be in"),
        (["track", "--hip-sign", "nan"], "argument --hip-sign: must be a finite number"),
        (["track", "--knee-sign", "0"], "argument --knee-sign: must not be 0"),
        (["track", "--torque-limit", "-3"], "argument --torque-limit: not 'urdf' or a limit"),
        (["track", "--r", "inf"], "argument --r"),
        (["track", "--rtol", "0"], "argument --rtol"),
        (["track", "--max-samples", "0"], "argument --max-samples: must be > 0"),
        (["track", "--out", ""], "argument --out: must name a directory"),
        (["consensus", "--duration", "1e9"], "controller updates, more than the limit"),
        (["consensus", "--control-period", "1e-9"], "argument --control-period"),
        (["consensus", "--alpha", "nan"], "argument --alpha"),
        (["track", "--leg", "/dev/zero"], "URDF file /dev/zero is not a regular file"),
        (["track", "--gait", "/dev/urandom"], "gait file /dev/urandom is not a regular file"),
        (["consensus", "--graph", "/dev/zero"], "graph file /dev/zero is not a regular file"),
        (["view", "--leg", "/dev/zero"], "not a regular file"),
        (["track", "--html", "/proc/nope/a.html"], "--html /proc/nope/a.html: cannot write there"),
        (["view", "--leg", "fixed", "--html", "/proc/a.html"], "cannot write there"),
    ],
)
def test_bad_options_are_one_line_before_any_work(tmp_path, capsys, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    if argv[0] in ("track", "consensus") and "--out" not in argv:
        argv = [*argv, "--out", str(tmp_path / "out"), "--no-figures"]
    start = time.perf_counter()
    refused(capsys, argv, message)
    assert time.perf_counter() - start < 5.0  # refused up front, not after a run
    assert not (tmp_path / "out" / "result.npz").exists()


def test_a_run_that_cannot_finish_ends_on_its_budget(tmp_path, capsys):
    argv = ["track", "--omega", "1e4", "--max-rhs", "2000", "--no-figures"]
    refused(capsys, [*argv, "--out", str(tmp_path)], "budget of 2000 right-hand sides", code=1)
    doc = json.loads((tmp_path / MANIFEST).read_text())
    assert doc["complete"] is False and "summary.json" not in doc["files"]


def test_the_rhs_budget_scales_with_the_run(tmp_path):
    from swingleg_pin.errors import WorkBudgetError
    from swingleg_pin.experiments.tracking import run_tracking
    from swingleg_pin.simulation import IntegratorOptions

    options = IntegratorOptions(max_rhs_evaluations=50)
    with pytest.raises(WorkBudgetError, match="fixed: the simulation used its budget of 50"):
        run_tracking(impact_compensation=False, integrator=options)
    run = run_tracking(impact_compensation=False)  # the default budget: far from reached
    assert run.result.stats["rhs_evaluations"] < 0.05 * (100_000 + 100_000 * 1.1)


def test_oversized_replays_are_refused_before_drawing(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["track", "--no-figures", "--quiet", "--out", str(out)]) == 0
    capsys.readouterr()
    result = str(out / "result.npz")
    argv = ["view", "--result", result, "--html", str(tmp_path / "r.html"), "--max-frames", "10"]
    refused(capsys, argv, "needs 34 frames, more than the limit of 10")
    assert not (tmp_path / "r.html").exists()
    refused(capsys, ["view", "--result", result, "--max-frames", "10"], "more than the limit")


# ------------------------------------------------------------ result files
@pytest.fixture(scope="module")
def saved_run(tmp_path_factory):
    from swingleg_pin.experiments.tracking import run_tracking, save_tracking_run

    out = tmp_path_factory.mktemp("saved")
    save_tracking_run(run_tracking(), out)
    return out / "result.npz"


def rewrite(src: Path, dst: Path, **changes):
    """A copy of result ``src`` with arrays replaced (None removes one)."""
    with np.load(src) as data:
        arrays = {k: data[k] for k in data.files}
    for k, v in changes.items():
        if v is None:
            arrays.pop(k)
        else:
            arrays[k] = v
    np.savez(dst, **arrays)
    return dst


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"q": None}, "no array 'q'"),
        ({"t": None}, "no array 't'"),
        ({"names": None}, "no array 'names'"),
        ({"q": np.zeros(5)}, "array 'q' has shape (5,), expected 2 dimension(s)"),
        ({"q": np.zeros((3, 2))}, "dimension 'n' is"),
        ({"q": np.zeros((1101, 3))}, "dimension 'nq' is"),
        ({"t": np.zeros((2, 2))}, "array 't' has shape (2, 2)"),
        ({"t": np.arange(1101.0)[::-1].copy()}, "not finite and increasing"),
        ({"q": np.full((1101, 2), np.nan)}, "non-finite values"),
        ({"q": np.zeros((1101, 2), dtype=complex)}, "expected kind 'f'"),
        ({"leg_spec": np.array(json.dumps(["fixed"]))}, "malformed leg spec"),
        ({"leg_spec": np.array("{not json")}, "malformed leg spec"),
        ({"leg_spec": np.array(json.dumps({"leg": "fixed", "options": {"k": [1]}}))}, "spec"),
        ({"leg_spec": np.array(json.dumps({"leg": "/dev/zero"}))}, "not a regular file"),
        ({"leg_spec": np.array(json.dumps({"leg": "fixed", "options": {"k": "x"}}))}, "real"),
        ({"names": np.array([1.0, 2.0])}, "array 'names' has dtype float64"),
    ],
)
def test_tampered_results_are_refused_in_one_line(saved_run, tmp_path, capsys, changes, message):
    bad = rewrite(saved_run, tmp_path / "bad.npz", **changes)
    refused(capsys, ["view", "--result", str(bad), "--html", str(tmp_path / "x.html")], message)
    assert not (tmp_path / "x.html").exists()


def _npy_with_header(shape: tuple[int, ...]) -> bytes:
    """An .npy member whose header declares ``shape`` but which holds 8 bytes of data."""
    import io

    f = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        f, {"descr": "<f8", "fortran_order": False, "shape": shape}
    )
    return f.getvalue() + b"\0" * 8


def test_huge_declared_arrays_and_zip_bombs_are_refused(saved_run, tmp_path):
    bomb = tmp_path / "huge.npz"
    with zipfile.ZipFile(saved_run) as src, zipfile.ZipFile(bomb, "w") as dst:
        for item in src.infolist():
            if item.filename != "t.npy":
                dst.writestr(item, src.read(item))
        dst.writestr("t.npy", _npy_with_header((10**12,)))  # 8 TB declared
    with pytest.raises(ResultFileError, match="declares .* bytes, more than the file holds"):
        read_result(bomb)
    packed = tmp_path / "bomb.npz"  # 256 MiB of zeros compress to 250 kB
    with (
        zipfile.ZipFile(packed, "w", compression=zipfile.ZIP_DEFLATED) as dst,
        dst.open("q.npy", "w", force_zip64=True) as f,
    ):
        chunk = bytes(1 << 24)
        for _ in range(16):
            f.write(chunk)
    assert packed.stat().st_size < 2e6
    with pytest.raises(ResultFileError, match="unpacks to more than 134217728 bytes"):
        read_result(packed, max_bytes=128 * 2**20)  # the same check as at the 2 GiB default


def test_truncated_results_are_refused(saved_run, tmp_path):
    data = saved_run.read_bytes()
    for cut in (10, len(data) // 2, len(data) - 30):
        path = tmp_path / f"cut{cut}.npz"
        path.write_bytes(data[:cut])
        with pytest.raises(ResultFileError):
            load_run(path)


def test_a_result_of_a_user_urdf_opens_from_another_directory(tmp_path, capsys, monkeypatch):
    work = tmp_path / "lab"
    work.mkdir()
    shutil.copy(urdf_directory() / "fixed.urdf", work / "my_leg.urdf")
    monkeypatch.chdir(work)
    argv = ["track", "--leg", "my_leg.urdf", "--no-figures", "--quiet", "--out", "runs/a"]
    assert main(argv) == 0
    with np.load(work / "runs/a/result.npz") as data:
        assert json.loads(str(data["leg_spec"]))["leg"] == "../../my_leg.urdf"
    monkeypatch.chdir(tmp_path)
    capsys.readouterr()
    html = tmp_path / "replay.html"
    assert main(["view", "--result", "lab/runs/a/result.npz", "--html", str(html)]) == 0
    assert html.stat().st_size > 0.5e6


# --------------------------------------------------------------- files
def test_gait_files_with_a_byte_order_mark_are_read(tmp_path):
    t = np.linspace(0, 1.1, 60)
    path = write_csv(
        tmp_path / "lab.csv",
        {"time": t, "hip_flexion_r_deg": 20 * np.sin(6 * t), "knee_angle_r_deg": -30 + 0 * t},
    )
    path.write_bytes(b"\xef\xbb\xbf" + path.read_bytes())  # as a spreadsheet saves it
    trial = read_gait_file(path)
    assert trial.time[0] == 0.0 and trial.hip_flexion.size == 60


def test_binary_and_bad_gait_inputs_name_what_is_wrong(tmp_path):
    binary = tmp_path / "trial.csv"
    binary.write_bytes(bytes(range(256)))
    with pytest.raises(GaitDataError, match="binary"):
        read_gait_file(binary)
    doc = json.loads((Path(sl.__file__).parent / "reference" / "normal_gait.json").read_text())
    doc["stride_s"] = "abc"
    path = tmp_path / "gait.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(GaitDataError, match="'stride_s' \\(s\\) must be a real number"):
        load_gait(path)
    path.write_text("[1, 2]")
    with pytest.raises(GaitDataError, match="not a gait coefficient file"):
        load_gait(path)
    with pytest.raises(sl.InvalidParameterError, match="hip_sign \\(--hip-sign\\)"):
        GaitColumns(hip_sign=float("nan"))
    with pytest.raises(sl.InvalidParameterError, match="gait column knee"):
        GaitColumns(knee=None)


def test_weighted_graphs_scale_the_laplacian(tmp_path):
    names = ("hip", "knee")
    path = tmp_path / "g.json"
    path.write_text(
        json.dumps({"edges": [["leader", "hip"], ["hip", "knee"]], "weights": [2, 0.5]})
    )
    g = Graph.from_file(path, names)
    # L = D - A with a(leader, hip) = 2, a(hip, knee) = 0.5; F = L without the leader
    assert np.allclose(g.grounded(), [[2.5, -0.5], [-0.5, 0.5]])
    text = tmp_path / "g.txt"
    text.write_text("leader hip 2\nhip knee 0.5\n")
    assert np.allclose(Graph.from_file(text, names).grounded(), g.grounded())
    plain = Graph.path(2, names)
    assert np.allclose(plain.grounded(), [[2.0, -1.0], [-1.0, 1.0]])  # seed 001: all weights 1
    for doc, message in (
        ({"edges": [["leader", "hip"]], "weight": [1]}, "unknown key"),
        ({"edges": [["leader", "hip"], ["hip", "knee"]], "weights": [1, -1]}, "weight must be"),
        ({"edges": [["leader", "hip"], ["hip", "knee"]], "weights": [1]}, "list of 2 numbers"),
        ({"edges": [["leader", "hip", "x"], ["hip", "knee"]]}, "edge weight 'x' is not a number"),
        ({"edges": [["leader", "hip"], ["hip", "knee"], ["knee", "hip"]], "weights": [1, 1, 2]},
         "twice with different weights"),
    ):  # fmt: skip
        path.write_text(json.dumps(doc))
        with pytest.raises(GraphError, match=message):
            Graph.from_file(path, names)
    path.write_bytes(b"\x00\x01\x02binary")
    with pytest.raises(GraphError, match="binary"):
        Graph.from_file(path, names)


def test_cli_consensus_with_a_weighted_graph(tmp_path, capsys):
    graph = tmp_path / "w.json"
    graph.write_text(json.dumps({"edges": [["leader", 0], [0, 1]], "weights": [1.0, 3.0]}))
    out = tmp_path / "c"
    argv = ["consensus", "--mode", "linear", "--graph", str(graph), "--no-figures"]
    assert main([*argv, "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["solver"]["closed_loop_minus_H"] < 1e-9


# -------------------------------------------------------- run directories
def files_in(d: Path) -> set[str]:
    return {p.relative_to(d).as_posix() for p in d.rglob("*") if p.is_file()}


def test_a_new_run_removes_only_its_own_earlier_outputs(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["track", "--quiet", "--out", str(out)]) == 0
    first = files_in(out)
    assert {"result.npz", "summary.json", MANIFEST} <= first
    assert any(f.startswith("figures/") for f in first)
    (out / "notes.txt").write_text("mine")  # a file the package did not write
    assert main(["track", "--quiet", "--no-figures", "--out", str(out)]) == 0
    second = files_in(out)
    assert second == {"result.npz", "summary.json", MANIFEST, "notes.txt"}  # old figures gone
    doc = json.loads((out / MANIFEST).read_text())
    assert doc["complete"] is True and doc["command"] == "track"
    assert sorted(doc["files"]) == ["result.npz", "summary.json"]
    assert not any(p.name.endswith(".part") for p in out.iterdir())


def test_a_foreign_directory_is_not_mixed_with(tmp_path, capsys):
    (tmp_path / "thesis.tex").write_text("mine")
    refused(capsys, ["track", "--no-figures", "--out", str(tmp_path)], "holds files that swingleg")
    assert files_in(tmp_path) == {"thesis.tex"}
    refused(capsys, ["track", "--out", str(tmp_path / "thesis.tex")], "is not a directory")


def test_a_manifest_never_reaches_outside_its_directory(tmp_path):
    outside = tmp_path / "keep.txt"
    outside.write_text("keep")
    run = tmp_path / "run"
    run.mkdir()
    (run / MANIFEST).write_text(json.dumps({"complete": True, "files": ["../keep.txt"]}))
    with RunDirectory(run, "test"):
        pass
    assert outside.read_text() == "keep"


# ----------------------------------------------------------- interruption
def _interrupt(argv: list[str], cwd: Path, hold_at: str) -> subprocess.CompletedProcess:
    """Run ``swingleg argv``, held at the checkpoint ``hold_at`` (swingleg_pin.checkpoints),
    and send it SIGINT there: the interruption lands at that point on any machine."""
    hold = cwd / "hold"
    hold.mkdir()
    env = os.environ | {"SWINGLEG_HOLD_AT": hold_at, "SWINGLEG_HOLD_DIR": str(hold)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "swingleg_pin", *argv],
        cwd=cwd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 120
    while not (hold / "held").exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    if not (hold / "held").exists():
        out, err = proc.communicate(timeout=60) if proc.poll() is None else proc.communicate()
        raise AssertionError(f"never reached {hold_at!r} (exit {proc.returncode}): {err[-300:]}")
    proc.send_signal(signal.SIGINT)
    (hold / "release").write_text("")
    try:
        out, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:  # it ignored Ctrl-C: fail, and leave nothing running
        proc.kill()
        out, err = proc.communicate()
        raise AssertionError(
            f"still running 60 s after Ctrl-C: {out[-300:]} {err[-300:]}"
        ) from None
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


@pytest.mark.parametrize("argv", [["study"], ["seed001"], ["track", "--strides", "3"], ["figures"]])
def test_ctrl_c_is_one_line_and_leaves_no_half_written_run(tmp_path, argv):
    out = tmp_path / "out"
    # held after its second file (the first is the manifest): in the middle of the run's work
    done = _interrupt([*argv, "--out", str(out)], tmp_path, "written#3")
    assert done.returncode == 130, done.stderr
    assert done.stderr.strip() == "swingleg: interrupted"
    doc = json.loads((out / MANIFEST).read_text())
    assert doc["complete"] is False
    assert len(doc["files"]) >= 2  # what it had written, listed
    assert not any(p.name.endswith(".part") for p in out.rglob("*"))
    for name in doc["files"]:  # everything listed is a whole file
        if name.endswith(".json"):
            json.loads((out / name).read_text())
        if name.endswith(".npz"):
            read_result(out / name)
    summaries = [n for n in doc["files"] if n.endswith("summary.json")]
    assert "summary.json" not in summaries  # the top-level summary comes last


# imports done, server process started (not connected), leg drawn (not serving)
@pytest.mark.parametrize("hold_at", ["viewer-start", "viewer-server-started", "viewer-drawn"])
def test_ctrl_c_during_viewer_start_up_leaves_no_server(tmp_path, hold_at):
    from sockets import listening

    before = set(_python_children())
    done = _interrupt(["view", "--leg", "fixed", "--keep-serving"], tmp_path, hold_at)
    assert done.returncode == 130, done.stderr  # an interrupted start-up
    assert done.stderr.strip() == "swingleg: interrupted"
    deadline = time.monotonic() + 10
    while True:  # the server it started is gone (terminated by the command on its way out)
        left = [pid for pid in set(_python_children()) - before if listening(pid)]
        if not left or time.monotonic() > deadline:
            break
        time.sleep(0.05)
    assert not left, f"servers {left} still listening"


def _python_children() -> list[int]:
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                cmd = (entry / "cmdline").read_bytes()
            except OSError:
                continue
            if b"swingleg_pin.visualization.server" in cmd:
                pids.append(int(entry.name))
    return pids


def test_atomic_write_leaves_the_old_file_on_failure(tmp_path):
    from swingleg_pin.writing import atomic_write

    target = tmp_path / "summary.json"
    target.write_text("old")

    def fail(f):
        f.write(b"half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        atomic_write(target, fail)
    assert target.read_text() == "old"
    assert os.listdir(tmp_path) == ["summary.json"]
