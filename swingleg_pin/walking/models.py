"""Passive walkers as URDFs built from their parameters and loaded into Pinocchio.

Frames and signs (the walking floor's, stated once here): the world frame is the
slope's, ``x`` down the slope, ``z`` normal to it, gravity
``g (sin gamma, 0, -cos gamma)`` for slope ``gamma`` (rad, > 0 downhill). Angles are
about ``+y`` (positive = the leg's far end swung toward ``+x``).

Two Pinocchio models of one walker:

- the **stance model** (single support): a revolute joint at the stance foot (the
  origin), ``theta1`` = the stance leg's angle from the slope normal (positive = the
  hip ahead of the foot, downhill); a revolute joint at the hip, ``theta2`` = the swing
  leg's angle relative to the stance leg (legs together at 0). The swing leg's absolute
  angle from the downward normal is ``psi = theta1 + theta2`` (positive = its foot
  behind the hip). Both feet are on the slope when ``theta2 = -2 theta1`` (equal legs).
- the **floating model** (the heel strike): the hip on prismatic ``x``, ``z`` joints
  and both legs on revolute joints at the hip, ``alpha_i`` (absolute, from the downward
  normal, as ``psi``): the model of :func:`pinocchio.impulseDynamics`.

The stance model is a :class:`~swingleg_pin.leg.Leg` (:func:`stance_leg`), so that any
force layer applies to a walker as it does to a swing leg.

Garcia et al. (1998) measure the stance angle the other way (positive = leaning back):
``theta_Garcia = -theta1`` and ``phi_Garcia = theta2`` (and their rates likewise).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import pinocchio as pin

from swingleg_pin.conventions import AbsoluteMap
from swingleg_pin.errors import InvalidParameterError
from swingleg_pin.forces import ForceLayer
from swingleg_pin.leg import Leg, LegJoints

WalkerKind = Literal["simplest", "compass"]

#: Standard gravity (m/s^2).
GRAVITY = 9.81
#: Default hip mass of each walker (kg): Garcia's M (1, a unit), Goswami's m_H, Hsu Chen's.
DEFAULT_HIP_MASS_KG = {"simplest": 1.0, "compass": 10.0, "kneed": 0.5, "biped": 0.5}


@dataclass(frozen=True)
class WalkerParameters:
    """A two-legged passive walker (every default here).

    Attributes:
        kind: ``"simplest"`` (Garcia et al. 1998: point hip mass, point feet of
            ``mass_ratio`` times it, massless legs) or ``"compass"`` (Goswami et al. 1996:
            point leg masses at ``a`` from the foot).
        leg_length: l (m).
        hip_mass: M or m_H (kg).
        leg_mass: m (kg, compass).
        a: the leg mass's distance from the foot (m, compass; b = l - a from the hip).
        mass_ratio: beta = m / M (simplest: the feet's point masses).
        gravity: g (m/s^2).
    """

    kind: WalkerKind = "compass"
    leg_length: float = 1.0
    hip_mass: float = 10.0
    leg_mass: float = 5.0
    a: float = 0.5
    mass_ratio: float = 1e-6
    gravity: float = GRAVITY

    def __post_init__(self) -> None:
        if self.kind not in ("simplest", "compass"):
            raise InvalidParameterError(
                f"walker model must be 'simplest' or 'compass', got {self.kind!r}"
            )
        for name, unit in (
            ("leg_length", "m"),
            ("hip_mass", "kg"),
            ("gravity", "m/s^2"),
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InvalidParameterError(f"{name} ({unit}) must be > 0, got {value!r}")
        if self.kind == "compass":
            if not (math.isfinite(self.leg_mass) and self.leg_mass > 0):
                raise InvalidParameterError(f"leg_mass (kg) must be > 0, got {self.leg_mass!r}")
            if not (math.isfinite(self.a) and 0 < self.a < self.leg_length):
                raise InvalidParameterError(
                    f"a (m) must be in (0, leg_length = {self.leg_length}), got {self.a!r}"
                )
        if not (math.isfinite(self.mass_ratio) and 0 < self.mass_ratio <= 1):
            raise InvalidParameterError(f"mass_ratio must be in (0, 1], got {self.mass_ratio!r}")

    @property
    def walker_kind(self) -> str:
        """The walker's row in :data:`swingleg_pin.walking.walkers.WALKERS`."""
        return self.kind

    @property
    def powered(self) -> bool:
        """False: a passive walker's energy comes from the slope."""
        return False

    @property
    def total_mass(self) -> float:
        """The walker's mass (kg): the hip and both legs' point masses."""
        return self.hip_mass + 2.0 * sum(m for m, _ in self.leg_points())

    @property
    def b(self) -> float:
        """The leg mass's distance from the hip (m)."""
        return self.leg_length - self.a

    def leg_points(self) -> list[tuple[float, float]]:
        """The point masses of one leg: ``(mass kg, distance from the hip m)``."""
        if self.kind == "simplest":
            return [(self.mass_ratio * self.hip_mass, self.leg_length)]
        return [(self.leg_mass, self.b)]

    def as_dict(self) -> dict[str, float | str]:
        """Plain data (for summaries), SI units in the names."""
        out: dict[str, float | str] = {
            "model": self.kind,
            "leg_length_m": self.leg_length,
            "hip_mass_kg": self.hip_mass,
            "gravity_m_s2": self.gravity,
        }
        if self.kind == "simplest":
            out["mass_ratio"] = self.mass_ratio
        else:
            out |= {"leg_mass_kg": self.leg_mass, "a_m": self.a, "b_m": self.b}
        return out


#: Revolute joints without limits (``continuous`` would give Pinocchio (cos, sin) coordinates).
_FREE = '<limit lower="-1000" upper="1000" effort="0" velocity="1000"/>'


def _inertial(points: list[tuple[float, float]], sign: float, extra: float = 0.0) -> str:
    """A URDF <inertial> of point masses on a link's z axis at ``sign * distance``, plus
    ``extra`` rotational inertia about the sagittal axes through its mass centre (kg m^2)."""
    mass = sum(m for m, _ in points)
    com = sum(m * sign * d for m, d in points) / mass
    about_com = sum(m * (sign * d - com) ** 2 for m, d in points) + extra
    # point masses on the z axis: no inertia about z; a floor of 1e-12 keeps the
    # rotational inertia positive where the masses coincide (a single point)
    ixx = max(about_com, 1e-12 * mass)
    return (
        f'<inertial><origin xyz="0 0 {com:.17g}" rpy="0 0 0"/><mass value="{mass:.17g}"/>'
        f'<inertia ixx="{ixx:.17g}" ixy="0" ixz="0" iyy="{ixx:.17g}" iyz="0" '
        f'izz="{1e-12 * mass:.17g}"/></inertial>'
    )


def revolute_joint(name: str, parent: str, child: str, z: float) -> str:
    """A URDF revolute joint about y at height ``z`` (m) on its parent, without limits."""
    return (f'<joint name="{name}" type="revolute"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="0 0 {z:.17g}" rpy="0 0 0"/>'
            f'<axis xyz="0 1 0"/>{_FREE}</joint>')  # fmt: skip


def floating_hip(hip_mass: float) -> str:
    """URDF links and joints of a floating model's hip: the point hip mass (kg) on
    prismatic x, z joints over the slope (links ``slope``, ``hip_x``, ``hip``)."""
    small = 1e-12 * hip_mass
    inertia = (f'<inertia ixx="{small:.17g}" ixy="0" ixz="0" iyy="{small:.17g}" iyz="0" '
               f'izz="{small:.17g}"/>')  # fmt: skip
    limit = '<limit lower="-1e6" upper="1e6" effort="0" velocity="1e6"/>'
    return f"""
  <link name="slope"/>
  <link name="hip_x"><inertial><origin xyz="0 0 0"/><mass value="{small:.17g}"/>{inertia}
  </inertial></link>
  <link name="hip"><inertial><origin xyz="0 0 0"/><mass value="{hip_mass:.17g}"/>{inertia}
  </inertial></link>
  <joint name="hip_x" type="prismatic"><parent link="slope"/><child link="hip_x"/>
    <axis xyz="1 0 0"/>{limit}</joint>
  <joint name="hip_z" type="prismatic"><parent link="hip_x"/><child link="hip"/>
    <axis xyz="0 0 1"/>{limit}</joint>"""


def straight_stance_urdf(
    name: str, hip_mass: float, leg_points: list[tuple[float, float]], length: float,
    leg_inertia: float = 0.0,
) -> str:  # fmt: skip
    """A stance model of two straight legs (point masses ``(kg, m below the hip)``, plus
    ``leg_inertia`` kg m^2 of their own): the stance leg up from the foot with the hip mass
    at its top, the swing leg hanging from the hip (see the module docstring)."""
    stance_points = [(hip_mass, length)] + [(m, length - d) for m, d in leg_points]
    return f"""<?xml version="1.0"?>
<!-- generated by swingleg_pin.walking.models -->
<robot name="{name}">
  <link name="slope"/>
  <link name="stance_leg">{_inertial(stance_points, 1.0, leg_inertia)}</link>
  <link name="swing_leg">{_inertial(leg_points, -1.0, leg_inertia)}</link>
  {revolute_joint("stance", "slope", "stance_leg", 0.0)}
  {revolute_joint("hip", "stance_leg", "swing_leg", length)}
</robot>
"""


def straight_floating_urdf(
    name: str, hip_mass: float, leg_points: list[tuple[float, float]], leg_inertia: float = 0.0
) -> str:
    """The heel strike's model of two straight legs: :func:`floating_hip` and legs ``leg1``,
    ``leg2`` on revolute joints at the hip."""
    legs = "".join(
        f'\n  <link name="leg{i}">{_inertial(leg_points, -1.0, leg_inertia)}</link>'
        f"\n  {revolute_joint(f'leg{i}', 'hip', f'leg{i}', 0.0)}"
        for i in (1, 2)
    )
    return f"""<?xml version="1.0"?>
<!-- generated by swingleg_pin.walking.models -->
<robot name="{name}">{floating_hip(hip_mass)}{legs}
</robot>
"""


def stance_urdf(p: WalkerParameters) -> str:
    """The stance model's URDF (:func:`straight_stance_urdf` of the walker's legs)."""
    return straight_stance_urdf(f"{p.kind}_walker_stance", p.hip_mass, p.leg_points(),
                                p.leg_length)  # fmt: skip


def floating_urdf(p: WalkerParameters) -> str:
    """The floating model's URDF: the hip on prismatic x, z joints, both legs hanging from it."""
    return straight_floating_urdf(f"{p.kind}_walker_floating", p.hip_mass, p.leg_points())


def with_slope_gravity(model: pin.Model, gravity: float, slope: float) -> pin.Model:
    """``model`` with gravity ``g (sin slope, 0, -cos slope)`` in the slope frame (m/s^2)."""
    model.gravity.linear[:] = gravity * np.array([math.sin(slope), 0.0, -math.cos(slope)])
    return model


def add_foot_frame(model: pin.Model, joint: str, length: float, name: str) -> int:
    """A frame ``length`` (m) down joint ``joint``'s z axis (a foot); its index."""
    placement = pin.SE3(np.eye(3), np.array([0.0, 0.0, -length]))
    frame = pin.Frame(name, model.getJointId(joint), 0, placement, pin.FrameType.OP_FRAME)
    return model.addFrame(frame)


def stance_leg(
    name: str, urdf: str, joints: tuple[str, ...], gravity: float, slope: float,
    layers: Sequence[ForceLayer] = (), knee: int | None = None,
) -> Leg:  # fmt: skip
    """A walker's stance model as a :class:`~swingleg_pin.leg.Leg` on the slope: the URDF's
    joints (the stance joint first, then the hip), slope gravity, and the force layers."""
    model = with_slope_gravity(pin.buildModelFromXML(urdf), gravity, slope)
    n = model.nv
    return Leg(name, model, LegJoints(joints, hip=1, knee=knee),
               AbsoluteMap(np.eye(n), np.zeros(n)), layers=list(layers))  # fmt: skip


def floating_model(urdf: str, gravity: float, slope: float) -> pin.Model:
    """A heel strike's floating model on the slope (the hip on prismatic x, z)."""
    return with_slope_gravity(pin.buildModelFromXML(urdf), gravity, slope)


def check_slope(slope: float) -> float:
    """``slope`` (rad) if finite and inside (-pi/2, pi/2), else InvalidParameterError."""
    if not (math.isfinite(slope) and -math.pi / 2 < slope < math.pi / 2):
        raise InvalidParameterError(f"slope must be in (-pi/2, pi/2) rad, got {slope!r}")
    return float(slope)


def check_walk_slope(parameters: Any, slope: float) -> None:
    """Refuse a slope (rad) on which the walker cannot walk: a passive walker needs one
    downhill (> 0); a powered walker (its parameters' ``powered``) also walks on level
    ground. InvalidParameterError naming the slope."""
    level_ok = bool(parameters.powered) and slope == 0.0
    if math.isfinite(slope) and abs(slope) < math.pi / 2 and (slope > 0.0 or level_ok):
        return
    raise InvalidParameterError(
        f"slope must be in (0, pi/2) rad, downhill (a passive walker has no gait on level "
        f"ground or uphill; a powered one walks on level ground too), got {slope!r} rad"
    )
