"""Controllers: computed-torque tracking."""

from swingleg_pin.control.computed_torque import (
    DEFAULT_DAMPING_RATIO,
    DEFAULT_NATURAL_FREQUENCY,
    ComputedTorque,
    TrackingGains,
    perturbed_leg,
)

__all__ = [
    "DEFAULT_DAMPING_RATIO",
    "DEFAULT_NATURAL_FREQUENCY",
    "ComputedTorque",
    "TrackingGains",
    "perturbed_leg",
]
