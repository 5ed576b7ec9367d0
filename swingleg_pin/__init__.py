"""swingleg-pin: dynamics and control of a human swing leg, built on Pinocchio.

Quick start:

>>> import swingleg_pin as sl
>>> leg = sl.load_leg("fixed")  # seed 000 Case A with the knee stop
>>> M = leg.mass_matrix([0.2, -0.4])
>>> M.shape, bool(abs(M[0, 1] - M[1, 0]) < 1e-15)
((2, 2), True)

The names below are loaded on first use (PEP 562), so that ``import
swingleg_pin`` and the command line start at once; ``from swingleg_pin import
X`` works as for any module.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from swingleg_pin.errors import (
    DivergenceError,
    GaitDataError,
    GaitFitWarning,
    GraphError,
    InfeasibleProblemError,
    InputFileError,
    IntegrationError,
    InvalidParameterError,
    InvalidStateError,
    LegFileNotFoundError,
    MissingJointError,
    ModelFileError,
    NoGaitError,
    OptimalControlError,
    ResourceLimitError,
    ResultFileError,
    SimulationError,
    SpecError,
    StepSizeUnderflowError,
    SwingLegError,
    UnderactuatedError,
    UnknownModelError,
    VisualizationError,
    WorkBudgetError,
)

__version__ = "0.1.0"

#: Public name -> the module that defines it.
_LAZY = {
    "AbsoluteMap": "swingleg_pin.conventions",
    "ForceLayer": "swingleg_pin.forces",
    "KneeStop": "swingleg_pin.forces",
    "LimitStop": "swingleg_pin.forces",
    "SelfImpactParameters": "swingleg_pin.forces",
    "ViscousDamping": "swingleg_pin.forces",
    "self_impact_torque": "swingleg_pin.forces",
    "ForwardDynamicsDerivatives": "swingleg_pin.leg",
    "Leg": "swingleg_pin.leg",
    "LegJoints": "swingleg_pin.leg",
    "BUILTIN_LEGS": "swingleg_pin.models.names",
    "load_leg": "swingleg_pin.models.loader",
    "simulate": "swingleg_pin.simulation.simulate",
    "run_tracking": "swingleg_pin.experiments.tracking",
    "run_consensus": "swingleg_pin.experiments.consensus",
    "load_run": "swingleg_pin.visualization.replay",
}

if TYPE_CHECKING:
    from swingleg_pin.conventions import AbsoluteMap
    from swingleg_pin.experiments.consensus import run_consensus
    from swingleg_pin.experiments.tracking import run_tracking
    from swingleg_pin.forces import (
        ForceLayer,
        KneeStop,
        LimitStop,
        SelfImpactParameters,
        ViscousDamping,
        self_impact_torque,
    )
    from swingleg_pin.leg import ForwardDynamicsDerivatives, Leg, LegJoints
    from swingleg_pin.models.loader import load_leg
    from swingleg_pin.models.names import BUILTIN_LEGS
    from swingleg_pin.simulation.simulate import simulate
    from swingleg_pin.visualization.replay import load_run


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        try:  # a sub-package (swingleg_pin.simulation, ...) used as an attribute
            return importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError:
            raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "BUILTIN_LEGS",
    "AbsoluteMap",
    "DivergenceError",
    "ForceLayer",
    "ForwardDynamicsDerivatives",
    "GaitDataError",
    "GaitFitWarning",
    "GraphError",
    "InfeasibleProblemError",
    "InputFileError",
    "IntegrationError",
    "InvalidParameterError",
    "InvalidStateError",
    "KneeStop",
    "LimitStop",
    "Leg",
    "LegFileNotFoundError",
    "LegJoints",
    "MissingJointError",
    "ModelFileError",
    "NoGaitError",
    "OptimalControlError",
    "ResourceLimitError",
    "SpecError",
    "ResultFileError",
    "SelfImpactParameters",
    "SimulationError",
    "StepSizeUnderflowError",
    "SwingLegError",
    "UnderactuatedError",
    "UnknownModelError",
    "ViscousDamping",
    "VisualizationError",
    "WorkBudgetError",
    "load_leg",
    "load_run",
    "run_consensus",
    "run_tracking",
    "self_impact_torque",
    "simulate",
]
