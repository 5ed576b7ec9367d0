"""The batch's members and its result: one run each, its own outcome."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from swingleg_pin.errors import SimulationError, SwingLegError
from swingleg_pin.leg import Leg
from swingleg_pin.reference.fourier import FourierSeries
from swingleg_pin.reference.gait import JointReference
from swingleg_pin.simulation.records import Controller, IntegratorOptions, SimulationResult


@dataclass
class BatchMember:
    """One run of a batch: the arguments :func:`~swingleg_pin.simulation.simulate` takes.

    Attributes:
        plant: the simulated leg (with its force layers).
        controller: motor torque; ``None`` = passive. Continuous
            :class:`~swingleg_pin.control.ComputedTorque` controllers are
            vectorized; others are called member by member.
        duration: end time (s).
        reference: desired trajectory (error coordinates, outputs).
        q0, v0: initial state; default the reference at t = 0 (else zero).
        control_period: sampling period of the controller (s), or None.
        options: integrator settings; ``None`` = the batch's.
    """

    plant: Leg
    controller: Controller | None
    duration: float
    reference: JointReference | None = None
    q0: np.ndarray | None = None
    v0: np.ndarray | None = None
    control_period: float | None = None
    options: IntegratorOptions | None = None


@dataclass
class BatchResult:
    """Outcomes of :func:`simulate_batch`, in member order.

    Attributes:
        outcomes: member ``j``'s :class:`SimulationResult`, or the
            :class:`~swingleg_pin.errors.SimulationError` it failed with.
        stats: the batch's counters: ``members``, ``failed``, ``passes`` (lockstep
            iterations), ``wall_time_s``, ``threads``.
    """

    outcomes: list[SimulationResult | SimulationError]
    stats: dict[str, object] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.outcomes)

    def __iter__(self) -> Iterator[SimulationResult | SimulationError]:
        return iter(self.outcomes)

    @property
    def failed(self) -> list[int]:
        """Indices of the members that failed."""
        return [j for j, o in enumerate(self.outcomes) if isinstance(o, SimulationError)]

    def result(self, j: int) -> SimulationResult:
        """Member ``j``'s result, or raise the error it failed with."""
        outcome = self.outcomes[j]
        if isinstance(outcome, SimulationError):
            raise outcome
        return outcome

    def results(self) -> list[SimulationResult]:
        """Every member's result; raises the first member's error if any failed."""
        return [self.result(j) for j in range(len(self.outcomes))]


def reference_key(ref: JointReference) -> tuple:
    """A key equal for references that sample alike (Fourier: by coefficients)."""
    series = ref.series
    if not isinstance(series, FourierSeries):
        return ("id", id(ref))
    parts = (series.mean, series.cos, series.sin, ref._drift)
    return ("fourier", series.period, *(np.ascontiguousarray(x).tobytes() for x in parts))


def prefixed(exc: SwingLegError, j: int) -> SwingLegError:
    """``exc`` with its message prefixed by ``batch member j``."""
    exc.args = (f"batch member {j}: {exc.args[0] if exc.args else exc}",)
    return exc
