"""One loader for the built-in legs and for users' URDFs: :func:`load_leg`."""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Callable, Sequence
from functools import partial
from pathlib import Path

import numpy as np
import pinocchio as pin
from lxml import etree

from swingleg_pin.conventions import AbsoluteMap
from swingleg_pin.errors import (
    InputFileError,
    InvalidParameterError,
    InvalidStateError,
    LegFileNotFoundError,
    MissingJointError,
    ModelFileError,
    ResourceLimitError,
    UnknownModelError,
)
from swingleg_pin.forces import (
    ForceLayer,
    KneeStop,
    LimitStop,
    SelfImpactParameters,
    ViscousDamping,
)
from swingleg_pin.leg import Leg, LegJoints
from swingleg_pin.limits import MAX_URDF_BYTES
from swingleg_pin.models import generator
from swingleg_pin.models.anthropometry import Subject, anthropometric_spec
from swingleg_pin.models.human import build_human_leg
from swingleg_pin.models.reduction import axis_vector, lock_configuration, reduce_to_leg
from swingleg_pin.models.robots import ROBOT_LEGS, robot_files, robot_leg_joints
from swingleg_pin.validation import (
    finite,
    flag,
    non_negative,
    read_text_file,
    real,
    real_array,
)

#: The built-in legs that load without options (``swingleg info`` shows them).
BUILTIN_LEGS = ("fixed", "movable", "inverted", "human")
#: Every name :func:`load_leg` takes besides file paths: the built-in legs, a subject's
#: ``anthropometric`` leg and example-robot-data's robots (``"solo12"`` or ``"solo12:FL"``).
LEG_NAMES = BUILTIN_LEGS + ("anthropometric",) + tuple(ROBOT_LEGS)

#: Largest angle (rad) between a revolute axis and the sagittal normal (world y), or a
#: prismatic axis and x or z; a larger tilt is refused (write pi/2 with enough digits).
AXIS_TOLERANCE_RAD = 1e-6
#: Relative tolerance of the inertia checks (positive semi-definite, triangle inequality).
INERTIA_TOLERANCE = 1e-9

_GEOMETRY_KEYS = ("m1", "m2", "l1", "l2")
_STOP_KEYS = ("k", "c", "r", "r_force", "switch")
_ROLE_KEYS = ("hip", "knee", "ankle", "hip_x", "hip_z")
_HUMAN_KEYS = ("side", "leg", "ankle_joint", "movable")
_ANTHROPOMETRIC_KEYS = ("height", "mass", "sex", "table", "ankle_joint", "movable")
_REDUCTION_KEYS = ("lock", "base", "up", "forward", "srdf")
_ROBOT_KEYS = ("leg", "ankle_joint", "lock", "base", "hip", "knee", "ankle")
_COMMON_KEYS = ("knee_stop", "stop_angle", "joint_damping", "limit_stops") + _STOP_KEYS


def split_leg_name(name: str) -> tuple[str, str | None]:
    """``("solo12", "FL")`` of ``"solo12:FL"`` (a robot's or the human's leg).

    Any other name or path is ``(name, None)``.
    """
    base, sep, leg = name.partition(":")
    if sep and leg and (base in ROBOT_LEGS or base == "human"):
        return base, leg
    return name, None


def is_leg_name(name: str) -> bool:
    """True if ``name`` is a leg of :data:`LEG_NAMES` (with or without ``:LEG``), not a path."""
    return split_leg_name(name)[0] in LEG_NAMES


def urdf_directory() -> Path:
    """Directory holding the committed URDFs.

    ``pip install .`` installs them as ``swingleg_pin/urdf``; in a source tree
    (or an editable install) they are the repository's top-level ``urdf/``.
    """
    package = Path(__file__).resolve().parents[1]
    installed = package / "urdf"
    if (installed / "fixed.urdf").exists():
        return installed
    return package.parent / "urdf"


def _parse_xml(
    xml: str, source: str, base_dir: Path | None, inertia_of: set[str] | None = None
) -> None:
    """Refuse a malformed URDF, impossible inertias (of every link, or of ``inertia_of``'s
    links) and missing meshes."""
    try:
        root = etree.fromstring(xml.encode())
    except etree.XMLSyntaxError as exc:
        raise ModelFileError(f"{source}: malformed URDF (XML error: {exc})") from None
    if root.tag != "robot":
        raise ModelFileError(f"{source}: not a URDF (root element <{root.tag}>, expected <robot>)")
    for link in root.iter("link"):
        if inertia_of is None or link.get("name") in inertia_of:
            _check_inertial(link, source)
        if base_dir is not None:
            _check_meshes(link, source, base_dir)


def _attribute_number(element: etree._Element, key: str, source: str, where: str) -> float:
    text = element.get(key, "0")
    try:
        return float(text)
    except ValueError:
        raise ModelFileError(f"{source}: {where}: {key}={text!r} is not a number") from None


def _check_inertial(link: etree._Element, source: str) -> None:
    """Refuse a link whose declared mass or inertia no rigid body can have."""
    inertial = link.find("inertial")
    if inertial is None:
        return  # a massless link (a frame): allowed, the leg as a whole is checked later
    where = f"link {link.get('name')!r}"
    mass_el = inertial.find("mass")
    if mass_el is None:
        raise ModelFileError(f"{source}: {where}: <inertial> without <mass>")
    mass = _attribute_number(mass_el, "value", source, f"{where} <mass>")
    if not (math.isfinite(mass) and mass > 0.0):
        raise ModelFileError(f"{source}: {where}: mass must be finite and > 0 kg, got {mass}")
    inertia_el = inertial.find("inertia")
    if inertia_el is None:
        return  # a point mass
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    ixx, ixy, ixz, iyy, iyz, izz = (
        _attribute_number(inertia_el, k, source, f"{where} <inertia>") for k in keys
    )
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    if not np.all(np.isfinite(inertia)):
        raise ModelFileError(f"{source}: {where}: inertia has non-finite entries")
    moments = np.linalg.eigvalsh(inertia)
    tol = INERTIA_TOLERANCE * max(1.0, float(np.abs(moments).max()))
    if moments[0] < -tol:
        raise ModelFileError(
            f"{source}: {where}: inertia is not positive semi-definite (principal moments "
            f"{np.round(moments, 12).tolist()} kg m^2)"
        )
    if moments[0] + moments[1] < moments[2] - tol:
        raise ModelFileError(
            f"{source}: {where}: inertia violates the triangle inequality (principal moments "
            f"{np.round(moments, 12).tolist()} kg m^2: I1 + I2 < I3, no rigid body has it)"
        )


def _mesh_candidates(filename: str, base_dir: Path) -> list[Path]:
    """Where a URDF mesh ``filename`` may be, as Pinocchio looks for it."""
    if filename.startswith("package://"):
        rest = filename[len("package://") :]
        roots = [base_dir, *base_dir.parents]
        roots += [Path(p) for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
        # package://pkg/sub/file: a directory named pkg under a root, or the root itself
        pkg, _, sub = rest.partition("/")
        return [r / rest for r in roots] + [r / sub for r in roots if r.name == pkg]
    if filename.startswith("file://"):
        return [Path(filename[len("file://") :])]
    path = Path(filename)
    return [path if path.is_absolute() else base_dir / path]


def _check_meshes(link: etree._Element, source: str, base_dir: Path) -> None:
    """Refuse a link whose visual or collision mesh file does not exist."""
    for mesh in link.iterfind("./*/geometry/mesh"):
        filename = mesh.get("filename", "")
        if not any(c.is_file() for c in _mesh_candidates(filename, base_dir)):
            kind = mesh.getparent().getparent().tag
            raise ModelFileError(
                f"{source}: link {link.get('name')!r}: {kind} mesh {filename!r} not found "
                f"(looked relative to {base_dir} and in ROS_PACKAGE_PATH)"
            )


def _build_model(
    xml: str, source: str, base_dir: Path | None = None, inertia_of: set[str] | None = None
) -> pin.Model:
    _parse_xml(xml, source, base_dir, inertia_of)
    try:
        return pin.buildModelFromXML(xml)
    except (ValueError, RuntimeError, IndexError) as exc:
        raise ModelFileError(f"{source}: Pinocchio cannot build a model: {exc}") from None


def _joint_axes(model: pin.Model) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """Per joint: ``(kind, angular axis, linear axis)`` in the world at q = 0."""
    data = model.createData()
    q0 = pin.neutral(model)
    pin.computeJointJacobians(model, data, q0)
    out = []
    for j in range(1, model.njoints):
        col = pin.getJointJacobian(model, data, j, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[
            :, model.joints[j].idx_v
        ]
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


def _make_leg(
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
    joints = LegJoints(names=names, **idx)  # type: ignore[arg-type]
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


def _knee_offset(leg: Leg) -> float:
    """``o`` of the hyperextension angle ``h = theta2 - theta1 = direction q_knee + o``."""
    knee, hip = leg.joints.knee, leg.joints.hip
    assert knee is not None
    return float(leg.absolute_map.offset[knee] - leg.absolute_map.offset[hip])


def _stop_coordinate(leg: Leg, direction: float, stop_angle: float) -> float:
    """The knee joint coordinate at hyperextension angle ``stop_angle`` (rad)."""
    return direction * (stop_angle - _knee_offset(leg))


def with_knee_stop(leg: Leg, params: SelfImpactParameters, stop_angle: float | None = None) -> Leg:
    """A copy of ``leg`` whose knee stop has ``params`` (and engages at ``stop_angle``, rad of
    hyperextension, if given), as ``load_leg(..., knee_stop=params, stop_angle=...)`` builds it.

    The Pinocchio model is shared (it is not changed); the other layers are kept,
    and joint-limit stops that had the knee stop's parameters (the default of
    ``limit_stops=True``) get ``params`` too, as ``load_leg`` gives them.
    Cheaper than loading the URDF again: what a parameter study does per cell.
    """
    stop = leg.stop
    if stop is None:
        raise InvalidParameterError(f"leg {leg.name!r} has no knee stop to set")
    position = (
        stop.stop_position
        if stop_angle is None
        else _stop_coordinate(leg, stop.direction, finite(stop_angle, "stop angle (rad)"))
    )
    new = KneeStop(stop.index, stop.direction, position, params, stop.name)
    layers: list[ForceLayer] = []
    for layer in leg.layers:
        if layer is stop:
            layers.append(new)
        elif isinstance(layer, LimitStop) and layer.params == stop.params:
            layers.append(dataclasses.replace(layer, params=params))
        else:
            layers.append(layer)
    return dataclasses.replace(leg, layers=layers)


def _stop_parameters(options: dict[str, object]) -> SelfImpactParameters:
    """The knee stop's parameters of ``load_leg``'s options (Table 1 where not given)."""
    stop_opt = options.get("knee_stop", True)
    if isinstance(stop_opt, SelfImpactParameters):
        return stop_opt
    kw = {}
    for key, field in (
        ("k", "stiffness"),
        ("c", "damping"),
        ("r", "sharpness"),
        ("r_force", "force_sharpness"),
        ("switch", "switch"),
    ):
        if key in options:
            kw[field] = options[key]
    return SelfImpactParameters(**kw)  # type: ignore[arg-type]


#: Limits this far from zero (rad) or farther mean "no limit" (Pinocchio's default for a
#: joint without one is 1.8e308): no stop is installed there, and a knee without a limit
#: gets its stop at the straight knee. Every other URDF limit is a stop, however wide
#: (Solo's and ANYmal's +-10 rad are, as their files say).
NO_LIMIT_RAD = 1e10


def _limit_stops(
    leg: Leg, knee_stop: KneeStop | None, option: object, base: SelfImpactParameters
) -> list[ForceLayer]:
    """A self-impact stop at each finite limit of the revolute joints (see :func:`load_leg`).

    The knee's limit on its stop's side is the knee stop itself (it is not doubled,
    even where ``stop_angle`` moved the knee stop off the limit).
    """
    if option is True:
        chosen: dict[str, object] = {}
    elif isinstance(option, dict):
        chosen = dict(option)
    else:
        raise InvalidParameterError(
            "load_leg option limit_stops must be True, False or a dict {stop name: "
            f"SelfImpactParameters}}, got {option!r}"
        )
    model = leg.model
    stops: list[ForceLayer] = []
    names = []
    for i in leg.joints.revolute:
        jname = leg.joints.names[i]
        iq = model.joints[model.getJointId(jname)].idx_q
        for end, position, direction in (
            ("lower", float(model.lowerPositionLimit[iq]), -1.0),
            ("upper", float(model.upperPositionLimit[iq]), 1.0),
        ):
            if not (math.isfinite(position) and abs(position) < NO_LIMIT_RAD):
                continue
            if knee_stop is not None and i == knee_stop.index and direction == knee_stop.direction:
                continue
            name = f"{jname}:{end}"
            names.append(name)
            params = chosen.pop(name, base)
            if not isinstance(params, SelfImpactParameters):
                raise InvalidParameterError(
                    f"load_leg option limit_stops[{name!r}] must be SelfImpactParameters, "
                    f"got {params!r}"
                )
            stops.append(LimitStop(i, direction, position, params, name))
    if chosen:
        raise InvalidParameterError(
            f"load_leg option limit_stops names no stop of leg {leg.name!r}: {sorted(chosen)}; "
            f"its limit stops: {names}"
        )
    return stops


def _urdf_damping(leg: Leg) -> list[ForceLayer]:
    """The URDF's ``<dynamics damping>`` of the revolute joints as a viscous layer (or none)."""
    model = leg.model
    rev = leg.joints.revolute
    ids = [model.joints[model.getJointId(leg.joints.names[i])].idx_v for i in rev]
    coeffs = [float(model.damping[j]) for j in ids]
    if not any(c > 0.0 for c in coeffs):
        return []
    return [ViscousDamping(indices=rev, coefficients=tuple(coeffs), name="urdf_damping")]


def _install_layers(
    leg: Leg, signs: dict[int, float], options: dict[str, object], default_limit_stops: bool = False
) -> None:
    layers: list[ForceLayer] = []
    knee_stop: KneeStop | None = None
    knee = leg.joints.knee
    stop_opt = options.get("knee_stop", True)
    if knee is not None and stop_opt is not False and stop_opt is not None:
        params = _stop_parameters(options)
        direction = signs[knee]
        if "stop_angle" in options and options["stop_angle"] is not None:
            h_stop = finite(options["stop_angle"], "load_leg option stop_angle (rad)")
            stop_q = _stop_coordinate(leg, direction, h_stop)
        else:
            o_knee = _knee_offset(leg)
            jid = leg.model.getJointId(leg.joints.names[knee])
            iq = leg.model.joints[jid].idx_q
            limit = (
                leg.model.upperPositionLimit[iq]
                if direction > 0
                else leg.model.lowerPositionLimit[iq]
            )
            stop_q = (
                float(limit)
                if math.isfinite(limit) and abs(limit) < NO_LIMIT_RAD
                else direction * -o_knee
            )
        knee_stop = KneeStop(index=knee, direction=direction, stop_position=stop_q, params=params)
        layers.append(knee_stop)
    elif any(k in options for k in _STOP_KEYS + ("stop_angle",)) and knee is None:
        raise InvalidParameterError(f"leg {leg.name!r} has no knee, so no knee stop to configure")
    limit_opt = options.get("limit_stops", default_limit_stops)
    if limit_opt is not False and limit_opt is not None:
        base = knee_stop.params if knee_stop is not None else _stop_parameters(options)
        layers += _limit_stops(leg, knee_stop, limit_opt, base)
    damping = options.get("joint_damping")
    if damping is None:
        layers += _urdf_damping(leg)
    else:
        rev = leg.joints.revolute
        try:
            values = real_array(damping, "load_leg option joint_damping (N m s/rad)")
            coeffs = np.broadcast_to(values, (len(rev),))
        except (InvalidStateError, ValueError):
            raise InvalidParameterError(
                f"load_leg option joint_damping must be one number or {len(rev)} (one per "
                f"revolute joint {[leg.joints.names[i] for i in rev]}), got {damping!r}"
            ) from None
        for b in coeffs:
            non_negative(b, "joint damping (load_leg option joint_damping, N m s/rad)")
        layers.append(ViscousDamping(indices=rev, coefficients=tuple(float(b) for b in coeffs)))
    leg.layers = layers


def _human_geometry(
    side: str, with_ankle: bool, movable: bool
) -> tuple[pin.GeometryModel, pin.GeometryModel]:
    """Visual and collision geometry of the human leg (module level: picklable)."""
    _, geoms, _, _ = build_human_leg(side, with_ankle, movable, geometry=True)
    return geoms[0], geoms[1]


def _package_dirs(source: Path) -> tuple[str, ...]:
    """Where a URDF's ``package://`` meshes may be, as :func:`_check_meshes` looks for them:
    the file's folder and every folder above it, then ``ROS_PACKAGE_PATH``."""
    folder = source.resolve().parent
    ros = [p for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
    return tuple(str(d) for d in (folder, *folder.parents)) + tuple(ros)


def _urdf_geometry(
    model: pin.Model, xml: str, package_dirs: tuple[str, ...]
) -> tuple[pin.GeometryModel, pin.GeometryModel]:
    """Visual and collision geometry of a URDF leg (module level: picklable)."""
    try:
        return tuple(
            pin.buildGeomFromUrdfString(model, xml, t, package_dirs=list(package_dirs))
            for t in (pin.GeometryType.VISUAL, pin.GeometryType.COLLISION)
        )
    except (ValueError, RuntimeError) as exc:
        raise ModelFileError(f"{model.name}: Pinocchio cannot build its geometry: {exc}") from None


def load_leg(name_or_path: str | Path, **overrides: object) -> Leg:
    """Load a built-in leg, a subject's leg, a robot's leg or a user URDF as a :class:`Leg`.

    Three routes (docs/legs.md): a generated or built-in leg; ``"anthropometric"``,
    a subject's leg from a standard table; any URDF (example-robot-data's robots by
    name, or a file) reduced to one sagittal leg.

    Args:
        name_or_path: ``"fixed"`` (seed 000 Case A), ``"movable"`` (Case B),
            ``"inverted"`` (seed 001), ``"human"`` (example-robot-data's human,
            ``"human:left"`` its left leg), ``"anthropometric"``, a robot of
            :data:`~swingleg_pin.models.robots.ROBOT_LEGS` (``"solo12"``,
            ``"solo12:HR"``, ``"anymal"``, ``"go1"``, ``"a1"``, ``"talos"``), or a
            path to a URDF.
        **overrides:
            ``m1, m2, l1, l2`` (kg, m): regenerate a seed leg with other masses
            and lengths (``fixed``, ``movable``, ``inverted``).
            ``knee_stop``: ``False`` to leave out the self-impact layer, or a
            :class:`SelfImpactParameters`. ``k, c, r, r_force, switch``:
            its parameters (Table 1 defaults). ``stop_angle``: knee
            hyperextension ``theta2 - theta1`` (rad) at which the stop engages
            (default: the knee's URDF limit, i.e. a straight knee for our legs).
            ``limit_stops``: a stop at each other finite URDF limit of the revolute
            joints (``"<joint>:lower"``, ``"<joint>:upper"``), the knee stop's law and
            parameters; ``True``, ``False``, or ``{stop name: SelfImpactParameters}``
            (default True for reduced legs, else False).
            ``joint_damping``: viscous damping of the revolute joints (N m s/rad,
            scalar or one per joint; default the URDF's ``<dynamics damping>``).
            ``hip, knee, ankle, hip_x, hip_z``: joint names in a user URDF.
            ``side`` or ``leg`` (``"right"``/``"left"``), ``ankle_joint`` (keep the
            ankle), ``movable`` (add hip-origin joints): ``human``.
            ``height`` (m), ``mass`` (kg), ``sex`` (``"male"``/``"female"``),
            ``table`` (``"de_leva"``/``"winter"``), ``ankle_joint``, ``movable``:
            ``anthropometric``.
            ``leg`` (which leg), ``ankle_joint`` (keep an ankle, Talos), ``lock``
            (``"reference"``: the robot's SRDF posture, default; ``"zero"``; another
            posture name; or ``{joint: value}`` in rad or m, the others at zero),
            ``base`` (``"fixed"``, or ``"movable"`` for Case B's hip origin), or
            ``hip, knee`` (and ``ankle``) for a chain of one's own: robots.
            A URDF file is reduced when ``lock``, ``base`` or ``up`` is given or it
            has joints besides the named hip and knee (and ankle): ``lock``
            (default ``"zero"``; posture names from ``srdf=PATH`` or the SRDF found
            next to the file, docs/legs.md), ``base``,
            ``up`` (the file's up axis, default ``"z"``), ``forward`` (default ``"x"``).

    Raises:
        UnknownModelError, LegFileNotFoundError, ModelFileError, MissingJointError,
        InvalidParameterError.

    Example:
        >>> from swingleg_pin import load_leg
        >>> load_leg("human").joints.names
        ('right_hip_Z', 'right_knee_Z')
        >>> load_leg("fixed", k=40.0, stop_angle=0.02).stop.params.stiffness
        40.0
        >>> load_leg("solo12", leg="FL").joints.names
        ('FL_HFE', 'FL_KFE')
        >>> round(load_leg("anthropometric", height=1.75, mass=70.0).model.inertias[1].mass, 3)
        9.912
    """
    key, sub_leg = split_leg_name(str(name_or_path))
    options = dict(overrides)
    if sub_leg is not None:
        if "leg" in options or "side" in options:
            raise InvalidParameterError(
                f"load_leg({str(name_or_path)!r}) names its leg; do not also pass leg= or side="
            )
        options["leg"] = sub_leg
    if key in ROBOT_LEGS:
        allowed = set(_COMMON_KEYS) | set(_ROBOT_KEYS)
    elif key == "anthropometric":
        allowed = set(_COMMON_KEYS) | set(_ANTHROPOMETRIC_KEYS)
    elif key in BUILTIN_LEGS:
        allowed = set(_COMMON_KEYS)
        allowed |= set(_HUMAN_KEYS) if key == "human" else set(_GEOMETRY_KEYS)
    else:
        allowed = set(_COMMON_KEYS) | set(_ROLE_KEYS) | set(_REDUCTION_KEYS)
    unknown = sorted(set(options) - allowed)
    if unknown:
        raise InvalidParameterError(
            f"load_leg({key!r}): unknown option(s) {unknown}; accepted: {sorted(allowed)}"
        )

    _check_options(options)
    reduced = False
    if key in ROBOT_LEGS:
        leg, signs = _load_robot(key, options)
        reduced = True
    elif key == "human":
        if "leg" in options and "side" in options:
            raise InvalidParameterError("load_leg('human'): pass side= or leg=, not both")
        side = str(options.get("leg", options.get("side", "right")))
        with_ankle = flag(options.get("ankle_joint", False), "load_leg option ankle_joint")
        movable = flag(options.get("movable", False), "load_leg option movable")
        model, _, urdf, kept = build_human_leg(side, with_ankle, movable)

        human_geometry = partial(_human_geometry, side, with_ankle, movable)
        roles = {"hip": kept[0], "knee": kept[1], "ankle": kept[2] if with_ankle else None}
        leg, signs = _make_leg(model, "human", urdf, roles, human_geometry, ("hip", "knee"))
    else:
        if key in ("fixed", "movable", "inverted", "anthropometric"):
            if key == "anthropometric":
                spec = anthropometric_spec(
                    _subject(options),
                    flag(options.get("ankle_joint", False), "load_leg option ankle_joint"),
                    flag(options.get("movable", False), "load_leg option movable"),
                )
                xml, source = generator.urdf_string(spec), None
            else:
                geo = {
                    k: real(options[k], f"load_leg option {k}")
                    for k in _GEOMETRY_KEYS
                    if k in options
                }
                if geo:
                    xml = generator.urdf_string(generator.builtin_spec(key, **geo))
                    source = None
                else:
                    source = urdf_directory() / f"{key}.urdf"
                    xml = source.read_text()
            name = key
            required = ("ankle", "hip") if key == "inverted" else ("hip", "knee")
            end = "ankle" if key == "anthropometric" else None
        else:
            source = Path(key)
            if not source.exists():
                if source.suffix.lower() != ".urdf" and "/" not in key:
                    raise UnknownModelError(
                        f"unknown leg {key!r}: not one of {LEG_NAMES} and no such file"
                    )
                raise LegFileNotFoundError(f"URDF file not found: {source}")
            try:
                xml = read_text_file(source, "URDF file", MAX_URDF_BYTES)
            except ResourceLimitError:
                raise
            except InputFileError as exc:
                raise ModelFileError(str(exc)) from None
            name = source.stem
            required = ("hip", "knee")
            end = None
        label = str(source) if source is not None else f"generated {key}"
        base_dir = source.parent if source is not None else None
        reduce = (
            source is not None and key not in BUILTIN_LEGS and _needs_reduction(xml, label, options)
        )
        # a reduced leg keeps only the links below its hip: only their inertias matter
        kept_links = _leg_links(xml, _optional_str(options, "hip") or "") if reduce else None
        model = _build_model(xml, label, base_dir, inertia_of=kept_links)
        model.name = name
        if reduce:
            assert source is not None
            leg, signs = _load_reduced_file(model, source, xml, options)
            reduced = True
        else:
            dirs = _package_dirs(source) if source is not None else ()
            urdf_geometry = partial(_urdf_geometry, model, xml, dirs)
            roles = {r: options.get(r) for r in _ROLE_KEYS}  # type: ignore[misc]
            leg, signs = _make_leg(model, name, source, roles, urdf_geometry, required, end)
    _check_inertia(leg)
    _install_layers(leg, signs, options, default_limit_stops=reduced)
    friction = [
        f"{n} {leg.model.friction[i]:g} N m"
        for i, n in enumerate(leg.joints.names)
        if leg.model.friction[i] > 0.0
    ]
    if friction:
        leg.notes += (
            "URDF <dynamics friction> left out (Coulomb friction is not modelled): "
            + ", ".join(friction),
        )
    return leg


def _subject(options: dict[str, object]) -> Subject:
    missing = [k for k in ("height", "mass") if k not in options]
    if missing:
        raise InvalidParameterError(
            f"the anthropometric leg needs the subject's {' and '.join(missing)} "
            "(load_leg options height= in m and mass= in kg; --height, --mass)"
        )
    return Subject(
        real(options["height"], "anthropometric leg option height (m)"),
        real(options["mass"], "anthropometric leg option mass (kg)"),
        str(options.get("sex", "male")),
        str(options.get("table", "de_leva")),
    )


def _needs_reduction(xml: str, label: str, options: dict[str, object]) -> bool:
    """A user URDF is reduced when asked (lock, base, up) or, with its hip and knee named,
    when it has joints a sagittal leg file does not: anything but those, prismatic
    hip-origin joints and an ankle (named, or found by name as before)."""
    if any(k in options for k in _REDUCTION_KEYS):
        return True
    named = [options.get(r) for r in ("hip", "knee")]
    if not all(isinstance(n, str) for n in named):
        return False
    ankle = options.get("ankle")
    try:
        root = etree.fromstring(xml.encode())
    except etree.XMLSyntaxError as exc:
        raise ModelFileError(f"{label}: malformed URDF (XML error: {exc})") from None
    others = [
        name
        for j in root.findall("joint")
        if j.get("type") not in ("fixed", "prismatic")
        and (name := j.get("name", "")) not in (*named, ankle)
    ]
    if ankle is None:  # the sagittal route finds a unique joint named like an ankle itself
        ankles = [n for n in others if "ankle" in n.lower()]
        if len(ankles) == 1:
            others.remove(ankles[0])
    return bool(others)


def _load_robot(name: str, options: dict[str, object]) -> tuple[Leg, dict[int, float]]:
    entry = ROBOT_LEGS[name]
    given = {r: _optional_str(options, r) for r in ("hip", "knee", "ankle")}
    if given["hip"] or given["knee"]:  # the user's own chain instead of the table's
        if not (given["hip"] and given["knee"]) or "leg" in options:
            raise InvalidParameterError(
                f"load_leg({name!r}): name both hip= and knee= (and optionally ankle=) for a "
                "chain of your own, or a leg= of the table, not both"
            )
        hip, knee, ankle = given["hip"], given["knee"], given["ankle"]
        leg_name = f"{hip}-{knee}"
        with_ankle = ankle is not None
    else:
        if given["ankle"]:
            raise InvalidParameterError(
                f"load_leg({name!r}): ankle= goes with hip= and knee=; for the table's ankle "
                "pass ankle_joint=True"
            )
        leg_name, (hip, knee, ankle) = robot_leg_joints(name, _optional_str(options, "leg"))
        with_ankle = flag(options.get("ankle_joint", False), "load_leg option ankle_joint")
        if with_ankle and ankle is None:
            raise InvalidParameterError(
                f"robot {name!r} leg {leg_name!r} has no ankle in our table"
            )
    assert hip is not None and knee is not None
    files = robot_files(name)
    label = f"{name} ({files.urdf})"
    xml = read_text_file(files.urdf, "URDF file", MAX_URDF_BYTES)
    full = _build_model(xml, label, files.urdf.parent, inertia_of=_leg_links(xml, hip))
    chain = tuple(j for j in (hip, knee, ankle if with_ankle else None) if j is not None)
    return _reduced_leg(
        full,
        chain,
        f"{name}:{leg_name}",
        files.urdf,
        options.get("lock", "reference"),
        files.srdf,
        entry.posture,
        axis_vector(entry.up, "up"),
        axis_vector("x", "forward"),
        _base_movable(options),
        (str(files.package_dir),),
        label,
    )


def _load_reduced_file(
    full: pin.Model, source: Path, xml: str, options: dict[str, object]
) -> tuple[Leg, dict[int, float]]:
    hip, knee, ankle = (_optional_str(options, r) for r in ("hip", "knee", "ankle"))
    if hip is None or knee is None:
        raise MissingJointError(
            f"{source}: to reduce a URDF to one leg, name its hip and knee joints "
            "(load_leg(path, hip='<joint>', knee='<joint>'))"
        )
    given = _optional_str(options, "srdf")
    srdf, posture = (Path(given), None) if given else _srdf_of(source)
    return _reduced_leg(
        full,
        (hip, knee, ankle) if ankle else (hip, knee),
        source.stem,
        source,
        options.get("lock", "zero"),
        srdf,
        posture,
        axis_vector(str(options.get("up", "z")), "load_leg option up"),
        axis_vector(str(options.get("forward", "x")), "load_leg option forward"),
        _base_movable(options),
        _package_dirs(source),
        str(source),
    )


def _srdf_of(urdf: Path) -> tuple[Path | None, str | None]:
    """``(SRDF, its reference posture)`` that go with a URDF file, if it can be told.

    An example-robot-data robot's own file: its SRDF and posture (``ROBOT_LEGS``);
    otherwise a ``../srdf/<stem>.srdf`` next to the file, or the only ``.srdf`` there,
    without a default posture (``lock="reference"`` then needs its only posture).
    """
    resolved = urdf.resolve()
    for name, entry in ROBOT_LEGS.items():
        try:
            files = robot_files(name)
        except ModelFileError:  # pragma: no cover - depends on the installed package
            continue
        if files.urdf == resolved:
            return files.srdf, entry.posture
    folder = resolved.parent.parent / "srdf"
    candidates = sorted(folder.glob("*.srdf")) if folder.is_dir() else []
    named = [c for c in candidates if c.stem == resolved.stem]
    if named or len(candidates) == 1:
        return (named or candidates)[0], None
    return None, None


def _leg_links(xml: str, hip: str) -> set[str]:
    """Names of the links below joint ``hip`` in a URDF (the links a reduced leg keeps).

    The other links are welded to the world and dropped, so their inertias (a robot's
    trunk often carries a placeholder one) are not checked.
    """
    root = etree.fromstring(xml.encode())
    children: dict[str, list[str]] = {}
    start = None
    for joint in root.findall("joint"):  # not <transmission>'s <joint>
        parent, child = joint.find("parent"), joint.find("child")
        if parent is None or child is None:
            continue
        children.setdefault(parent.get("link", ""), []).append(child.get("link", ""))
        if joint.get("name") == hip:
            start = child.get("link", "")
    out: set[str] = set()
    todo = [start] if start is not None else []
    while todo:
        link = todo.pop()
        if link not in out:
            out.add(link)
            todo += children.get(link, [])
    return out


def _optional_str(options: dict[str, object], key: str) -> str | None:
    value = options.get(key)
    return None if value is None else str(value)


def _base_movable(options: dict[str, object]) -> bool:
    base = options.get("base", "fixed")
    if base not in ("fixed", "movable"):
        raise InvalidParameterError(
            f"load_leg option base must be 'fixed' or 'movable' (Case B's hip origin), got {base!r}"
        )
    return base == "movable"


def _postures(full: pin.Model, srdf: Path | None, default: str | None, label: str) -> dict:
    if srdf is None:
        return {}
    if not srdf.is_file():
        raise LegFileNotFoundError(f"{label}: SRDF file not found: {srdf}")
    try:
        pin.loadReferenceConfigurations(full, str(srdf), False)
    except (ValueError, RuntimeError) as exc:
        raise ModelFileError(f"{srdf}: cannot read its reference postures: {exc}") from None
    postures = {item.key(): np.array(item.data()) for item in full.referenceConfigurations}
    if default is not None and default in postures:
        postures["reference"] = postures[default]
    elif len(postures) == 1:
        postures["reference"] = next(iter(postures.values()))
    return postures


def _reduced_leg(
    full: pin.Model,
    chain: tuple[str, ...],
    name: str,
    source: Path,
    lock: object,
    srdf: Path | None,
    posture: str | None,
    up: np.ndarray,
    forward: np.ndarray,
    movable: bool,
    package_dirs: tuple[str, ...],
    label: str,
) -> tuple[Leg, dict[int, float]]:
    postures = _postures(full, srdf, posture, label)
    q_lock = lock_configuration(full, chain, lock, postures, label)  # type: ignore[arg-type]
    model, _, mount = reduce_to_leg(full, chain, q_lock, label, up, forward, movable)
    model.name = name
    geometry = partial(
        _reduced_geometry, str(source), chain, q_lock, up, forward, movable, package_dirs
    )
    roles: dict[str, str | None] = dict(zip(("hip", "knee", "ankle"), chain, strict=False))
    # the last link ends at the next joint of the full model (a locked ankle), if any
    last = full.getJointId(chain[-1])
    below = [full.names[j] for j in range(1, full.njoints) if full.parents[j] == last]
    leg, signs = _make_leg(
        model, name, source, roles, geometry, ("hip", "knee"), below[0] if below else None
    )
    posture_name = lock if isinstance(lock, str) else "given values"
    leg.notes = (
        f"reduced from {source.name}: {len(mount.locked)} joints locked at {posture_name}",
        f"leg plane {math.degrees(mount.tilt):.3g} deg from vertical; gravity "
        f"{np.round(mount.gravity, 4).tolist()} m/s^2",
    )
    leg.mount = mount
    return leg, signs


def _reduced_geometry(
    urdf: str,
    chain: tuple[str, ...],
    q_lock: np.ndarray,
    up: np.ndarray,
    forward: np.ndarray,
    movable: bool,
    package_dirs: tuple[str, ...],
) -> tuple[pin.GeometryModel, pin.GeometryModel]:
    """Visual and collision geometry of a reduced leg (module level: picklable)."""
    full = pin.buildModelFromUrdf(urdf)
    try:
        geoms = [
            pin.buildGeomFromUrdf(full, urdf, t, package_dirs=list(package_dirs))
            for t in (pin.GeometryType.VISUAL, pin.GeometryType.COLLISION)
        ]
    except (ValueError, RuntimeError) as exc:
        raise ModelFileError(f"{urdf}: Pinocchio cannot build its geometry: {exc}") from None
    _, merged, _ = reduce_to_leg(full, chain, q_lock, urdf, up, forward, movable, geoms)
    return merged[0], merged[1]


def _check_options(options: dict[str, object]) -> None:
    """Refuse option values of the wrong type, naming the option."""
    for key in (
        "hip",
        "knee",
        "ankle",
        "hip_x",
        "hip_z",
        "side",
        "switch",
        "leg",
        "sex",
        "table",
        "up",
        "forward",
        "srdf",
    ):
        value = options.get(key)
        if value is not None and not isinstance(value, str):
            raise InvalidParameterError(f"load_leg option {key} must be a string, got {value!r}")
    for key in ("k", "c", "r", "r_force"):
        if key in options and not (key == "r_force" and options[key] is None):
            real(options[key], f"load_leg option {key}")
    stop = options.get("knee_stop", True)
    if not (stop is None or isinstance(stop, bool | SelfImpactParameters)):
        raise InvalidParameterError(
            f"load_leg option knee_stop must be True, False or SelfImpactParameters, got {stop!r}"
        )


def _check_inertia(leg: Leg) -> None:
    """Refuse a leg whose mass matrix is singular (a joint that moves no mass)."""
    M = pin.crba(leg.model, leg.model.createData(), pin.neutral(leg.model))
    M = np.triu(M) + np.triu(M, 1).T
    label = str(leg.source) if leg.source is not None else leg.name
    scale = max(1.0, float(np.abs(M).max()))
    for i, name in enumerate(leg.joints.names):
        if not M[i, i] > 1e-12 * scale:
            raise ModelFileError(
                f"{label}: joint {name!r} moves no mass or inertia (M[{i},{i}] = {M[i, i]:g}): "
                "give the links below it an <inertial>"
            )
    if np.linalg.eigvalsh(M)[0] <= 1e-12 * scale:
        raise ModelFileError(f"{label}: the mass matrix is singular at q = 0")
