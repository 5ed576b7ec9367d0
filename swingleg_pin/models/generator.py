"""Parametric URDF generator for sagittal legs (built on yourdfpy's URDF classes).

A leg is a serial chain of revolute joints about -y (positive angle = distal end
forward), optionally carried by two prismatic joints for the hip origin
(``hip_x`` forward, then ``hip_z`` up). Each link is a uniform rod, a point mass
at its distal end, or a general body (mass, centre of mass distance, centroidal
inertia). The committed files in ``urdf/`` are exactly what
``python -m swingleg_pin.models.generator`` writes.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yourdfpy
from lxml import etree

from swingleg_pin.errors import InvalidParameterError
from swingleg_pin.validation import finite, non_negative, positive

#: Names of the built-in generated legs.
GENERATED_LEGS = ("fixed", "movable", "inverted")


@dataclass(frozen=True)
class LinkSpec:
    """One link of a sagittal chain.

    Attributes:
        name: link name (its joint is named by :class:`JointSpec`).
        length: distance from the proximal joint to the distal point (m), > 0.
        mass: kg, > 0.
        com: distance of the centre of mass from the proximal joint along the
            link (m), in [0, length].
        inertia: centroidal moment of inertia about the joint axis (kg m^2), >= 0.
        up: True if the link points up (+z) at q = 0, else down (-z).
        radius: radius of the visual rod (m).
        forward: True if the link points forward (+x) at q = 0 (a foot); ``up`` is then
            ignored.
    """

    name: str
    length: float
    mass: float
    com: float
    inertia: float
    up: bool = False
    radius: float = 0.02
    forward: bool = False

    def __post_init__(self) -> None:
        positive(self.length, f"length of link {self.name!r} (m)")
        positive(self.mass, f"mass of link {self.name!r} (kg)")
        non_negative(self.inertia, f"inertia of link {self.name!r} (kg m^2)")
        com = finite(self.com, f"centre of mass of link {self.name!r} (m)")
        if not 0.0 <= com <= self.length:
            raise InvalidParameterError(
                f"centre of mass of link {self.name!r} must lie on the link, "
                f"0 <= com <= {self.length}, got {com}"
            )

    @classmethod
    def uniform_rod(cls, name: str, mass: float, length: float, **kw: Any) -> LinkSpec:
        """Uniform slender rod: com at l/2, centroidal inertia m l^2 / 12."""
        positive(mass, f"mass of link {name!r} (kg)")
        positive(length, f"length of link {name!r} (m)")
        return cls(name, length, mass, 0.5 * length, mass * length**2 / 12.0, **kw)

    @classmethod
    def point_mass(cls, name: str, mass: float, length: float, **kw: Any) -> LinkSpec:
        """Massless rod with a point mass at its distal end."""
        positive(length, f"length of link {name!r} (m)")
        return cls(name, length, mass, length, 0.0, **kw)

    @property
    def direction(self) -> np.ndarray:
        """Unit vector from the proximal joint to the distal point at q = 0."""
        if self.forward:
            return np.array([1.0, 0.0, 0.0])
        return np.array([0.0, 0.0, 1.0 if self.up else -1.0])


@dataclass(frozen=True)
class JointSpec:
    """A revolute (or fixed) joint at the proximal end of a link.

    Attributes:
        name: joint name (``hip``, ``knee``, ``ankle``...).
        lower, upper: position limits (rad).
        effort: torque limit (N m); velocity: speed limit (rad/s).
        fixed: weld the link to its parent (a URDF ``fixed`` joint: the link is a
            rigid part of the parent, as a foot without an ankle); the limits are unused.
    """

    name: str
    lower: float = -math.pi
    upper: float = math.pi
    effort: float = 200.0
    velocity: float = 20.0
    fixed: bool = False

    def __post_init__(self) -> None:
        if (
            not (math.isfinite(self.lower) and math.isfinite(self.upper))
            or self.lower >= self.upper
        ):
            raise InvalidParameterError(
                f"joint {self.name!r} needs finite limits with lower < upper, "
                f"got [{self.lower}, {self.upper}]"
            )
        positive(self.effort, f"effort limit of joint {self.name!r} (N m)")
        positive(self.velocity, f"velocity limit of joint {self.name!r} (rad/s)")


@dataclass(frozen=True)
class LegSpec:
    """A whole sagittal leg: links with their proximal joints, root to tip.

    Attributes:
        name: robot name in the URDF.
        links: the links, root first.
        joints: the joint at the proximal end of each link.
        movable: add prismatic ``hip_x``, ``hip_z`` joints for the hip origin.
        tip: name of the fixed frame at the last link's distal point.
        hip_travel: range of each prismatic joint (m), centred on 0.
    """

    name: str
    links: tuple[LinkSpec, ...]
    joints: tuple[JointSpec, ...]
    movable: bool = False
    tip: str = "foot"
    hip_travel: float = 100.0
    colors: tuple[tuple[float, float, float, float], ...] = field(
        default=((0.80, 0.45, 0.20, 1.0), (0.20, 0.45, 0.80, 1.0), (0.35, 0.65, 0.35, 1.0))
    )

    def __post_init__(self) -> None:
        if not self.links or len(self.links) != len(self.joints):
            raise InvalidParameterError(
                f"leg {self.name!r} needs one joint per link, got {len(self.links)} links "
                f"and {len(self.joints)} joints"
            )
        names = ["base", self.tip] + [link.name for link in self.links]
        joints = [j.name for j in self.joints] + [f"{self.tip}_fixed"]
        if self.movable:
            names += ["hip_x_carriage", "hip_z_carriage"]
            joints += ["hip_x", "hip_z"]
        for kind, items in (("link", names), ("joint", joints)):
            dup = sorted({n for n in items if items.count(n) > 1})
            if dup:
                raise InvalidParameterError(f"leg {self.name!r}: {kind} names not unique: {dup}")


def _origin(xyz: np.ndarray) -> np.ndarray:
    t = np.eye(4)
    t[:3, 3] = xyz
    return t


def _material(name: str, rgba: tuple[float, float, float, float]) -> yourdfpy.Material:
    return yourdfpy.Material(name=name, color=yourdfpy.Color(rgba=np.array(rgba)))


def build_urdf(spec: LegSpec) -> yourdfpy.URDF:
    """The yourdfpy URDF object of a leg."""
    y = yourdfpy
    links: list[yourdfpy.Link] = [y.Link(name="base")]
    joints: list[yourdfpy.Joint] = []
    parent = "base"
    axis_y = np.array([0.0, -1.0, 0.0])
    if spec.movable:
        for name, axis in (("hip_x", [1.0, 0.0, 0.0]), ("hip_z", [0.0, 0.0, 1.0])):
            child = f"{name}_carriage"
            links.append(y.Link(name=child))
            joints.append(
                y.Joint(
                    name=name,
                    type="prismatic",
                    parent=parent,
                    child=child,
                    origin=np.eye(4),
                    axis=np.array(axis),
                    limit=y.Limit(
                        effort=1000.0,
                        velocity=20.0,
                        lower=-spec.hip_travel,
                        upper=spec.hip_travel,
                    ),
                )
            )
            parent = child
    offset = np.zeros(3)
    for i, (link, joint) in enumerate(zip(spec.links, spec.joints, strict=True)):
        color = spec.colors[i % len(spec.colors)]
        d = link.direction
        # Rod inertia tensor: `inertia` about the joint axis (y) and x, ~0 about the rod.
        rot = max(link.inertia, 0.0)
        inertial = y.Inertial(
            origin=_origin(link.com * d),
            mass=link.mass,
            inertia=np.diag([0.0, rot, rot] if link.forward else [rot, rot, 0.0]),
        )
        rod = _origin(0.5 * link.length * d)
        if link.forward:  # a URDF cylinder lies along its z: turn it onto x
            rod[:3, :3] = [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]
        visuals = [
            y.Visual(
                name=f"{link.name}_rod",
                origin=rod,
                geometry=y.Geometry(cylinder=y.Cylinder(radius=link.radius, length=link.length)),
                material=_material(f"{link.name}_color", color),
            ),
            y.Visual(
                name=f"{link.name}_joint",
                origin=np.eye(4),
                geometry=y.Geometry(sphere=y.Sphere(radius=1.6 * link.radius)),
                material=_material("joint_color", (0.25, 0.25, 0.25, 1.0)),
            ),
        ]
        if link.com == link.length and link.inertia == 0.0:
            visuals.append(
                y.Visual(
                    name=f"{link.name}_mass",
                    origin=_origin(link.length * d),
                    geometry=y.Geometry(sphere=y.Sphere(radius=3.0 * link.radius)),
                    material=_material(f"{link.name}_color", color),
                )
            )
        links.append(y.Link(name=link.name, inertial=inertial, visuals=visuals))
        moving: dict[str, Any] = {}
        if not joint.fixed:
            limit = y.Limit(
                effort=joint.effort, velocity=joint.velocity, lower=joint.lower, upper=joint.upper
            )
            moving = {"axis": axis_y, "limit": limit}
        joints.append(
            y.Joint(
                name=joint.name,
                type="fixed" if joint.fixed else "revolute",
                parent=parent,
                child=link.name,
                origin=_origin(offset),
                **moving,
            )
        )
        parent = link.name
        offset = link.length * d
    links.append(y.Link(name=spec.tip))
    joints.append(
        y.Joint(
            name=f"{spec.tip}_fixed",
            type="fixed",
            parent=parent,
            child=spec.tip,
            origin=_origin(offset),
        )
    )
    robot = y.Robot(name=spec.name, links=links, joints=joints)
    return y.URDF(robot=robot, build_scene_graph=False, load_meshes=False)


def urdf_string(spec: LegSpec) -> str:
    """Pretty-printed URDF text of a leg (deterministic)."""
    raw = build_urdf(spec).write_xml_string()
    root = etree.fromstring(raw)
    header = (
        f"<!-- {spec.name}: generated by swingleg_pin.models.generator; do not edit by hand.\n"
        "     Sagittal leg, x forward, z up; revolute joints turn about -y\n"
        "     (positive angle = distal end forward). SI units. -->\n"
    )
    body = etree.tostring(root, pretty_print=True, encoding="unicode")
    return '<?xml version="1.0"?>\n' + header + body


def seed000_spec(
    movable: bool = False,
    m1: float = 0.1,
    m2: float = 0.1,
    l1: float = 0.55,
    l2: float = 0.55,
    stop_angle: float = 0.0,
) -> LegSpec:
    """Seed 000's swing leg: uniform-rod thigh and shank (Table 1 defaults).

    Case A (``movable=False``) hangs from a fixed hip; Case B adds the hip
    origin's prismatic joints. The knee's upper limit is the stop angle
    (hyperextension beyond it engages the self-impact layer).
    """
    links = (
        LinkSpec.uniform_rod("thigh", m1, l1, radius=0.025),
        LinkSpec.uniform_rod("shank", m2, l2, radius=0.02),
    )
    joints = (
        JointSpec("hip", lower=-math.pi / 2, upper=math.pi / 2, effort=200.0),
        JointSpec("knee", lower=-math.pi, upper=stop_angle, effort=200.0),
    )
    return LegSpec("movable" if movable else "fixed", links, joints, movable=movable)


def seed001_spec(m1: float = 2.0, m2: float = 2.0, l1: float = 1.0, l2: float = 1.0) -> LegSpec:
    """Seed 001's inverted double pendulum (Table 1 defaults).

    Link 1 (support leg) stands up from the ankle with point mass ``m1`` at
    the hip; link 2 (swing leg) hangs from the hip with point mass ``m2`` at
    the foot. At q = 0: theta_A = pi (upright), theta_B = 0.
    """
    links = (
        LinkSpec.point_mass("support_leg", m1, l1, up=True, radius=0.02),
        LinkSpec.point_mass("swing_leg", m2, l2, radius=0.02),
    )
    joints = (
        JointSpec("ankle", lower=-math.pi, upper=math.pi, effort=500.0),
        JointSpec("hip", lower=-math.pi, upper=math.pi, effort=500.0),
    )
    return LegSpec("inverted", links, joints)


def builtin_spec(name: str, **params: float) -> LegSpec:
    """Spec of a generated built-in leg with optional parameter overrides."""
    if name == "fixed":
        return seed000_spec(movable=False, **params)
    if name == "movable":
        return seed000_spec(movable=True, **params)
    if name == "inverted":
        return seed001_spec(**params)
    raise InvalidParameterError(f"no generator for leg {name!r}; generated legs: {GENERATED_LEGS}")


def write_builtin_urdfs(directory: Path) -> list[Path]:
    """Write ``fixed.urdf``, ``movable.urdf`` and ``inverted.urdf`` to ``directory``."""
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for name in GENERATED_LEGS:
        path = directory / f"{name}.urdf"
        path.write_text(urdf_string(builtin_spec(name)))
        paths.append(path)
    return paths


def main(argv: list[str] | None = None) -> int:
    """Regenerate (or, with --check, verify) the committed URDFs."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("urdf"), help="output directory")
    parser.add_argument("--check", action="store_true", help="only compare with the files")
    args = parser.parse_args(argv)
    if args.check:
        stale = [
            n
            for n in GENERATED_LEGS
            if not (args.out / f"{n}.urdf").exists()
            or (args.out / f"{n}.urdf").read_text() != urdf_string(builtin_spec(n))
        ]
        if stale:
            print(f"out of date in {args.out}: {', '.join(stale)}", file=sys.stderr)
            return 1
        print(f"{args.out}: all generated URDFs up to date")
        return 0
    for path in write_builtin_urdfs(args.out):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
