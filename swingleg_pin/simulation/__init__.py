"""Closed-loop simulation with knee-stop events, one run or many at once.

- :mod:`~swingleg_pin.simulation.records`: what a run takes and returns
  (:class:`Controller`, :class:`IntegratorOptions`, :class:`SimulationResult`).
- :mod:`~swingleg_pin.simulation.integrator`: the Dormand-Prince integrator with events.
- :mod:`~swingleg_pin.simulation.closed_loop`: the closed loop's right-hand side and stop event.
- :mod:`~swingleg_pin.simulation.simulate`: one run, :func:`simulate`.
- :mod:`~swingleg_pin.simulation.batch`: many runs in lockstep, :func:`simulate_batch`.
"""

from swingleg_pin.simulation.batch import BatchMember, BatchResult, simulate_batch
from swingleg_pin.simulation.records import Controller, IntegratorOptions, SimulationResult
from swingleg_pin.simulation.simulate import simulate

__all__ = [
    "BatchMember",
    "BatchResult",
    "Controller",
    "IntegratorOptions",
    "SimulationResult",
    "simulate",
    "simulate_batch",
]
