"""Visualization: meshcat scenes of legs and runs, live (127.0.0.1 only) or offline HTML."""

from swingleg_pin.visualization.recorder import RecordingWindow, static_html
from swingleg_pin.visualization.replay import (
    LoadedRun,
    animation_html,
    load_run,
    pose_html,
    write_html,
)
from swingleg_pin.visualization.scene import Frames, LegScene
from swingleg_pin.visualization.server import LocalViewer

__all__ = [
    "Frames",
    "LegScene",
    "LoadedRun",
    "LocalViewer",
    "RecordingWindow",
    "animation_html",
    "load_run",
    "pose_html",
    "static_html",
    "write_html",
]
