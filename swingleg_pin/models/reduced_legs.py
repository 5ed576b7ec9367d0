"""Whole robots and bodies reduced to one sagittal leg: the chain found, the rest locked
(docs/legs.md)."""

from __future__ import annotations

import math
from functools import partial
from pathlib import Path

import numpy as np
import pinocchio as pin
from lxml import etree

from swingleg_pin.errors import (
    InvalidParameterError,
    LegFileNotFoundError,
    MissingJointError,
    ModelFileError,
)
from swingleg_pin.leg import Leg
from swingleg_pin.limits import MAX_URDF_BYTES
from swingleg_pin.models.names import REDUCTION_KEYS
from swingleg_pin.models.reduction import axis_vector, lock_configuration, reduce_to_leg
from swingleg_pin.models.robots import ROBOT_LEGS, robot_files, robot_leg_joints
from swingleg_pin.models.sagittal import make_leg
from swingleg_pin.models.urdf_files import build_model, package_dirs
from swingleg_pin.validation import flag, read_text_file


def needs_reduction(xml: str, label: str, options: dict[str, object]) -> bool:
    """A user URDF is reduced when asked (lock, base, up) or, with its hip and knee named,
    when it has joints a sagittal leg file does not: anything but those, prismatic
    hip-origin joints and an ankle (named, or found by name as before)."""
    if any(k in options for k in REDUCTION_KEYS):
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


def load_robot(name: str, options: dict[str, object]) -> tuple[Leg, dict[int, float]]:
    entry = ROBOT_LEGS[name]
    given = {r: optional_str(options, r) for r in ("hip", "knee", "ankle")}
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
        leg_name, (hip, knee, ankle) = robot_leg_joints(name, optional_str(options, "leg"))
        with_ankle = flag(options.get("ankle_joint", False), "load_leg option ankle_joint")
        if with_ankle and ankle is None:
            raise InvalidParameterError(
                f"robot {name!r} leg {leg_name!r} has no ankle in our table"
            )
    assert hip is not None and knee is not None
    files = robot_files(name)
    label = f"{name} ({files.urdf})"
    xml = read_text_file(files.urdf, "URDF file", MAX_URDF_BYTES)
    full = build_model(xml, label, files.urdf.parent, inertia_of=leg_links(xml, hip))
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


def load_reduced_file(
    full: pin.Model, source: Path, xml: str, options: dict[str, object]
) -> tuple[Leg, dict[int, float]]:
    hip, knee, ankle = (optional_str(options, r) for r in ("hip", "knee", "ankle"))
    if hip is None or knee is None:
        raise MissingJointError(
            f"{source}: to reduce a URDF to one leg, name its hip and knee joints "
            "(load_leg(path, hip='<joint>', knee='<joint>'))"
        )
    given = optional_str(options, "srdf")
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
        package_dirs(source),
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


def leg_links(xml: str, hip: str) -> set[str]:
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


def optional_str(options: dict[str, object], key: str) -> str | None:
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
    q_lock = lock_configuration(full, chain, lock, postures, label)
    model, _, mount = reduce_to_leg(full, chain, q_lock, label, up, forward, movable)
    model.name = name
    geometry = partial(
        _reduced_geometry, str(source), chain, q_lock, up, forward, movable, package_dirs
    )
    roles: dict[str, str | None] = dict(zip(("hip", "knee", "ankle"), chain, strict=False))
    # the last link ends at the next joint of the full model (a locked ankle), if any
    last = full.getJointId(chain[-1])
    below = [full.names[j] for j in range(1, full.njoints) if full.parents[j] == last]
    leg, signs = make_leg(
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
