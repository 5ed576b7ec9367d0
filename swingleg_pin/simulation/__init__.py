"""Closed-loop simulation with knee-stop events, one run or many at once."""

from swingleg_pin.simulation.batch import BatchMember, BatchResult, simulate_batch
from swingleg_pin.simulation.simulate import (
    Controller,
    IntegratorOptions,
    SimulationResult,
    simulate,
)

__all__ = [
    "BatchMember",
    "BatchResult",
    "Controller",
    "IntegratorOptions",
    "SimulationResult",
    "simulate",
    "simulate_batch",
]
