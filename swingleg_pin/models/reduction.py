"""Any URDF reduced to one sagittal leg: lock, check, turn, mount.

The full model is built without a floating base (its root link fixed to the
world). Every joint other than the chosen chain (hip, knee and optionally an
ankle) is locked at a configuration with ``pinocchio.buildReducedModel``: the
bodies below the chain (foot, toes) become rigid parts of the last kept link,
the rest (trunk, other legs, arms) is welded to the world and dropped from the
swing leg, as for the ``human`` leg. The chain's axes must then be parallel.

The reduced leg is mounted under a rotation ``R`` (world <- file) chosen so that
the chain's axis is the world's +-y, the component of gravity normal to that
axis points along -z, and x is the file's forward direction; the hip joint is
put at the world origin. Gravity keeps its full vector: when the locked joints
tilt the leg's plane away from the vertical (Solo's or ANYmal's abducted hips in
their standing posture) its component along the axis, which does no work on the
chain, is kept along y, so the reduced dynamics equal the full model's exactly;
:attr:`Mount.tilt` reports the angle. With ``movable=True`` the leg hangs from
Case B's prismatic hip origin (``hip_x`` forward, ``hip_z`` up, massless).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import SupportsFloat

import numpy as np
import pinocchio as pin

from swingleg_pin.errors import InvalidParameterError, MissingJointError, ModelFileError
from swingleg_pin.models.mounting import mount_leg

#: Largest angle (rad) between two chain axes that still counts as parallel.
PARALLEL_TOLERANCE_RAD = 1e-6

_AXES = {"x": 0, "y": 1, "z": 2}


def axis_vector(text: str, what: str) -> np.ndarray:
    """A signed coordinate axis (``"z"``, ``"-y"``, ``"+x"``) as a unit vector."""
    sign = -1.0 if text.startswith("-") else 1.0
    key = text.lstrip("+-")
    if key not in _AXES or len(text) - len(key) > 1:
        raise InvalidParameterError(f"{what} must be one of x, y, z (signed), got {text!r}")
    out = np.zeros(3)
    out[_AXES[key]] = sign
    return out


@dataclass(frozen=True)
class Mount:
    """How a reduced leg was placed in our frame.

    Attributes:
        rotation: ``R`` (3, 3), world <- file.
        hip: the hip joint's position in the file's world at the locked posture (m).
        tilt: angle (rad) between gravity and the leg's plane (0: sagittal).
        gravity: gravity in our world (m/s^2), (3,).
        locked: the locked joints' values, name -> value (rad or m).
    """

    rotation: np.ndarray
    hip: np.ndarray
    tilt: float
    gravity: np.ndarray
    locked: dict[str, float]


def lock_configuration(
    full: pin.Model,
    chain: Sequence[str],
    lock: object,
    postures: Mapping[str, np.ndarray],
    source: str,
) -> np.ndarray:
    """The full configuration the other joints are locked at.

    ``lock``: ``"zero"`` (the URDF's zero), the name of a reference posture
    (``postures``, from the robot's SRDF; ``"reference"`` is the robot's default
    one, given in ``postures`` under that key too), or ``{joint: value}`` (rad, m;
    every joint not named at zero).
    """
    if isinstance(lock, str):
        if lock == "zero":
            return pin.neutral(full)
        if lock in postures:
            return np.array(postures[lock], dtype=float)
        raise InvalidParameterError(
            f"{source}: lock={lock!r} is not 'zero', a dict of joint values, or a reference "
            f"posture of this model (its postures: {sorted(postures) or 'none, no SRDF'})"
        )
    if not isinstance(lock, Mapping):
        raise InvalidParameterError(
            f"{source}: lock must be 'zero', a posture name or a dict {{joint: value}}, "
            f"got {lock!r}"
        )
    q = pin.neutral(full)
    for name, value in lock.items():
        if not isinstance(name, str) or not full.existJointName(name):
            raise MissingJointError(f"{source}: lock names no joint {name!r}")
        if name in chain:
            raise InvalidParameterError(
                f"{source}: lock names {name!r}, a joint of the leg's chain {list(chain)}: "
                "it is not locked"
            )
        x = _as_float(value)
        if not math.isfinite(x):
            raise InvalidParameterError(
                f"{source}: lock value of joint {name!r} must be a finite number, got {value!r}"
            )
        joint = full.joints[full.getJointId(name)]
        if joint.nq == 2 and joint.nv == 1:  # a continuous joint: (cos, sin)
            q[joint.idx_q : joint.idx_q + 2] = (math.cos(x), math.sin(x))
            continue
        if joint.nq != 1:
            raise InvalidParameterError(
                f"{source}: joint {name!r} ({joint.shortname()}) cannot be locked by one value"
            )
        lo, hi = full.lowerPositionLimit[joint.idx_q], full.upperPositionLimit[joint.idx_q]
        if not lo - 1e-12 <= x <= hi + 1e-12:
            raise InvalidParameterError(
                f"{source}: lock value {x:g} of joint {name!r} is outside its URDF limits "
                f"[{lo:g}, {hi:g}]"
            )
        q[joint.idx_q] = x
    return q


def _check_chain(full: pin.Model, chain: Sequence[str], source: str) -> list[int]:
    ids = []
    for role, name in zip(("hip", "knee", "ankle"), chain, strict=False):
        if not full.existJointName(name):
            names = [full.names[j] for j in range(1, full.njoints)]
            raise MissingJointError(
                f"{source}: no joint named {name!r} for the {role}; joints: {names}"
            )
        jid = full.getJointId(name)
        joint = full.joints[jid]
        if joint.nq != 1 or joint.nv != 1:
            raise ModelFileError(
                f"{source}: the {role} joint {name!r} ({joint.shortname()}) is not a revolute "
                "joint with limits (nq = nv = 1)"
            )
        ids.append(jid)
    for parent, child in zip(ids, ids[1:], strict=False):
        if parent not in full.supports[child]:
            raise ModelFileError(
                f"{source}: joint {full.names[child]!r} is not below {full.names[parent]!r}: "
                "the hip, knee and ankle must form one chain, root first"
            )
    return ids


def _axes(full: pin.Model, q: np.ndarray, ids: Sequence[int]) -> list[np.ndarray]:
    """World axes of revolute joints ``ids`` at ``q`` (unit vectors)."""
    data = full.createData()
    pin.computeJointJacobians(full, data, q)
    out = []
    for jid in ids:
        jac = pin.getJointJacobian(full, data, jid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        col = jac[:, full.joints[jid].idx_v]
        if np.linalg.norm(col[3:]) < 0.5:
            raise ModelFileError(f"joint {full.names[jid]!r} is prismatic, not revolute")
        out.append(col[3:] / np.linalg.norm(col[3:]))
    return out


def reduce_to_leg(
    full: pin.Model,
    chain: Sequence[str],
    q_lock: np.ndarray,
    source: str,
    up: np.ndarray,
    forward: np.ndarray,
    movable: bool = False,
    geometries: Sequence[pin.GeometryModel] = (),
) -> tuple[pin.Model, list[pin.GeometryModel], Mount]:
    """The chain of ``full`` as a sagittal leg in our frame (see the module doc).

    Returns ``(model, [visual, collision] or [], mount)``.
    """
    ids = _check_chain(full, chain, source)
    axes = _axes(full, q_lock, ids)
    for jid, axis in zip(ids[1:], axes[1:], strict=True):
        angle = math.atan2(
            float(np.linalg.norm(np.cross(axes[0], axis))), abs(float(axes[0] @ axis))
        )
        if angle > PARALLEL_TOLERANCE_RAD:
            raise ModelFileError(
                f"{source}: after locking, joint {full.names[jid]!r} turns about "
                f"{np.round(axis, 6).tolist()} and {full.names[ids[0]]!r} about "
                f"{np.round(axes[0], 6).tolist()} ({angle:.3g} rad apart, tolerance "
                f"{PARALLEL_TOLERANCE_RAD:g}): a sagittal leg's joints turn about one axis "
                "(choose other joints, or lock the joints between them elsewhere)"
            )
    a = axes[0]
    g_full = np.asarray(full.gravity.linear, dtype=float)
    g_norm = float(np.linalg.norm(g_full)) or 9.81
    down = -up / np.linalg.norm(up)
    normal = down - (down @ a) * a
    if np.linalg.norm(normal) < 1e-6:
        raise ModelFileError(
            f"{source}: the chain turns about {np.round(a, 6).tolist()}, the file's vertical "
            f"({np.round(up, 6).tolist()}): gravity does no work in its plane. If the file's up "
            "axis is another one (a Y-up model), pass up='y'"
        )
    ez = -normal / np.linalg.norm(normal)
    ey = a if float(np.cross(a, ez) @ forward) >= 0.0 else -a
    ex = np.cross(ey, ez)
    rotation = np.vstack([ex, ey, ez])
    tilt = math.asin(min(1.0, abs(float(down @ a))))

    data = full.createData()
    pin.forwardKinematics(full, data, q_lock)
    hip = data.oMi[ids[0]].translation.copy()
    lock_ids = [j for j in range(1, full.njoints) if j not in ids]
    locked = {}
    for j in lock_ids:
        joint = full.joints[j]
        if joint.nq == 1:
            locked[full.names[j]] = float(q_lock[joint.idx_q])
        elif joint.nq == 2 and joint.nv == 1:
            c, s = q_lock[joint.idx_q : joint.idx_q + 2]
            locked[full.names[j]] = math.atan2(float(s), float(c))
    try:
        if geometries:
            reduced, geoms = pin.buildReducedModel(full, list(geometries), lock_ids, q_lock)
            geoms = list(geoms)
        else:
            reduced, geoms = pin.buildReducedModel(full, lock_ids, q_lock), []
    except (ValueError, RuntimeError) as exc:
        raise ModelFileError(f"{source}: Pinocchio cannot reduce the model: {exc}") from None
    placement = pin.SE3(rotation, -rotation @ hip)
    model, geoms = mount_leg(reduced, geoms, movable, placement, reduced.name or "leg")
    gravity = g_norm * (rotation @ down)
    model.gravity = pin.Motion(gravity, np.zeros(3))
    return model, geoms, Mount(rotation, hip, tilt, gravity, locked)


def _as_float(value: object) -> float:
    """``value`` as a float; NaN when it is not a number."""
    if not isinstance(value, SupportsFloat | str):
        return math.nan
    try:
        return float(value)
    except ValueError:
        return math.nan
