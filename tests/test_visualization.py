"""Meshcat scenes, offline HTML, the live viewer, and checks in a real (headless) browser."""

from __future__ import annotations

import shutil
import socket
import subprocess
import sys
from pathlib import Path

import meshcat
import numpy as np
import pytest
import umsgpack
from PIL import Image
from sockets import is_loopback, listening

import swingleg_pin as sl
from swingleg_pin.cli import main
from swingleg_pin.errors import VisualizationError
from swingleg_pin.experiments.tracking import run_tracking, save_tracking_run
from swingleg_pin.visualization import (
    Frames,
    LegScene,
    LocalViewer,
    RecordingWindow,
    animation_html,
    load_run,
    pose_html,
)
from swingleg_pin.visualization.server import port_is_free

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
browser = pytest.mark.browser
needs_chromium = pytest.mark.skipif(CHROMIUM is None, reason="no chromium on this machine")


@pytest.fixture(scope="module")
def run_b(tmp_path_factory):
    """A 2-stride Case B run saved to disk."""
    run = run_tracking(case="B", strides=2)
    out = tmp_path_factory.mktemp("runB")
    save_tracking_run(run, out)
    return run, out / "result.npz"


def recorded(leg, **kw):
    window = RecordingWindow()
    scene = LegScene(leg, meshcat.Visualizer(window=window), **kw)
    return scene, window


def unpack(window):
    return [umsgpack.unpackb(c) for c in window.commands]


LEGS_TO_DRAW = [
    ("fixed", {}),
    ("movable", {}),
    ("inverted", {}),
    ("human", {}),
    ("anthropometric", {"height": 1.7, "mass": 65.0, "ankle_joint": True}),
    ("talos", {}),
    ("solo12:HR", {}),
    ("go1", {"base": "movable"}),
]


@pytest.mark.parametrize(("name", "options"), LEGS_TO_DRAW)
def test_every_leg_draws_its_geometry(name, options):
    leg = sl.load_leg(name, **options)
    scene, window = recorded(leg)
    scene.show(np.zeros(leg.nq))
    cmds = unpack(window)
    objects = [c["path"] for c in cmds if c["type"] == "set_object"]
    visual, _ = leg.geometry()
    for g in visual.geometryObjects:
        assert any(p.endswith(f"leg/visuals/{g.name}") for p in objects), g.name
    if leg.joints.knee is not None:
        assert any(p.endswith("knee/engaged") for p in objects)
    html = pose_html(leg)
    assert "MeshCat.Viewer" in html and "handle_command_bytearray" in html
    assert "http://" not in html.split("<script>")[0]  # nothing fetched from the network


def test_animation_marks_the_knee_while_the_stop_is_engaged(run_b):
    run, _ = run_b
    res = run.result
    scene, window = recorded(run.plant)
    n = scene.animate(Frames(res.t, res.q, res.q_des, res.stop_engaged), fps=30)
    assert n == int(round(2.2 * 30)) + 1
    anim = [c for c in unpack(window) if c["type"] == "set_animation"][-1]
    clips = {entry["path"]: entry["clip"] for entry in anim["animations"]}
    engaged = next(clip for path, clip in clips.items() if path.endswith("knee/engaged"))
    track = next(t for t in engaged["tracks"] if t["name"] == ".visible")
    times = np.array([k["time"] for k in track["keys"]]) / 30.0
    on = np.array([k["value"] for k in track["keys"]])
    assert on.any() and not on.all()
    for t_k, v in zip(times, on, strict=True):  # visible exactly inside activation intervals
        inside = any(a - 0.02 <= t_k <= b + 0.02 for a, b in res.activations)
        if v:
            assert inside
    # the ghost follows the desired pose and the hip path is drawn for Case B
    assert any(p.startswith("/meshcat/ghost") for p in clips)
    assert any(c["path"].endswith("hip_path") for c in unpack(window) if c["type"] == "set_object")


def test_offline_html_size_for_two_strides(run_b):
    run, _ = run_b
    res = run.result
    html = animation_html(run.plant, Frames(res.t, res.q, res.q_des, res.stop_engaged))
    size = len(html.encode())
    assert 0.8e6 < size < 3e6  # meshcat's viewer script (0.85 MB) plus the animation


def test_result_files_are_checked(run_b, tmp_path):
    _, path = run_b
    loaded = load_run(path)
    assert loaded.leg.name == "movable" and loaded.frames.q.shape[1] == 4
    with pytest.raises(VisualizationError, match="run of leg 'movable'.*not of leg 'fixed'"):
        load_run(path, "fixed")
    bad = tmp_path / "bad.npz"
    bad.write_text("not a zip")
    with pytest.raises(VisualizationError, match="not an .npz archive"):
        load_run(bad)
    with pytest.raises(VisualizationError, match="not found"):
        load_run(tmp_path / "none.npz")
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    with pytest.raises(VisualizationError, match="not a swingleg result"):
        load_run(tmp_path / "other.npz")


def test_cli_view_errors_are_one_line(run_b, tmp_path, capsys):
    _, path = run_b
    assert main(["view", "--result", str(path), "--leg", "fixed"]) == 2
    err = capsys.readouterr().err.strip()
    assert "not of leg 'fixed'" in err and "\n" not in err
    assert main(["view"]) == 2
    out = tmp_path / "r.html"
    assert main(["view", "--result", str(path), "--html", str(out)]) == 0
    assert out.stat().st_size > 0.8e6


def assert_loopback_only(pid: int) -> list[tuple[str, int]]:
    """Every address process ``pid`` listens on is loopback; returns them."""
    found = listening(pid)
    assert found, f"process {pid} listens on nothing"
    assert all(is_loopback(addr) for addr, _ in found), found
    return found


def url_port(url: str) -> int:
    return int(url.split(":")[2].split("/")[0])


def test_live_viewer_is_local_and_stops(tmp_path):
    with LocalViewer() as live:
        assert live.url.startswith("http://127.0.0.1:")
        port = url_port(live.url)
        found = assert_loopback_only(live.pid)
        assert ("127.0.0.1", port) in found  # the web server itself, not only ZMQ
        assert not port_is_free(port)
        LegScene(sl.load_leg("fixed"), live.viewer).show(np.array([0.3, -0.2]))
        with pytest.raises(VisualizationError, match=f"port {port} on 127.0.0.1 is already in use"):
            LocalViewer(port=port)
    assert not live.running
    assert port_is_free(port)


def test_two_viewers_and_a_busy_port_stay_on_loopback():
    with socket.socket() as blocker:
        blocker.bind(("127.0.0.1", 0))
        blocker.listen()
        busy = blocker.getsockname()[1]
        with LocalViewer(port=None) as first, LocalViewer() as second:
            ports = {url_port(first.url), url_port(second.url)}
            assert len(ports) == 2  # the second found the next free port
            for live in (first, second):
                assert ("127.0.0.1", url_port(live.url)) in assert_loopback_only(live.pid)
        with pytest.raises(VisualizationError, match=f"port {busy} on 127.0.0.1 is already"):
            LocalViewer(port=busy)
    assert all(port_is_free(p) for p in ports)


def _children(pid: int) -> list[int]:
    kids = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        kids += [int(k) for k in (task / "children").read_text().split()]
    return kids


def serving_view_command() -> subprocess.Popen:
    """``swingleg view --leg fixed --keep-serving`` started in the background."""
    return subprocess.Popen(
        [sys.executable, "-m", "swingleg_pin", "view", "--leg", "fixed", "--keep-serving"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def test_view_command_listens_on_loopback_only():
    proc = serving_view_command()
    try:
        url = next(w for w in proc.stdout.readline().split() if w.startswith("http://"))
        servers = _children(proc.pid)
        assert len(servers) == 1
        found = assert_loopback_only(servers[0])
        assert ("127.0.0.1", url_port(url)) in found
        assert listening(proc.pid) == []  # the command itself listens on nothing
    finally:
        proc.terminate()
        proc.wait(timeout=20)
        proc.stdout.close()
        proc.stderr.close()


def test_view_command_serves_then_stops():
    out = subprocess.run(
        [sys.executable, "-m", "swingleg_pin", "view", "--leg", "fixed", "--serve-s", "0.5"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 0, out.stderr
    url = next(w for w in out.stdout.split() if w.startswith("http://"))
    assert url.startswith("http://127.0.0.1:") and "viewer stopped" in out.stdout
    port = int(url.split(":")[2].split("/")[0])
    assert port_is_free(port)


# ------------------------------------------------------------ real browser
def screenshot(url: str, path: Path, budget_ms: int) -> np.ndarray:
    cmd = [
        CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
        "--hide-scrollbars", "--window-size=640,480", f"--virtual-time-budget={budget_ms}",
        f"--screenshot={path}", url,
    ]  # fmt: skip
    subprocess.run(cmd, capture_output=True, timeout=90, check=True)
    return np.asarray(Image.open(path).convert("RGB")).astype(int)


def drawn_pixels(img: np.ndarray) -> np.ndarray:
    """Non-background pixels, leaving out meshcat's control bar (top 24 rows)."""
    body = img[24:]
    return np.sum(np.abs(body - 255), axis=2) > 60


def replay_screenshots(run, tmp_path: Path) -> list[np.ndarray]:
    """A run's offline replay, shot a third of a stride apart (from 300 ms) until two shots
    differ, at most three; asserts that it moved.

    Each shot is a new chromium whose virtual-time budget only roughly sets the animation's
    phase: on a loaded machine the phase at a given budget varies over the whole stride, so two
    shots can catch one pose. Three shots catching one pose would mean a frozen replay.
    """
    res = run.result
    html = tmp_path / "replay.html"
    html.write_text(animation_html(run.plant, Frames(res.t, res.q, res.q_des, res.stop_engaged)))
    third_ms = 1000 * run.reference.series.period / 3
    shots: list[np.ndarray] = []
    moved = 0
    for k in range(3):
        shot = screenshot(html.as_uri(), tmp_path / f"shot{k}.png", 300 + round(k * third_ms))
        moved = max([moved] + [int((np.sum(np.abs(shot - b), axis=2) > 60).sum()) for b in shots])
        shots.append(shot)
        if moved > 100:
            break
    assert moved > 100  # the animation advanced
    return shots


@browser
@needs_chromium
def test_offline_html_draws_and_animates(run_b, tmp_path):
    run, _ = run_b
    for img in replay_screenshots(run, tmp_path):
        mask = drawn_pixels(img)
        assert mask.sum() > 300  # the leg is drawn
        rows, cols = np.nonzero(mask)
        assert 40 < cols.mean() < 600 and 40 < rows.mean() < 440  # inside the view


@browser
@needs_chromium
def test_a_robot_leg_replays_in_the_browser(tmp_path):
    """Talos's left leg tracking normal gait (its Froude-scaled stride), replayed offline:
    the robot's meshes are drawn and the leg moves."""
    from swingleg_pin.experiments.legs import dynamically_similar_stride
    from swingleg_pin.experiments.tracking import TrackingSetup
    from swingleg_pin.experiments.tracking import run_tracking as run_setup

    _, stride = dynamically_similar_stride(sl.load_leg("talos"))
    run = run_setup(TrackingSetup(leg="talos", stride_s=round(stride, 3)))
    for img in replay_screenshots(run, tmp_path):
        assert drawn_pixels(img).sum() > 2000  # a robot, not a stick


@browser
@needs_chromium
def test_live_viewer_in_the_browser(tmp_path):
    with LocalViewer() as live:
        LegScene(sl.load_leg("fixed"), live.viewer).show(np.array([0.4, -0.3]))
        img = screenshot(live.url, tmp_path / "live.png", 2000)
    mask = drawn_pixels(img)
    assert mask.sum() > 300
    rows, cols = np.nonzero(mask)
    assert 200 < cols.mean() < 440  # the leg is framed near the centre


@pytest.mark.parametrize("how", ["TERM", "KILL"])
def test_killed_view_command_leaves_no_server(how):
    import signal
    import time

    proc = serving_view_command()
    try:
        line = proc.stdout.readline()
        url = next(w for w in line.split() if w.startswith("http://"))
        port = int(url.split(":")[2].split("/")[0])
        assert not port_is_free(port)
        proc.send_signal(getattr(signal, f"SIG{how}"))
        proc.wait(timeout=20)
        for _ in range(50):  # the server child follows within moments
            if port_is_free(port):
                break
            time.sleep(0.1)
        assert port_is_free(port)
    finally:
        proc.kill()
        proc.stdout.close()
        proc.stderr.close()
