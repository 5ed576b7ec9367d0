"""A subject's own leg from height, mass and sex: segment parameters from a standard table.

Two tables, as published (the numbers below are the publications'; see docs/legs.md):

- ``"de_leva"``: de Leva P. (1996), Adjustments to Zatsiorsky-Seluyanov's segment
  inertia parameters, J. Biomech. 29(9):1223-1230, Table 4 (males and females):
  segment length of the mean subject (mm), mass (% of body mass), centre of mass
  (% of the segment length from the proximal landmark), radii of gyration about
  the centre of mass (% of the segment length). Thigh: hip joint centre to knee
  joint centre; shank: knee joint centre to lateral malleolus; foot: heel to the
  tip of the longest toe. The mean subjects measured 1.741 m (males) and 1.735 m
  (females): a subject's segment lengths are the table's times height / stature.
  For rotation in the sagittal plane (about the medio-lateral axis) we use the
  table's "transverse" radius (the axis normal to the sagittal plane is the
  transverse axis in Zatsiorsky's naming).
- ``"winter"``: Winter D.A., Biomechanics and Motor Control of Human Movement
  (4th ed., 2009), Table 4.1 (mass fraction, centre of mass from the proximal
  end, radius of gyration about the centre of mass, fractions of the segment
  length) with the segment lengths of its Fig. 4.1 (after Drillis and Contini) as
  fractions of height H: thigh 0.530 H - 0.285 H (greater trochanter to knee),
  leg 0.285 H - 0.039 H (knee to ankle), foot length 0.152 H. Winter's table is
  the same for both sexes.

The foot is planar: a link from the ankle joint centre pointing forward
(perpendicular to the shank at q = 0) with the table's foot length and centre of
mass fraction measured from the ankle (for de Leva's heel-to-toe segment an
approximation that puts the heel at the ankle). Without an ankle joint it is
welded to the shank.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from swingleg_pin.errors import InvalidParameterError
from swingleg_pin.models.generator import JointSpec, LegSpec, LinkSpec
from swingleg_pin.validation import finite

#: Accepted subject heights (m) and body masses (kg).
HEIGHT_RANGE_M = (0.5, 2.5)
MASS_RANGE_KG = (10.0, 300.0)
SEXES = ("male", "female")
TABLES = ("de_leva", "winter")
SEGMENTS = ("thigh", "shank", "foot")


@dataclass(frozen=True)
class SegmentRow:
    """One row of an anthropometric table, as published.

    Attributes:
        length: segment length as a fraction of body height.
        mass: segment mass as a fraction of body mass.
        com: centre of mass from the proximal landmark, fraction of the length.
        gyration: radius of gyration about the centre of mass for rotation in the
            sagittal plane, fraction of the length.
    """

    length: float
    mass: float
    com: float
    gyration: float


def _de_leva(length_mm: float, stature_mm: float, mass_pct: float, com_pct: float, r_pct: float):
    return SegmentRow(length_mm / stature_mm, mass_pct / 100.0, com_pct / 100.0, r_pct / 100.0)


#: de Leva (1996) Table 4: (length mm, mass %, CoM %, transverse radius of gyration %),
#: mean statures 1741 mm (males) and 1735 mm (females).
DE_LEVA_1996 = {
    "male": {
        "thigh": _de_leva(422.2, 1741.0, 14.16, 40.95, 32.9),
        "shank": _de_leva(434.0, 1741.0, 4.33, 44.59, 24.9),
        "foot": _de_leva(258.1, 1741.0, 1.37, 44.15, 24.5),
    },
    "female": {
        "thigh": _de_leva(368.5, 1735.0, 14.78, 36.12, 36.4),
        "shank": _de_leva(432.3, 1735.0, 4.81, 44.16, 26.7),
        "foot": _de_leva(228.3, 1735.0, 1.29, 40.14, 27.9),
    },
}
_WINTER = {
    "thigh": SegmentRow(0.530 - 0.285, 0.100, 0.433, 0.323),
    "shank": SegmentRow(0.285 - 0.039, 0.0465, 0.433, 0.302),
    "foot": SegmentRow(0.152, 0.0145, 0.50, 0.475),
}
#: Winter (2009) Table 4.1 with Fig. 4.1's lengths; the same for both sexes.
WINTER_2009 = {"male": _WINTER, "female": _WINTER}
_TABLES = {"de_leva": DE_LEVA_1996, "winter": WINTER_2009}


@dataclass(frozen=True)
class Segment:
    """A segment of a subject, in SI units.

    Attributes:
        length: m; mass: kg; com: m from the proximal joint;
        inertia: kg m^2 about the centre of mass (sagittal-plane rotation).
    """

    length: float
    mass: float
    com: float
    inertia: float


@dataclass(frozen=True)
class Subject:
    """A subject's height (m), body mass (kg), sex and the table to scale by."""

    height: float
    mass: float
    sex: str = "male"
    table: str = "de_leva"

    def __post_init__(self) -> None:
        for key, value, (lo, hi), unit in (
            ("height", self.height, HEIGHT_RANGE_M, "m"),
            ("mass", self.mass, MASS_RANGE_KG, "kg"),
        ):
            x = finite(value, f"anthropometric leg option {key} ({unit})")
            if not lo <= x <= hi:
                raise InvalidParameterError(
                    f"anthropometric leg option {key} (--{key}) = {x:g} {unit} is outside "
                    f"{lo:g}-{hi:g} {unit}"
                )
        if self.sex not in SEXES:
            raise InvalidParameterError(
                f"anthropometric leg option sex (--sex) must be one of {SEXES}, got {self.sex!r}"
            )
        if self.table not in TABLES:
            raise InvalidParameterError(
                f"anthropometric leg option table (--table) must be one of {TABLES}, "
                f"got {self.table!r}"
            )

    def segment(self, name: str) -> Segment:
        """The subject's ``thigh``, ``shank`` or ``foot``."""
        row = _TABLES[self.table][self.sex][name]
        length = row.length * self.height
        mass = row.mass * self.mass
        return Segment(length, mass, row.com * length, mass * (row.gyration * length) ** 2)


def anthropometric_spec(
    subject: Subject, ankle_joint: bool = False, movable: bool = False
) -> LegSpec:
    """The generator spec of a subject's leg: thigh, shank and foot (ankle joint or welded).

    Joint limits as the seed legs': hip +-90 deg, knee from -180 deg to a straight
    knee (the stop), ankle +-90 deg.
    """
    parts = {name: subject.segment(name) for name in SEGMENTS}
    links = tuple(
        LinkSpec(
            name,
            s.length,
            s.mass,
            s.com,
            s.inertia,
            forward=name == "foot",
            radius={"thigh": 0.03, "shank": 0.022, "foot": 0.018}[name],
        )
        for name, s in parts.items()
    )
    joints = (
        JointSpec("hip", lower=-math.pi / 2, upper=math.pi / 2, effort=300.0),
        JointSpec("knee", lower=-math.pi, upper=0.0, effort=300.0),
        JointSpec(
            "ankle", lower=-math.pi / 2, upper=math.pi / 2, effort=200.0, fixed=not ankle_joint
        ),
    )
    return LegSpec("anthropometric", links, joints, movable=movable, tip="toe")
