"""Results on screen: load a run's ``.npz``, replay it live or as offline HTML."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import meshcat
import numpy as np

from swingleg_pin.errors import SwingLegError, VisualizationError
from swingleg_pin.leg import Leg
from swingleg_pin.limits import MAX_FRAMES
from swingleg_pin.models.loader import load_leg
from swingleg_pin.results import parse_leg_spec, read_result
from swingleg_pin.visualization.recorder import RecordingWindow, static_html
from swingleg_pin.visualization.scene import Frames, LegScene, frame_count
from swingleg_pin.writing import write_text


@dataclass
class LoadedRun:
    """A result file with the leg it came from."""

    leg: Leg
    frames: Frames
    kind: str
    source: Path


def load_run(path: str | Path, leg: Leg | str | None = None) -> LoadedRun:
    """Read a ``result.npz`` of ``swingleg track`` or ``swingleg consensus``, validated.

    The file's arrays are checked against the result format before loading
    (:func:`swingleg_pin.results.read_result`). Its leg is rebuilt from the
    stored spec: a built-in name, or a URDF path relative to the result file,
    loaded as ``load_leg`` loads any path. ``leg`` overrides it; its
    coordinates must match the file's, else :class:`VisualizationError` names both.
    """
    path = Path(path)
    data = read_result(path)
    names = tuple(str(n) for n in data["names"])
    recorded = str(data["leg"])
    q = np.asarray(data["q"], dtype=float)
    q_des = data.get("q_des")
    if q_des is not None and not np.all(np.isfinite(q_des)):
        q_des = None  # a run without a reference stores NaN
    engaged = data.get("stop_engaged")
    kind = str(data.get("kind", "tracking"))
    try:
        if isinstance(leg, Leg):
            the_leg = leg
        elif leg is not None:
            the_leg = load_leg(leg)
        elif "leg_spec" in data:
            name, options = parse_leg_spec(str(data["leg_spec"]), path)
            the_leg = load_leg(name, **options)
        else:
            the_leg = load_leg(recorded)
    except SwingLegError as exc:
        raise VisualizationError(f"{path}: cannot rebuild its leg: {exc}") from None
    if the_leg.joints.names != names:
        raise VisualizationError(
            f"{path} is a run of leg {recorded!r} with coordinates ({', '.join(names)}), "
            f"not of leg {the_leg.name!r} ({', '.join(the_leg.joints.names)})"
        )
    return LoadedRun(the_leg, Frames(np.asarray(data["t"], float), q, q_des, engaged), kind, path)


def animation_html(
    leg: Leg, frames: Frames, fps: float = 30.0, speed: float = 1.0, max_frames: int = MAX_FRAMES
) -> str:
    """A self-contained HTML page replaying ``frames`` (no server, no network).

    Refused before any drawing above ``max_frames`` frames (see :func:`frame_count`).
    """
    frame_count(float(frames.t[-1] - frames.t[0]), fps, speed, max_frames)
    window = RecordingWindow()
    scene = LegScene(leg, meshcat.Visualizer(window=window))
    scene.animate(frames, fps=fps, speed=speed, max_frames=max_frames)
    return static_html(window.commands, title=f"swingleg-pin: {leg.name}")


def pose_html(leg: Leg, q: np.ndarray | None = None) -> str:
    """A self-contained HTML page showing ``leg`` at ``q`` (default: its neutral pose)."""
    window = RecordingWindow()
    scene = LegScene(leg, meshcat.Visualizer(window=window), ghost=False)
    scene.show(np.zeros(leg.nq) if q is None else q)
    return static_html(window.commands, title=f"swingleg-pin: {leg.name}")


def write_html(html: str, path: str | Path) -> Path:
    """Write ``html`` to ``path`` (parents created); return the path."""
    try:
        return write_text(path, html)
    except OSError as exc:
        raise VisualizationError(f"{path}: cannot write the HTML file: {exc}") from None
