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

from swingleg_pin.visualization.labels import facing_minus_y, text_label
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


def segment_poses(models: Models, trajectory: WalkTrajectory, i: int) -> dict[str, np.ndarray]:
    """The poses (4, 4) of sample ``i`` under :data:`WALK_ROOT`: ``walker/hip``,
    ``walker/thigh{0,1}`` (at the hip), ``walker/shank{0,1}`` (at the knee). A segment's rod
    hangs along its frame's -z; a segment at angle ``a`` from the downward normal (positive =
    its far end behind, toward -x: :mod:`swingleg_pin.walking.models`) is the rotation by
    ``+a`` about y."""
    slope = models.slope
    thigh_l, _ = _segments(models)
    hx, hz = trajectory.hip(models.parameters.leg_length)[i]
    thigh, shank = trajectory.segment_angles()
    poses = {"walker/hip": _transform(hx, hz, 0.0, slope)}
    for leg in (0, 1):
        a, b = thigh[i, leg], shank[i, leg]
        poses[f"walker/thigh{leg}"] = _transform(hx, hz, a, slope)
        kx, kz = hx - thigh_l * math.sin(a), hz - thigh_l * math.cos(a)
        poses[f"walker/shank{leg}"] = _transform(kx, kz, b, slope)
    return poses


def frame_samples(trajectory: WalkTrajectory) -> np.ndarray:
    """The sample shown in each replay frame (:data:`REPLAY_FPS`), (frames,)."""
    t = trajectory.t
    n = max(2, int((t[-1] - t[0]) * REPLAY_FPS) + 1)
    return np.clip(np.searchsorted(t, np.linspace(t[0], t[-1], n)), 0, len(t) - 1)


#: The node that holds the slope and the walker (moved to keep the hip in view).
WALK_ROOT = "walk"


def following(models: Models, trajectory: WalkTrajectory, i: int) -> np.ndarray:
    """The pose (4, 4) of :data:`WALK_ROOT` at sample ``i``: the scene shifted so that the
    hip is at the viewer's origin (the camera's target)."""
    hx, hz = trajectory.hip(models.parameters.leg_length)[i]
    T = np.eye(4)
    T[:3, 3] = -_transform(hx, hz, 0.0, models.slope)[:3, 3]
    return T


#: The step-and-time label's resolution (s).
LABEL_SPACING_S = 0.1


def _label_texts(trajectory: WalkTrajectory) -> list[tuple[float, str]]:
    """``(from time s, text)`` of the labels: the step and the time, every 0.1 s."""
    t0, t1 = float(trajectory.t[0]), float(trajectory.t[-1])
    starts = trajectory.step_starts
    out = []
    for k in range(int(math.floor((t1 - t0) / LABEL_SPACING_S)) + 1):
        at = t0 + k * LABEL_SPACING_S
        step = int(np.searchsorted(starts, at, side="right"))
        out.append((at, f"step {step}   t = {at - t0:.1f} s"))
    return out


def draw_walk(viewer: meshcat.Visualizer, models: Models, trajectory: WalkTrajectory) -> float:
    """Draw the walker, its slope and the animation of ``trajectory`` in ``viewer`` (a live
    one, or one recording for :func:`replay_html`): the slope and the walker under
    :data:`WALK_ROOT`, shifted to keep the hip at the camera's target, and a label of the
    step and the time; returns the animation's length (s)."""
    length = models.parameters.leg_length
    slope = models.slope
    colors = (0x3366CC, 0xCC6633)
    thigh_l, shank_l = _segments(models)
    scene = viewer[WALK_ROOT]
    for i in (0, 1):
        # each segment: a thin cylinder along its own -z, hanging from its joint
        for part, seg in (("thigh", thigh_l), ("shank", shank_l)):
            node = scene[f"walker/{part}{i}/rod"]
            material = mg.MeshLambertMaterial(color=colors[i])
            node.set_object(mg.Cylinder(seg, 0.015 * length), material)
            rod = np.eye(4)
            rod[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]  # three.js cylinders lie along y
            rod[2, 3] = -0.5 * seg
            node.set_transform(rod)
    scene["walker/hip"].set_object(
        mg.Sphere(0.05 * length), mg.MeshLambertMaterial(color=0x333333)
    )
    hips = trajectory.hip(length)
    extent = float(hips[-1, 0] - hips[0, 0]) + 2 * length
    scene["slope"].set_object(mg.Box([extent + 4 * length, 0.3, 0.01]),
                              mg.MeshLambertMaterial(color=0x999999))  # fmt: skip
    scene["slope"].set_transform(_transform(0.5 * extent - length, -0.005, 0.0, slope))
    viewer["/Grid"].set_property("visible", False)
    viewer["/Axes"].set_property("visible", False)
    viewer["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
    viewer["/Background"].set_property("bottom_color", [1.0, 1.0, 1.0])
    # a side view (from -y) of about three leg lengths of the origin, where the hip is kept
    # (the scene moves under the camera: meshcat's camera turns to look at the origin)
    viewer["/Cameras/default/rotated/<object>"].set_property(
        "position", [0.0, 0.0, float(3.0 * length)]
    )
    labels = _label_texts(trajectory)
    above = np.eye(4)
    above[:3, 3] = [0.0, -0.3 * length, 0.55 * length]
    viewer["label"].set_transform(above)
    for k, (_, text) in enumerate(labels):
        plane, material = text_label(text, 0.1 * length)
        viewer[f"label/{k}"].set_object(plane, material)
        viewer[f"label/{k}"].set_transform(facing_minus_y())
        viewer[f"label/{k}"].set_property("visible", k == 0)
    t = trajectory.t
    anim = manim.Animation(default_framerate=REPLAY_FPS)
    shown = -1
    for k, i in enumerate(frame_samples(trajectory)):
        with anim.at_frame(viewer, k) as frame:
            for path, pose in segment_poses(models, trajectory, int(i)).items():
                frame[f"{WALK_ROOT}/{path}"].set_transform(pose)
            frame[WALK_ROOT].set_transform(following(models, trajectory, int(i)))
            now = int(np.searchsorted([at for at, _ in labels], t[i] - t[0] + 1e-9)) - 1
            # a label shows from its time on: discrete visibility keys, every label's at the
            # first frame (a track holds its first key's value before it), then the changes
            changed = range(len(labels)) if k == 0 else {now, shown} - {-1}
            if now != shown:
                for j in changed:
                    frame[f"label/{j}"].set_property("visible", "boolean", j == now)
                shown = now
    viewer.set_animation(anim, play=True, repetitions=100000)
    return float(t[-1] - t[0])
