"""Results on screen: load a run's ``.npz``, replay it live or as offline HTML."""

from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass
from pathlib import Path

import meshcat
import numpy as np

from swingleg_pin.errors import SwingLegError, VisualizationError
from swingleg_pin.leg import Leg
from swingleg_pin.models.loader import load_leg
from swingleg_pin.visualization.recorder import RecordingWindow, static_html
from swingleg_pin.visualization.scene import Frames, LegScene


@dataclass
class LoadedRun:
    """A result file with the leg it came from."""

    leg: Leg
    frames: Frames
    kind: str
    source: Path


def load_run(path: str | Path, leg: Leg | str | None = None) -> LoadedRun:
    """Read a ``result.npz`` of ``swingleg track`` or ``swingleg consensus``.

    ``leg`` overrides the leg recorded in the file; its coordinates must match
    the file's, else :class:`VisualizationError` names both.
    """
    path = Path(path)
    if not path.exists():
        raise VisualizationError(f"{path}: result file not found")
    if not zipfile.is_zipfile(path):
        raise VisualizationError(f"{path}: not a result file (not an .npz archive)")
    try:
        with np.load(path, allow_pickle=False) as data:
            names = tuple(str(n) for n in data["names"])
            t = np.array(data["t"], dtype=float)
            q = np.array(data["q"], dtype=float)
            q_des = np.array(data["q_des"], dtype=float) if "q_des" in data else None
            engaged = np.array(data["stop_engaged"], dtype=bool) if "stop_engaged" in data else None
            kind = str(data["kind"]) if "kind" in data else "tracking"
            spec = json.loads(str(data["leg_spec"])) if "leg_spec" in data else None
            recorded = str(data["leg"])
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
        raise VisualizationError(f"{path}: not a swingleg result file ({exc})") from None
    if q.ndim != 2 or q.shape[0] != t.size or t.size < 2:
        raise VisualizationError(f"{path}: malformed result (q {q.shape}, t {t.shape})")
    if q_des is not None and (q_des.shape != q.shape or not np.all(np.isfinite(q_des))):
        q_des = None
    try:
        if isinstance(leg, Leg):
            the_leg = leg
        elif leg is not None:
            the_leg = load_leg(leg)
        elif spec is not None:
            the_leg = load_leg(spec["leg"], **spec.get("options", {}))
        else:
            the_leg = load_leg(recorded)
    except SwingLegError as exc:
        raise VisualizationError(f"{path}: cannot rebuild its leg: {exc}") from None
    if the_leg.joints.names != names:
        raise VisualizationError(
            f"{path} is a run of leg {recorded!r} with coordinates ({', '.join(names)}), "
            f"not of leg {the_leg.name!r} ({', '.join(the_leg.joints.names)})"
        )
    if not np.all(np.isfinite(q)):
        raise VisualizationError(f"{path}: the trajectory has non-finite values")
    return LoadedRun(the_leg, Frames(t, q, q_des, engaged), kind, path)


def animation_html(leg: Leg, frames: Frames, fps: float = 30.0, speed: float = 1.0) -> str:
    """A self-contained HTML page replaying ``frames`` (no server, no network)."""
    window = RecordingWindow()
    scene = LegScene(leg, meshcat.Visualizer(window=window))
    scene.animate(frames, fps=fps, speed=speed)
    return static_html(window.commands, title=f"swingleg-pin: {leg.name}")


def pose_html(leg: Leg, q: np.ndarray | None = None) -> str:
    """A self-contained HTML page showing ``leg`` at ``q`` (default: its neutral pose)."""
    window = RecordingWindow()
    scene = LegScene(leg, meshcat.Visualizer(window=window), ghost=False)
    scene.show(np.zeros(leg.nq) if q is None else q)
    return static_html(window.commands, title=f"swingleg-pin: {leg.name}")


def write_html(html: str, path: str | Path) -> Path:
    """Write ``html`` to ``path`` (parents created); return the path."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(html)
    except OSError as exc:
        raise VisualizationError(f"{path}: cannot write the HTML file: {exc}") from None
    return path
