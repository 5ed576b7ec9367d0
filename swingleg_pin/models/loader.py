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
from swingleg_pin.forces import ForceLayer, KneeStop, SelfImpactParameters, ViscousDamping
from swingleg_pin.leg import Leg, LegJoints
from swingleg_pin.limits import MAX_URDF_BYTES
from swingleg_pin.models import generator
from swingleg_pin.models.human import build_human_leg
from swingleg_pin.validation import (
    finite,
    flag,
    non_negative,
    read_text_file,
    real,
    real_array,
)

#: Names accepted by :func:`load_leg` besides file paths.
BUILTIN_LEGS = ("fixed", "movable", "inverted", "human")

#: Largest angle (rad) between a revolute axis and the sagittal normal (world y), or a
#: prismatic axis and x or z; a larger tilt is refused (write pi/2 with enough digits).
AXIS_TOLERANCE_RAD = 1e-6
#: Relative tolerance of the inertia checks (positive semi-definite, triangle inequality).
INERTIA_TOLERANCE = 1e-9

_GEOMETRY_KEYS = ("m1", "m2", "l1", "l2")
_STOP_KEYS = ("k", "c", "r", "r_force", "switch")
_ROLE_KEYS = ("hip", "knee", "ankle", "hip_x", "hip_z")
_HUMAN_KEYS = ("side", "ankle_joint", "movable")
_COMMON_KEYS = ("knee_stop", "stop_angle", "joint_damping") + _STOP_KEYS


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


def _parse_xml(xml: str, source: str, base_dir: Path | None) -> None:
    try:
        root = etree.fromstring(xml.encode())
    except etree.XMLSyntaxError as exc:
        raise ModelFileError(f"{source}: malformed URDF (XML error: {exc})") from None
    if root.tag != "robot":
        raise ModelFileError(f"{source}: not a URDF (root element <{root.tag}>, expected <robot>)")
    for link in root.iter("link"):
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


def _build_model(xml: str, source: str, base_dir: Path | None = None) -> pin.Model:
    _parse_xml(xml, source, base_dir)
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
    model: pin.Model, data: pin.Data, joint: int, child: int | None
) -> np.ndarray:
    """World vector from a joint to its link's distal point at q = 0 (zeros if unknown)."""
    origin = data.oMi[joint].translation
    if child is not None:
        return data.oMi[child].translation - origin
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
) -> tuple[Leg, dict[int, float]]:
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
        d = _distal_direction(model, data, j, child)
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

    The Pinocchio model is shared (it is not changed); the other layers are kept.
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
    layers = [new if layer is stop else layer for layer in leg.layers]
    return dataclasses.replace(leg, layers=layers)


def _install_layers(leg: Leg, signs: dict[int, float], options: dict[str, object]) -> None:
    layers: list[ForceLayer] = []
    knee = leg.joints.knee
    stop_opt = options.get("knee_stop", True)
    if knee is not None and stop_opt is not False and stop_opt is not None:
        if isinstance(stop_opt, SelfImpactParameters):
            params = stop_opt
        else:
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
            params = SelfImpactParameters(**kw)  # type: ignore[arg-type]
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
                float(limit) if math.isfinite(limit) and abs(limit) < 1e10 else direction * -o_knee
            )
        layers.append(
            KneeStop(index=knee, direction=direction, stop_position=stop_q, params=params)
        )
    elif any(k in options for k in _STOP_KEYS + ("stop_angle",)) and knee is None:
        raise InvalidParameterError(f"leg {leg.name!r} has no knee, so no knee stop to configure")
    damping = options.get("joint_damping")
    if damping is not None:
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


def _urdf_geometry(
    model: pin.Model, xml: str, package_dirs: tuple[str, ...]
) -> tuple[pin.GeometryModel, pin.GeometryModel]:
    """Visual and collision geometry of a URDF leg (module level: picklable)."""
    return tuple(
        pin.buildGeomFromUrdfString(model, xml, t, package_dirs=list(package_dirs))
        for t in (pin.GeometryType.VISUAL, pin.GeometryType.COLLISION)
    )


def load_leg(name_or_path: str | Path, **overrides: object) -> Leg:
    """Load a built-in leg or a user URDF as a :class:`Leg`.

    Args:
        name_or_path: ``"fixed"`` (seed 000 Case A), ``"movable"`` (Case B),
            ``"inverted"`` (seed 001), ``"human"`` (example-robot-data), or a
            path to a URDF of a sagittal leg.
        **overrides:
            ``m1, m2, l1, l2`` (kg, m): regenerate a seed leg with other masses
            and lengths (``fixed``, ``movable``, ``inverted``).
            ``knee_stop``: ``False`` to leave out the self-impact layer, or a
            :class:`SelfImpactParameters`. ``k, c, r, r_force, switch``:
            its parameters (Table 1 defaults). ``stop_angle``: knee
            hyperextension ``theta2 - theta1`` (rad) at which the stop engages
            (default: the knee's URDF limit, i.e. a straight knee for our legs).
            ``joint_damping``: viscous damping of the revolute joints (N m s/rad,
            scalar or one per joint).
            ``hip, knee, ankle, hip_x, hip_z``: joint names in a user URDF.
            ``side`` (``"right"``/``"left"``), ``ankle_joint`` (keep the ankle),
            ``movable`` (add hip-origin joints): ``human`` only.

    Raises:
        UnknownModelError, LegFileNotFoundError, ModelFileError, MissingJointError,
        InvalidParameterError.

    Example:
        >>> from swingleg_pin import load_leg
        >>> load_leg("human").joints.names
        ('right_hip_Z', 'right_knee_Z')
        >>> load_leg("fixed", k=40.0, stop_angle=0.02).stop.params.stiffness
        40.0
    """
    key = str(name_or_path)
    options = dict(overrides)
    if key in BUILTIN_LEGS:
        allowed = set(_COMMON_KEYS)
        allowed |= set(_HUMAN_KEYS) if key == "human" else set(_GEOMETRY_KEYS)
    else:
        allowed = set(_COMMON_KEYS) | set(_ROLE_KEYS)
    unknown = sorted(set(options) - allowed)
    if unknown:
        raise InvalidParameterError(
            f"load_leg({key!r}): unknown option(s) {unknown}; accepted: {sorted(allowed)}"
        )

    _check_options(options)
    if key == "human":
        side = str(options.get("side", "right"))
        with_ankle = flag(options.get("ankle_joint", False), "load_leg option ankle_joint")
        movable = flag(options.get("movable", False), "load_leg option movable")
        model, _, urdf, kept = build_human_leg(side, with_ankle, movable)

        human_geometry = partial(_human_geometry, side, with_ankle, movable)
        roles = {"hip": kept[0], "knee": kept[1], "ankle": kept[2] if with_ankle else None}
        leg, signs = _make_leg(model, "human", urdf, roles, human_geometry, ("hip", "knee"))
    else:
        if key in ("fixed", "movable", "inverted"):
            geo = {
                k: real(options[k], f"load_leg option {k}") for k in _GEOMETRY_KEYS if k in options
            }
            if geo:
                xml = generator.urdf_string(generator.builtin_spec(key, **geo))
                source = None
            else:
                source = urdf_directory() / f"{key}.urdf"
                xml = source.read_text()
            name = key
            required = ("ankle", "hip") if key == "inverted" else ("hip", "knee")
        else:
            source = Path(key)
            if not source.exists():
                if source.suffix.lower() != ".urdf" and "/" not in key:
                    raise UnknownModelError(
                        f"unknown leg {key!r}: not one of {BUILTIN_LEGS} and no such file"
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
        label = str(source) if source is not None else f"generated {key}"
        model = _build_model(xml, label, source.parent if source is not None else None)
        model.name = name
        package_dirs = (str(source.parent),) if source is not None else ()
        urdf_geometry = partial(_urdf_geometry, model, xml, package_dirs)
        roles = {r: options.get(r) for r in _ROLE_KEYS}  # type: ignore[misc]
        leg, signs = _make_leg(model, name, source, roles, urdf_geometry, required)
    _check_inertia(leg)
    _install_layers(leg, signs, options)
    return leg


def _check_options(options: dict[str, object]) -> None:
    """Refuse option values of the wrong type, naming the option."""
    for key in ("hip", "knee", "ankle", "hip_x", "hip_z", "side", "switch"):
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
