"""swingleg-pin: dynamics and control of a human swing leg, built on Pinocchio.

Quick start::

    import swingleg_pin as sl
    leg = sl.load_leg("fixed")          # seed 000 Case A with the knee stop
    M = leg.mass_matrix([0.2, -0.4])
"""

from swingleg_pin.conventions import AbsoluteMap
from swingleg_pin.errors import (
    InvalidParameterError,
    InvalidStateError,
    LegFileNotFoundError,
    MissingJointError,
    ModelFileError,
    SwingLegError,
    UnknownModelError,
)
from swingleg_pin.forces import (
    ForceLayer,
    KneeStop,
    SelfImpactParameters,
    ViscousDamping,
    self_impact_torque,
)
from swingleg_pin.leg import ForwardDynamicsDerivatives, Leg, LegJoints
from swingleg_pin.models.loader import BUILTIN_LEGS, load_leg

__version__ = "0.1.0"

__all__ = [
    "BUILTIN_LEGS",
    "AbsoluteMap",
    "ForceLayer",
    "ForwardDynamicsDerivatives",
    "InvalidParameterError",
    "InvalidStateError",
    "KneeStop",
    "Leg",
    "LegFileNotFoundError",
    "LegJoints",
    "MissingJointError",
    "ModelFileError",
    "SelfImpactParameters",
    "SwingLegError",
    "UnknownModelError",
    "ViscousDamping",
    "load_leg",
    "self_impact_torque",
]
