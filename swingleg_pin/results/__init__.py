"""Results: run summaries, result files, run directories and the leg a result was run on.

The layer above :mod:`swingleg_pin.simulation`: it writes and reads what the
simulators return, and knows nothing of the experiments that ran them (they
hand it plain data: a :class:`~swingleg_pin.simulation.SimulationResult` or
arrays, a summary, their setup as a dict).

- :mod:`~swingleg_pin.results.summaries`: the typed ``summary.json`` documents.
- :mod:`~swingleg_pin.results.result_file`: ``result.npz``, written and read validated.
- :mod:`~swingleg_pin.results.leg_spec`: the leg stored in a result.
- :mod:`~swingleg_pin.results.run_directory`: ``--out DIR`` and its manifest.
"""

from swingleg_pin.results.leg_spec import leg_spec, parse_leg_spec
from swingleg_pin.results.result_file import (
    RESULT_FORMAT,
    ArrayFormat,
    read_result,
    save_run,
    save_simulated_run,
    save_simulation,
)
from swingleg_pin.results.run_directory import MANIFEST, RunDirectory
from swingleg_pin.results.summaries import (
    ConsensusSummary,
    CoordinateMetrics,
    StopSummary,
    Summary,
    TrackingSummary,
)

__all__ = [
    "MANIFEST",
    "RESULT_FORMAT",
    "ArrayFormat",
    "ConsensusSummary",
    "CoordinateMetrics",
    "RunDirectory",
    "StopSummary",
    "Summary",
    "TrackingSummary",
    "leg_spec",
    "parse_leg_spec",
    "read_result",
    "save_run",
    "save_simulated_run",
    "save_simulation",
]
