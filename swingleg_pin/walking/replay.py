"""A walker walking several steps down its slope: world poses, and a self-contained HTML
replay in meshcat's viewer (recorded without a server: :mod:`swingleg_pin.visualization.recorder`).

Poses are in the world frame of the slope (x down the slope, z normal to it); the replay
tilts the scene by the slope so that the ground is seen sloping down to the right.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import meshcat
import meshcat.animation as manim
import meshcat.geometry as mg
import numpy as np

from swingleg_pin.visualization.recorder import RecordingWindow, static_html
from swingleg_pin.walking.kneed import straight_knee_states
from swingleg_pin.walking.walker import Walker, section_state

Models = Walker

#: Frames per second of the replay.
REPLAY_FPS = 30.0


@dataclass(frozen=True)
class WalkTrajectory:
    """Sampled steps: times (s), (m,); states ``(theta1, theta2, theta3, rates)`` (m, 6)
    (``theta3 = 0``: a straight swing leg); the stance foot's x along the slope (m), (m,);
    which leg is the stance leg (0 or 1), (m,); step start times (s)."""

    t: np.ndarray
    x: np.ndarray
    foot_x: np.ndarray
    stance_leg: np.ndarray
    step_starts: np.ndarray

    @property
    def stance(self) -> np.ndarray:
        """The stance leg's angle from the slope normal (rad), (m,)."""
        return self.x[:, 0]

    @property
    def swing_thigh(self) -> np.ndarray:
        """The swing thigh's angle from the downward normal, ``theta1 + theta2`` (rad), (m,)."""
        return self.x[:, 0] + self.x[:, 1]

    @property
    def rates(self) -> tuple[np.ndarray, np.ndarray]:
        """``(theta1', theta1' + theta2')`` (rad/s): the stance leg's and the swing thigh's."""
        return self.x[:, 3], self.x[:, 3] + self.x[:, 4]

    def segment_angles(self) -> tuple[np.ndarray, np.ndarray]:
        """Thigh and shank angles of legs 0 and 1 from the downward normal (rad), each (m, 2)."""
        stance, swing = self.stance, self.swing_thigh
        shank = swing + self.x[:, 2]
        thigh = np.empty((len(self.t), 2))
        shin = np.empty((len(self.t), 2))
        first = self.stance_leg == 0
        thigh[first, 0], thigh[first, 1] = stance[first], swing[first]
        thigh[~first, 1], thigh[~first, 0] = stance[~first], swing[~first]
        shin[first, 0], shin[first, 1] = stance[first], shank[first]
        shin[~first, 1], shin[~first, 0] = stance[~first], shank[~first]
        return thigh, shin

    def hip(self, leg_length: float) -> np.ndarray:
        """The hip's (x, z) in the slope frame (m), (m, 2)."""
        th = self.x[:, 0]
        return np.column_stack([self.foot_x + leg_length * np.sin(th), leg_length * np.cos(th)])


def walk_trajectory(models: Models, z: np.ndarray, steps: int) -> WalkTrajectory:
    """``steps`` steps from section state ``z``, sampled (stops at a fall)."""
    x = section_state(models, z)
    length = models.parameters.leg_length
    ts, xs, feet, legs, starts = [], [], [], [], []
    t0, foot, leg = 0.0, 0.0, 0
    for _ in range(steps):
        result = models.step(x, 10.0, dense=True)
        starts.append(t0)
        ts.append(t0 + result.t)
        xs.append(result.x if result.x.shape[1] == 6 else straight_knee_states(result.x))
        feet.append(np.full(result.t.size, foot))
        legs.append(np.full(result.t.size, leg))
        if result.outcome != "step" or result.impact is None:
            break
        foot += 2.0 * length * math.sin(result.x_minus[0])  # the new stance foot
        leg = 1 - leg
        t0 += result.time
        x = result.impact.x_plus
    return WalkTrajectory(
        np.concatenate(ts), np.vstack(xs), np.concatenate(feet), np.concatenate(legs),
        np.array(starts),
    )  # fmt: skip


def _transform(x: float, z: float, angle: float, slope: float) -> np.ndarray:
    """A pose in the viewer: rotation ``angle`` about y at (x, z) of the slope frame, the
    slope frame turned by ``slope`` about y (downhill to the right)."""
    c, s = math.cos(angle + slope), math.sin(angle + slope)
    cs, ss = math.cos(slope), math.sin(slope)
    T = np.eye(4)
    T[:3, :3] = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    T[:3, 3] = [cs * x + ss * z, 0.0, -ss * x + cs * z]
    return T


def replay_html(models: Models, trajectory: WalkTrajectory, title: str) -> str:
    """A self-contained HTML page of the walker walking ``trajectory`` (no server, no network)."""
    window = RecordingWindow()
    draw_walk(meshcat.Visualizer(window=window), models, trajectory)
    return static_html(window.commands, title)


def _segments(models: Models) -> tuple[float, float]:
    """Thigh and shank lengths (m): the kneed walker's, or half a straight leg each."""
    return models.segment_lengths()


def draw_walk(viewer: meshcat.Visualizer, models: Models, trajectory: WalkTrajectory) -> float:
    """Draw the walker, its slope and the animation of ``trajectory`` in ``viewer`` (a live
    one, or one recording for :func:`replay_html`); returns the animation's length (s)."""
    length = models.parameters.leg_length
    slope = models.slope
    colors = (0x3366CC, 0xCC6633)
    thigh_l, shank_l = _segments(models)
    for i in (0, 1):
        # each segment: a thin cylinder along its own -z, hanging from its joint
        for part, seg in (("thigh", thigh_l), ("shank", shank_l)):
            node = viewer[f"walker/{part}{i}/rod"]
            material = mg.MeshLambertMaterial(color=colors[i])
            node.set_object(mg.Cylinder(seg, 0.015 * length), material)
            rod = np.eye(4)
            rod[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]  # three.js cylinders lie along y
            rod[2, 3] = -0.5 * seg
            node.set_transform(rod)
    viewer["walker/hip"].set_object(
        mg.Sphere(0.05 * length), mg.MeshLambertMaterial(color=0x333333)
    )
    hips = trajectory.hip(length)
    extent = float(hips[-1, 0] - hips[0, 0]) + 2 * length
    viewer["slope"].set_object(mg.Box([extent + 2 * length, 0.3, 0.01]),
                               mg.MeshLambertMaterial(color=0x999999))  # fmt: skip
    viewer["slope"].set_transform(_transform(0.5 * extent - length, -0.005, 0.0, slope))
    viewer["/Grid"].set_property("visible", False)
    viewer["/Axes"].set_property("visible", False)
    viewer["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
    viewer["/Background"].set_property("bottom_color", [1.0, 1.0, 1.0])
    # a side view (from -y) framing the whole walk, as the leg replays frame theirs
    center = _transform(0.5 * (hips[0, 0] + hips[-1, 0]), 0.5 * length, 0.0, slope)[:3, 3]
    camera = np.eye(4)
    camera[:3, 3] = [center[0], 0.0, center[2]]
    viewer["/Cameras/default"].set_transform(camera)
    viewer["/Cameras/default/rotated/<object>"].set_property(
        "position", [0.0, 0.0, float(0.9 * extent + 0.5)]
    )
    t = trajectory.t
    n = max(2, int((t[-1] - t[0]) * REPLAY_FPS) + 1)
    idx = np.clip(np.searchsorted(t, np.linspace(t[0], t[-1], n)), 0, len(t) - 1)
    thigh, shank = trajectory.segment_angles()
    anim = manim.Animation(default_framerate=REPLAY_FPS)
    for k, i in enumerate(idx):
        with anim.at_frame(viewer, k) as frame:
            hx, hz = hips[i]
            frame["walker/hip"].set_transform(_transform(hx, hz, 0.0, slope))
            for leg in (0, 1):
                # a segment's angle from the downward normal: rotation by -angle about y
                a, b = thigh[i, leg], shank[i, leg]
                frame[f"walker/thigh{leg}"].set_transform(_transform(hx, hz, -a, slope))
                kx, kz = hx - thigh_l * math.sin(a), hz - thigh_l * math.cos(a)
                frame[f"walker/shank{leg}"].set_transform(_transform(kx, kz, -b, slope))
    viewer.set_animation(anim, play=True, repetitions=100000)
    return float(t[-1] - t[0])
