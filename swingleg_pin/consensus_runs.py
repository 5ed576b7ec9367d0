"""Compatibility module.

Compatibility: the names of ``swingleg_pin.consensus_runs`` now live in
:mod:`swingleg_pin.experiments.consensus`, :mod:`swingleg_pin.experiments.seed001`,
:mod:`swingleg_pin.reports.seed001` and :mod:`swingleg_pin.reports.tables`.  Kept so that code
written against earlier versions keeps working; new code imports from the modules named here.
"""

from swingleg_pin.experiments.consensus import (  # noqa: F401
    SEED001_OFFSET_START,
    ConsensusRun,
    ConsensusSetup,
    run_consensus,
)
from swingleg_pin.reports.seed001 import (  # noqa: F401
    compare_with_computed_torque,
    reproduce_seed001,
)
from swingleg_pin.reports.tables import consensus_table  # noqa: F401
