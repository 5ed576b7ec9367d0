"""Closed-loop simulation with knee-stop events."""

from swingleg_pin.simulation.simulate import (
    Controller,
    IntegratorOptions,
    SimulationResult,
    simulate,
)

__all__ = ["Controller", "IntegratorOptions", "SimulationResult", "simulate"]
