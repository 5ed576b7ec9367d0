"""A leg in meshcat: its Pinocchio geometry, a ghost of the desired pose, the knee stop.

:class:`LegScene` draws a :class:`~swingleg_pin.leg.Leg` through Pinocchio's
``MeshcatVisualizer`` on any meshcat ``Visualizer`` (a live server, or a
:class:`~swingleg_pin.visualization.recorder.RecordingWindow` for offline
HTML), with

* the desired pose as a translucent ghost (same geometry, grey),
* a sphere at the knee that turns red while the stop is engaged,
* the hip origin's path (Case B) as a line,
* a side view of the sagittal plane (camera on -y looking along +y, x to the
  right, z up) framing the whole motion, on a white background.

:meth:`LegScene.animate` turns a run into a meshcat animation (played in the
browser, also from the offline HTML).
"""

from __future__ import annotations

from dataclasses import dataclass

import meshcat
import meshcat.animation as manim
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
from pinocchio.visualize import MeshcatVisualizer

from swingleg_pin.errors import InvalidParameterError, ResourceLimitError
from swingleg_pin.leg import Leg
from swingleg_pin.limits import FPS_RANGE, MAX_FRAMES, REPLAY_SPEED_RANGE
from swingleg_pin.validation import finite, in_range

GHOST_RGBA = np.array([0.55, 0.55, 0.6, 0.35])
KNEE_FREE = 0x9E9E9E
KNEE_ENGAGED = 0xE53935
PATH_COLOR = 0x1E88E5


@dataclass
class Frames:
    """Animation samples: times (s) and poses, (m,) and (m, nq)."""

    t: np.ndarray
    q: np.ndarray
    q_des: np.ndarray | None = None
    engaged: np.ndarray | None = None


def frame_count(duration: float, fps: float, speed: float, max_frames: int = MAX_FRAMES) -> int:
    """Frames of a replay of ``duration`` s (simulated) at ``fps`` and ``speed``, checked.

    Raises :class:`InvalidParameterError` for a non-finite or out-of-range
    ``fps`` or ``speed``, :class:`ResourceLimitError` above ``max_frames``.
    """
    in_range(fps, FPS_RANGE, "frames per second (--fps)")
    in_range(speed, REPLAY_SPEED_RANGE, "replay speed (--speed, --replay-speed)")
    finite(duration, "replay duration (s)")
    n = max(2.0, round(duration * fps / speed) + 1.0)
    if n > max_frames:
        raise ResourceLimitError(
            f"a replay of {duration:g} s at {fps:g} frames/s and speed {speed:g} needs "
            f"{n:.3g} frames, more than the limit of {max_frames} (lower --fps, raise --speed, "
            "or raise the limit, --max-frames)"
        )
    return int(n)


class LegScene:
    """A leg drawn in a meshcat viewer (see the module docstring)."""

    def __init__(self, leg: Leg, viewer: meshcat.Visualizer, ghost: bool = True) -> None:
        self.leg = leg
        self.viewer = viewer
        visual, collision = leg.geometry()
        self._viz = MeshcatVisualizer(leg.model, collision, visual)
        self._viz.initViewer(viewer=viewer)
        self._viz.loadViewerModel("leg")
        self._ghost = None
        if ghost:
            # the ghost needs only the bodies that move (not, e.g., the human's torso)
            moving = pin.GeometryModel()
            for g in visual.geometryObjects:
                if g.parentJoint > 0:
                    moving.addGeometryObject(g)
            self._ghost = MeshcatVisualizer(leg.model, pin.GeometryModel(), moving)
            self._ghost.initViewer(viewer=viewer)
            self._ghost.loadViewerModel("ghost", visual_color=list(GHOST_RGBA))
            viewer["ghost"].set_property("visible", False)
        self._data = leg.model.createData()
        self._knee_joint = None
        if leg.joints.knee is not None:
            self._knee_joint = leg.model.getJointId(leg.joints.names[leg.joints.knee])
            sphere = mg.Sphere(0.035 if leg.name != "human" else 0.06)
            viewer["knee/free"].set_object(sphere, mg.MeshLambertMaterial(color=KNEE_FREE))
            viewer["knee/engaged"].set_object(sphere, mg.MeshLambertMaterial(color=KNEE_ENGAGED))
            viewer["knee/engaged"].set_property("visible", False)
        viewer["/Grid"].set_property("visible", False)
        viewer["/Axes"].set_property("visible", False)
        viewer["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
        viewer["/Background"].set_property("bottom_color", [1.0, 1.0, 1.0])

    # --------------------------------------------------------------- helpers
    def _knee_transform(self, q: np.ndarray) -> np.ndarray:
        pin.forwardKinematics(self.leg.model, self._data, q)
        T = np.eye(4)
        T[:3, 3] = self._data.oMi[self._knee_joint].translation
        return T

    def _points(self, q: np.ndarray) -> np.ndarray:
        """World positions of every joint and frame of ``q``, (k, 3)."""
        pin.framesForwardKinematics(self.leg.model, self._data, q)
        return np.array([f.translation for f in self._data.oMf])

    def frame_camera(self, poses: np.ndarray) -> None:
        """Side view framing every joint and frame over ``poses`` (m, nq)."""
        pts = np.vstack([self._points(q) for q in poses[:: max(1, len(poses) // 50)]])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        center = 0.5 * (lo + hi)
        extent = max(hi[0] - lo[0], hi[2] - lo[2], 0.3)
        T = np.eye(4)
        T[:3, 3] = [center[0], 0.0, center[2]]
        self.viewer["/Cameras/default"].set_transform(T)
        # the camera's own frame is three.js's (y up, z toward the viewer = -y world)
        distance = 1.6 * extent + 0.3
        self.viewer["/Cameras/default/rotated/<object>"].set_property(
            "position", [0.0, 0.0, float(distance)]
        )

    def _check(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.ndim != 2 or q.shape[1] != self.leg.nq:
            raise InvalidParameterError(
                f"poses for leg {self.leg.name!r} need {self.leg.nq} coordinates "
                f"({', '.join(self.leg.joints.names)}), got shape {q.shape}"
            )
        return q

    # ----------------------------------------------------------------- poses
    def show(self, q: np.ndarray, q_des: np.ndarray | None = None, engaged: bool = False) -> None:
        """Draw one pose (and the ghost at ``q_des``)."""
        q = self._check(np.atleast_2d(q))[0]
        self._viz.display(q)
        if self._ghost is not None and q_des is not None:
            self.viewer["ghost"].set_property("visible", True)
            self._ghost.display(np.asarray(q_des, dtype=float))
        if self._knee_joint is not None:
            T = self._knee_transform(q)
            self.viewer["knee/free"].set_transform(T)
            self.viewer["knee/engaged"].set_transform(T)
            self.viewer["knee/free"].set_property("visible", not engaged)
            self.viewer["knee/engaged"].set_property("visible", bool(engaged))
        self.frame_camera(np.atleast_2d(q))

    def hip_path(self, q: np.ndarray) -> None:
        """Draw the hip origin's path (legs with hip-origin joints)."""
        j = self.leg.joints
        if j.hip_x is None or j.hip_z is None:
            return
        pts = np.zeros((3, len(q)))
        pts[0] = q[:, j.hip_x]
        pts[2] = q[:, j.hip_z]
        # the hip joint sits at the prismatic chain's end: offset from the model
        pin.forwardKinematics(self.leg.model, self._data, np.zeros(self.leg.nq))
        hip = self.leg.model.getJointId(j.names[j.hip])
        pts += self._data.oMi[hip].translation[:, None]
        line = mg.Line(mg.PointsGeometry(pts), mg.LineBasicMaterial(color=PATH_COLOR, linewidth=2))
        self.viewer["hip_path"].set_object(line)

    def animate(
        self,
        frames: Frames,
        fps: float = 30.0,
        speed: float = 1.0,
        loop: bool = True,
        max_frames: int = MAX_FRAMES,
    ) -> int:
        """Send the run as a meshcat animation; returns the number of frames.

        Refused (:class:`ResourceLimitError`) before anything is drawn if the
        replay would need more than ``max_frames`` frames.
        """
        q = self._check(frames.q)
        t = np.asarray(frames.t, dtype=float)
        n = frame_count(float(t[-1] - t[0]), fps, speed, max_frames)
        sample_t = np.linspace(t[0], t[-1], n)
        idx = np.clip(np.searchsorted(t, sample_t), 0, len(t) - 1)
        self.frame_camera(q)
        self.hip_path(q)
        anim = manim.Animation(default_framerate=fps)
        viewer = self.viewer
        ghost, q_des = self._ghost, frames.q_des
        ghost_on = ghost is not None and q_des is not None
        if ghost_on:
            viewer["ghost"].set_property("visible", True)
        for k, i in enumerate(idx):
            with anim.at_frame(viewer, k) as frame:
                self._viz.viewer = frame
                self._viz.display(q[i])
                if ghost is not None and q_des is not None:
                    ghost.viewer = frame
                    ghost.display(q_des[i])
                if self._knee_joint is not None:
                    T = self._knee_transform(q[i])
                    on = bool(frames.engaged[i]) if frames.engaged is not None else False
                    frame["knee/free"].set_transform(T)
                    frame["knee/engaged"].set_transform(T)
                    frame["knee/free"].set_property("visible", "boolean", not on)
                    frame["knee/engaged"].set_property("visible", "boolean", on)
        self._viz.viewer = viewer
        if self._ghost is not None:
            self._ghost.viewer = viewer
        self._viz.display(q[0])
        # three.js repeats an action this many times: "forever" for a replay loop
        viewer.set_animation(anim, play=True, repetitions=100000 if loop else 1)
        return n
