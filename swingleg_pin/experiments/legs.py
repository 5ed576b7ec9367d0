"""The leg options that every kind of run shares: a subject's body and a leg's variants.

A setup (:class:`~swingleg_pin.experiments.tracking.TrackingSetup`,
:class:`~swingleg_pin.experiments.passive.PassiveSetup`,
:class:`~swingleg_pin.experiments.consensus.ConsensusSetup`) names its leg and,
for ``leg="anthropometric"``, the subject (``subject_height`` m, ``subject_mass``
kg, ``subject_sex``, ``subject_table``; ``--height``, ``--mass``, ``--sex``,
``--table`` on the command line). The functions here turn them into
:func:`~swingleg_pin.models.loader.load_leg` options.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Literal, TypeVar

import numpy as np
import pinocchio as pin

from swingleg_pin.conventions import stop_angle_from_flexion_deg
from swingleg_pin.errors import InvalidParameterError
from swingleg_pin.forces import SelfImpactParameters
from swingleg_pin.leg import Leg
from swingleg_pin.models.anthropometry import Subject
from swingleg_pin.models.names import split_leg_name
from swingleg_pin.models.robots import ROBOT_LEGS, robot_leg_joints

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

SetupT = TypeVar("SetupT", bound="DataclassInstance")


def subject_options(
    leg: str, height: float | None, mass: float | None, sex: str, table: str
) -> dict[str, Any]:
    """``load_leg`` options of a subject (checked); refused for a leg that is not one."""
    base, _ = split_leg_name(leg)
    if base == "anthropometric":
        if height is None or mass is None:
            missing = [o for o, x in (("--height", height), ("--mass", mass)) if x is None]
            raise InvalidParameterError(
                f"leg 'anthropometric' needs the subject's {' and '.join(missing)} "
                "(subject_height in m, subject_mass in kg)"
            )
        Subject(height, mass, sex, table)  # refuse bad values now, naming the option
        return {"height": height, "mass": mass, "sex": sex, "table": table}
    given = [
        f"--{option}"
        for option, value, default in (
            ("height", height, None),
            ("mass", mass, None),
            ("sex", sex, "male"),
            ("table", table, "de_leva"),
        )
        if value != default
    ]
    if given:
        raise InvalidParameterError(
            f"{', '.join(given)} {'describe' if len(given) > 1 else 'describes'} a subject "
            f"for --leg anthropometric; leg {leg!r} has its own masses and lengths"
        )
    return {}


def chain_options(leg: str, hip: str | None, knee: str | None) -> dict[str, Any]:
    """``load_leg``'s ``hip=``, ``knee=`` for a URDF file or a robot (refused for our legs)."""
    if hip is None and knee is None:
        return {}
    base, sub = split_leg_name(leg)
    if base in ("fixed", "movable", "inverted", "human", "anthropometric") or sub is not None:
        raise InvalidParameterError(
            f"--hip and --knee (hip_joint, knee_joint) name the joints of a URDF file or of a "
            f"robot by name; leg {leg!r} has its own"
        )
    if hip is None or knee is None:
        raise InvalidParameterError("--hip and --knee (hip_joint, knee_joint) go together")
    return {"hip": hip, "knee": knee}


def leg_shape_options(leg: str, fields: Mapping[str, Any]) -> dict[str, Any]:
    """``load_leg`` options of the ``subject_*``, ``hip_joint`` and ``knee_joint`` entries of
    ``fields`` (a setup's attributes, or the command-line options given), checked."""
    return subject_options(
        leg,
        fields.get("subject_height"),
        fields.get("subject_mass"),
        fields.get("subject_sex", "male"),
        fields.get("subject_table", "de_leva"),
    ) | chain_options(leg, fields.get("hip_joint"), fields.get("knee_joint"))


def check_ankle(ankle: bool, leg: str) -> None:
    """Refuse ``ankle=True`` (``--ankle``) for a leg without an ankle to keep."""
    if ankle and not has_optional_ankle(leg):
        raise InvalidParameterError(
            "ankle=True keeps the human leg's ankle (or an anthropometric or Talos leg's); "
            f"leg {leg!r} has its own joints"
        )


def has_optional_ankle(leg: str) -> bool:
    """Whether ``ankle=True`` (``--ankle``) can keep an ankle joint of this leg."""
    base, sub = split_leg_name(leg)
    if base in ("human", "anthropometric"):
        return True
    if base in ROBOT_LEGS:
        return robot_leg_joints(base, sub)[1][2] is not None
    return False


def case_b_options(leg: str) -> dict[str, Any]:
    """The options that give a leg Case B's hip origin (none for legs that have one)."""
    base, _ = split_leg_name(leg)
    if base in ("human", "anthropometric"):
        return {"movable": True}
    if base in ROBOT_LEGS:
        return {"base": "movable"}
    return {}


#: Leg length (hip to ankle, m) of seed 000's leg (l1 + l2), which walks the normal gait's
#: 1.1 s stride: the reference of :func:`dynamically_similar_stride`.
REFERENCE_LEG_LENGTH_M = 1.1
REFERENCE_STRIDE_S = 1.1


def leg_length(leg: Leg) -> float:
    """Hip-to-knee plus knee-to-distal-end length (m) at q = 0.

    The distal end is the ankle joint if the leg keeps one, else a frame named ``*ankle*``
    carried by the knee (a welded foot's), else the farthest frame it carries (a robot's
    foot frame, our URDFs' ``foot``).
    """
    model, data = leg.model, leg.model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    ids = [
        model.getJointId(leg.joints.names[i])
        for i in (leg.joints.hip, leg.joints.knee, leg.joints.ankle)
        if i is not None
    ]
    hip, knee = (data.oMi[j].translation for j in ids[:2])
    if len(ids) > 2:
        end = data.oMi[ids[2]].translation
    else:
        carried = [(fr.name, data.oMf[f].translation) for f, fr in enumerate(model.frames)
                   if fr.parentJoint == ids[1]]  # fmt: skip
        ankles = [p for name, p in carried if "ankle" in name.lower()]
        points = ankles or [p for _, p in carried]
        end = max(points, key=lambda p: float(np.linalg.norm(p - knee)), default=knee)
    return float(np.linalg.norm(knee - hip) + np.linalg.norm(end - knee))


def dynamically_similar_stride(
    leg: Leg, stride_s: float = REFERENCE_STRIDE_S
) -> tuple[float, float]:
    """``(leg length m, stride s)``: a stride of ``stride_s`` on seed 000's 1.1 m leg scaled
    to ``leg`` at an equal Froude number ``v^2 / (g L)`` (dynamic similarity, Alexander and
    Jayes 1983, J. Zool. 201:135-152): times scale with ``sqrt(L / g)``."""
    length = leg_length(leg)
    return length, stride_s * math.sqrt(length / REFERENCE_LEG_LENGTH_M)


class LegShapeFields:
    """What every setup does with its leg fields (a mixin of the setup dataclasses, which
    declare the fields themselves, each in its own order).

    A setup names its leg (``leg_name``) and its subject and chain
    (``subject_height``, ``subject_mass``, ``subject_sex``, ``subject_table``,
    ``hip_joint``, ``knee_joint``).
    """

    leg: str | None

    @property
    def leg_name(self) -> str:
        """The leg actually loaded (this setup's ``leg``)."""
        return str(self.leg)

    def shape_options(self) -> dict[str, Any]:
        """``load_leg`` options of the subject and the chain (:func:`leg_shape_options`)."""
        return leg_shape_options(self.leg_name, vars(self))


class KneeStopFields:
    """A setup's knee stop from its fields ``stop_stiffness``, ``stop_damping``,
    ``sharpness`` and ``switch`` (a mixin of the setup dataclasses)."""

    stop_stiffness: float
    stop_damping: float
    sharpness: float
    switch: Literal["smooth", "exact"]
    stop_deg: float | None

    @property
    def stop_parameters(self) -> SelfImpactParameters:
        """The knee stop: this setup's k, c, r and switch."""
        return SelfImpactParameters(
            stiffness=self.stop_stiffness,
            damping=self.stop_damping,
            sharpness=self.sharpness,
            switch=self.switch,
        )

    def stop_options(self) -> dict[str, Any]:
        """``load_leg`` options of the knee stop: its parameters and, with ``stop_deg`` (deg
        of knee flexion), where it engages."""
        options: dict[str, Any] = {"knee_stop": self.stop_parameters}
        if self.stop_deg is not None:
            options["stop_angle"] = stop_angle_from_flexion_deg(self.stop_deg)
        return options


def setup_from(cls: type[SetupT], fields: Mapping[str, Any]) -> SetupT:
    """``cls(**fields)`` for a setup dataclass, an unknown field refused by name (not a
    ``TypeError``): what ``run_tracking(**fields)`` and its kin build."""
    known = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(fields) - known)
    if unknown:
        raise InvalidParameterError(
            f"{cls.__name__} has no field(s) {unknown}; its fields: {sorted(known)}"
        )
    return cls(**fields)
