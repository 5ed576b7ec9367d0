"""Exceptions raised by swingleg-pin.

Every error the package raises on purpose derives from :class:`SwingLegError`,
so ``except swingleg_pin.SwingLegError`` catches all of them. The concrete types
also derive from the matching built-in (``ValueError``, ``FileNotFoundError``)
so that generic handlers keep working.
"""

from __future__ import annotations


class SwingLegError(Exception):
    """Root of all swingleg-pin exceptions."""


class ModelFileError(SwingLegError, ValueError):
    """A URDF file is missing, unreadable, malformed or not a sagittal leg."""


class LegFileNotFoundError(ModelFileError, FileNotFoundError):
    """A URDF path does not exist."""


class MissingJointError(ModelFileError):
    """A URDF lacks a joint the leg needs (hip, knee, ...)."""


class UnknownModelError(SwingLegError, ValueError):
    """A model name is neither a built-in leg nor an existing file."""


class InvalidParameterError(SwingLegError, ValueError):
    """A physical or numerical parameter is out of its valid range."""


class InvalidStateError(SwingLegError, ValueError):
    """A state, velocity or torque vector has the wrong length or is not finite."""


class GaitDataError(SwingLegError, ValueError):
    """A gait data file or reference is unusable (missing columns, NaN, bad time, ...)."""


class SimulationError(SwingLegError, RuntimeError):
    """A simulation diverged or could not reach its end time."""


class VisualizationError(SwingLegError, RuntimeError):
    """The viewer cannot start (port in use, ...) or a result file cannot be shown."""
