"""Exceptions raised by swingleg-pin: one tree, all defined here.

Every error the package raises on purpose derives from :class:`SwingLegError`,
so ``except swingleg_pin.SwingLegError`` catches all of them. The concrete types
also derive from the matching built-in (``ValueError``, ``FileNotFoundError``,
``RuntimeError``) so that generic handlers keep working::

    SwingLegError
    ├── ModelFileError (ValueError)
    │   ├── LegFileNotFoundError (FileNotFoundError)
    │   └── MissingJointError
    ├── UnknownModelError (ValueError)
    ├── InvalidParameterError (ValueError)
    │   ├── GraphError
    │   ├── UnderactuatedError
    │   ├── SpecError
    │   └── ResourceLimitError
    ├── InvalidStateError (ValueError)
    ├── InputFileError (ValueError)
    │   ├── GaitDataError
    │   └── ResultFileError (also a VisualizationError)
    ├── SimulationError (RuntimeError)
    │   ├── NoGaitError
    │   └── IntegrationError
    │       ├── StepSizeUnderflowError
    │       ├── DivergenceError
    │       └── WorkBudgetError
    └── VisualizationError (RuntimeError)
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # no import of numpy here: the command line starts with this module
    import numpy as np


class SwingLegError(Exception):
    """Root of all swingleg-pin exceptions."""


class ModelFileError(SwingLegError, ValueError):
    """A URDF file is missing, unreadable, malformed, physically invalid or not a sagittal leg."""


class LegFileNotFoundError(ModelFileError, FileNotFoundError):
    """A URDF path does not exist."""


class MissingJointError(ModelFileError):
    """A URDF lacks a joint the leg needs (hip, knee, ...)."""


class UnknownModelError(SwingLegError, ValueError):
    """A model name is neither a built-in leg nor an existing file."""


class InvalidParameterError(SwingLegError, ValueError):
    """A physical or numerical parameter is out of its valid range or not a real number."""


class GraphError(InvalidParameterError):
    """A graph is malformed, or some agent cannot reach the leader."""


class UnderactuatedError(InvalidParameterError):
    """The input cannot move every agent independently (``B_v`` not invertible)."""


class SpecError(InvalidParameterError):
    """A sweep spec is malformed or one of its values is refused."""


class ResourceLimitError(InvalidParameterError):
    """A run would need more samples, frames, bytes or work than a stated limit allows."""


class InvalidStateError(SwingLegError, ValueError):
    """A state, velocity or torque vector has the wrong shape, type, or is not finite."""


class InputFileError(SwingLegError, ValueError):
    """An input file is missing, not a regular file, too large, or not of its format."""


class GaitDataError(InputFileError):
    """A gait data file or reference is unusable (missing columns, NaN, bad time, ...)."""


class SimulationError(SwingLegError, RuntimeError):
    """A simulation diverged or could not reach its end time."""


class NoGaitError(SimulationError):
    """No period-k gait was found at a slope (an outcome of the search, not bad input)."""


class IntegrationError(SimulationError):
    """The integrator could not continue; ``t`` and ``y`` are where it stopped."""

    def __init__(self, message: str, t: float, y: np.ndarray) -> None:
        super().__init__(message)
        self.t = t
        self.y = y


class StepSizeUnderflowError(IntegrationError):
    """The step size fell below what double precision can represent."""

    def __init__(self, t: float, y: np.ndarray) -> None:
        super().__init__(f"step size underflow at t = {t:.9g}", t, y)


class DivergenceError(IntegrationError):
    """The state left the allowed bound: the run diverged."""

    def __init__(self, t: float, y: np.ndarray, bound: float) -> None:
        super().__init__(f"|state| exceeded {bound:g} at t = {t:.9g}", t, y)


class WorkBudgetError(IntegrationError):
    """The integrator used its budget of right-hand-side evaluations before the end."""

    def __init__(self, t: float, y: np.ndarray, budget: int) -> None:
        super().__init__(
            f"used its budget of {budget} right-hand sides by t = {t:.6g} s: the closed loop is "
            "too stiff for the tolerances (very high gains, a very stiff or sharp stop, a tiny "
            "control period); raise max_rhs_evaluations (--max-rhs) if this is intended",
            t,
            y,
        )
        self.budget = budget

    def named(self, who: str) -> WorkBudgetError:
        """This error with the message prefixed by ``who`` (the leg)."""
        self.args = (f"{who}: the simulation {self.args[0]}",)
        return self


class GaitFitWarning(UserWarning):
    """A gait reference fits its file less well than it should (see ``check_fit``)."""


class VisualizationError(SwingLegError, RuntimeError):
    """The viewer cannot start (port in use, ...) or a result cannot be shown."""


class ResultFileError(InputFileError, VisualizationError):
    """A result file is not a complete, well-formed swingleg result (so it cannot be shown)."""


__all__ = [
    "DivergenceError",
    "GaitDataError",
    "GaitFitWarning",
    "GraphError",
    "InputFileError",
    "IntegrationError",
    "InvalidParameterError",
    "InvalidStateError",
    "LegFileNotFoundError",
    "MissingJointError",
    "ModelFileError",
    "ResourceLimitError",
    "ResultFileError",
    "SimulationError",
    "StepSizeUnderflowError",
    "SwingLegError",
    "UnderactuatedError",
    "UnknownModelError",
    "VisualizationError",
    "WorkBudgetError",
]


class OptimalControlError(SwingLegError, RuntimeError):
    """An optimal-control problem that cannot be posed or solved (which constraint, which stage)."""


class InfeasibleProblemError(OptimalControlError, ValueError):
    """An optimal-control problem refused before solving: a constraint that no torque can meet."""
