"""URDF files: found, parsed, checked (inertias, meshes) and built into Pinocchio models with their
geometry."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pinocchio as pin
from lxml import etree

from swingleg_pin.errors import ModelFileError
from swingleg_pin.leg import Leg
from swingleg_pin.models.human import build_human_leg

#: Relative tolerance of the inertia checks (positive semi-definite, triangle inequality).
INERTIA_TOLERANCE = 1e-9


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


def build_model(
    xml: str, source: str, base_dir: Path | None = None, inertia_of: set[str] | None = None
) -> pin.Model:
    _parse_xml(xml, source, base_dir, inertia_of)
    try:
        return pin.buildModelFromXML(xml)
    except (ValueError, RuntimeError, IndexError) as exc:
        raise ModelFileError(f"{source}: Pinocchio cannot build a model: {exc}") from None


def package_dirs(source: Path) -> tuple[str, ...]:
    """Where a URDF's ``package://`` meshes may be, as :func:`_check_meshes` looks for them:
    the file's folder and every folder above it, then ``ROS_PACKAGE_PATH``."""
    folder = source.resolve().parent
    ros = [p for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
    return tuple(str(d) for d in (folder, *folder.parents)) + tuple(ros)


def urdf_geometry(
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


def human_geometry(
    side: str, with_ankle: bool, movable: bool
) -> tuple[pin.GeometryModel, pin.GeometryModel]:
    """Visual and collision geometry of the human leg (module level: picklable)."""
    _, geoms, _, _ = build_human_leg(side, with_ankle, movable, geometry=True)
    return geoms[0], geoms[1]


def check_inertia(leg: Leg) -> None:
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
