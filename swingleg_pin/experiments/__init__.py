"""Experiments, data only (no matplotlib): tracking, consensus, seed 001's set, the studies.

Each module runs its experiment and returns results with JSON-ready summaries;
writing is :mod:`swingleg_pin.results`', drawing :mod:`swingleg_pin.figures`', and the
commands that do all three are :mod:`swingleg_pin.reports`'.
"""

from swingleg_pin.experiments.consensus import ConsensusRun, ConsensusSetup, run_consensus
from swingleg_pin.experiments.tracking import TrackingRun, TrackingSetup, run_tracking

__all__ = [
    "ConsensusRun",
    "ConsensusSetup",
    "TrackingRun",
    "TrackingSetup",
    "run_consensus",
    "run_tracking",
]
