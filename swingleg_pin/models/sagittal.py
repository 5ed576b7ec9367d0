"""A sagittal Pinocchio model turned into a :class:`~swingleg_pin.leg.Leg`: its joints' roles, axes
and angles."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from swingleg_pin.conventions import AbsoluteMap
from swingleg_pin.errors import MissingJointError, ModelFileError
from swingleg_pin.leg import Leg, LegJoints

#: Largest angle (rad) between a revolute axis and the sagittal normal (world y), or a
#: prismatic axis and x or z; a larger tilt is refused (write pi/2 with enough digits).
AXIS_TOLERANCE_RAD = 1e-6


def _joint_axes(model: pin.Model) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """Per joint: ``(kind, angular axis, linear axis)`` in the world at q = 0."""
    data = model.createData()
    q0 = pin.neutral(model)
    pin.computeJointJacobians(model, data, q0)
    out = []
    for j in range(1, model.njoints):
        jac = pin.getJointJacobian(model, data, j, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        # a one-coordinate model's Jacobian comes back as a vector (6,): as a matrix (6, nv)
        col = np.asarray(jac).reshape(6, model.nv)[:, model.joints[j].idx_v]
        kind = "revolute" if np.linalg.norm(col[3:]) > 0.5 else "prismatic"
        out.append((kind, col[3:].copy(), col[:3].copy()))
    return out


def _find_role(
    names: list[str], role: str, given: str | None, source: str, required: bool
) -> int | None:
    """Position in ``names`` of the joint playing ``role`` (by name), or None."""
    if given is not None:
        if given not in names:
            raise MissingJointError(
                f"{source}: no joint named {given!r} for the {role}; candidates: {names}"
            )
        return names.index(given)
    candidates = [n for n in names if n.lower() == role] or [n for n in names if role in n.lower()]
    if len(candidates) == 1:
        return names.index(candidates[0])
    if not candidates:
        if required:
            raise MissingJointError(
                f"{source}: no {role} joint (looked for a revolute joint named or containing "
                f"{role!r}); revolute joints: {names}. Pass {role}='<joint name>' to load_leg."
            )
        return None
    raise MissingJointError(
        f"{source}: several candidate {role} joints {candidates}; pass {role}='<joint name>'"
    )


def _distal_direction(
    model: pin.Model, data: pin.Data, joint: int, child: int | None, end: str | None = None
) -> np.ndarray:
    """World vector from a joint to its link's distal point at q = 0 (zeros if unknown).

    The distal point is the next joint, else the frame named ``end`` (a welded or locked
    ankle), else the farthest frame the joint carries.
    """
    origin = data.oMi[joint].translation
    if child is not None:
        return data.oMi[child].translation - origin
    if end is not None and model.existFrame(end):
        frame_id = model.getFrameId(end)
        if model.frames[frame_id].parentJoint == joint:
            return data.oMf[frame_id].translation - origin
    best = np.zeros(3)
    for frame_id, frame in enumerate(model.frames):
        if frame.parentJoint == joint:
            d = data.oMf[frame_id].translation - origin
            if np.linalg.norm(d) > np.linalg.norm(best) + 1e-12:
                best = d
    return best


def make_leg(
    model: pin.Model,
    name: str,
    source: Path | None,
    roles: dict[str, str | None],
    geometry_builder: Callable[[], tuple[pin.GeometryModel, pin.GeometryModel]] | None,
    required: Sequence[str],
    end: str | None = None,
) -> tuple[Leg, dict[int, float]]:
    """The leg of a sagittal model; ``end``: the frame at the last link's distal point
    (see :func:`_distal_direction`)."""
    label = str(source) if source is not None else name
    for j in range(1, model.njoints):
        jm = model.joints[j]
        if jm.nq != 1 or jm.nv != 1:
            raise ModelFileError(
                f"{label}: joint {model.names[j]!r} ({jm.shortname()}) has nq={jm.nq}, "
                f"nv={jm.nv}; only revolute and prismatic joints are supported "
                "(a 'continuous' joint must be written as 'revolute' with limits)"
            )
    axes = _joint_axes(model)
    names = tuple(model.names[j] for j in range(1, model.njoints))
    idx: dict[str, int | None] = {}
    for j in range(1, model.njoints):
        kind, _, lin = axes[j - 1]
        if kind != "prismatic":
            continue
        role = "hip_x" if abs(lin[0]) > 0.5 else "hip_z" if abs(lin[2]) > 0.5 else None
        off = 1.0 - abs(lin[0] if role == "hip_x" else lin[2]) if role else 1.0
        if role is None or role in idx or off > AXIS_TOLERANCE_RAD**2 / 2:
            raise ModelFileError(
                f"{label}: prismatic joint {model.names[j]!r} moves along "
                f"{np.round(lin, 9).tolist()}; a sagittal leg has at most one along x "
                f"(hip_x) and one along z (hip_z), each within {AXIS_TOLERANCE_RAD:g} rad"
            )
        idx[role] = model.joints[j].idx_v
    revolute_names = [
        model.names[j] for j in range(1, model.njoints) if axes[j - 1][0] == "revolute"
    ]
    free = list(revolute_names)
    for role in ("hip", "knee", "ankle"):
        pos = _find_role(free, role, roles.get(role), label, role in required)
        if pos is None:
            idx[role] = None
            continue
        jname = free.pop(pos)
        idx[role] = model.joints[model.getJointId(jname)].idx_v
    for role in ("hip_x", "hip_z"):
        idx.setdefault(role, None)

    ey = np.array([0.0, 1.0, 0.0])
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    revolute: list[tuple[int, float, float]] = []
    chain = [j for j in range(1, model.njoints) if axes[j - 1][0] == "revolute"]
    parent_angle = 0.0
    for n, j in enumerate(chain):
        kind, ang, lin = axes[j - 1]
        along = float(ang @ ey)
        tilt = math.atan2(float(np.linalg.norm(np.cross(ang, ey))), abs(along))
        if tilt > AXIS_TOLERANCE_RAD:
            raise ModelFileError(
                f"{label}: joint {model.names[j]!r} turns about {np.round(ang, 9).tolist()} "
                f"in the world frame, {tilt:.3g} rad off the sagittal normal +-y (tolerance "
                f"{AXIS_TOLERANCE_RAD:g} rad); sagittal legs need revolute axes along +-y "
                "(x forward, z up)"
            )
        sign = -1.0 if along > 0 else 1.0  # rotation about -y moves the distal end forward
        child = chain[n + 1] if n + 1 < len(chain) else None
        d = _distal_direction(model, data, j, child, end)
        angle = math.atan2(d[0], -d[2]) if np.hypot(d[0], d[2]) > 1e-9 else parent_angle
        revolute.append((model.joints[j].idx_v, sign, angle - parent_angle))
        parent_angle = angle
    amap = AbsoluteMap.from_chain(model.nv, revolute)
    hip = idx["hip"]
    if hip is None:  # the inverted pendulum's "hip" is its second joint: always found
        raise ModelFileError(f"{label}: no hip joint")
    joints = LegJoints(
        names=names,
        hip=hip,
        knee=idx["knee"],
        ankle=idx["ankle"],
        hip_x=idx["hip_x"],
        hip_z=idx["hip_z"],
    )
    leg = Leg(
        name=name,
        model=model,
        joints=joints,
        absolute_map=amap,
        source=source,
        geometry_builder=geometry_builder,
    )
    signs = {i: s for i, s, _ in revolute}
    return leg, signs
