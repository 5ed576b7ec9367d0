"""Parameter studies at any scale: sweep specs, their cells on Dask, one tidy table.

``read_spec(path)`` checks and expands a TOML spec (:mod:`.spec`); ``run_sweep(spec,
out_dir, ...)`` runs it on a Dask cluster, resumably (:mod:`.execute`); ``load(out_dir)``
returns the table as a pandas DataFrame (:mod:`.table`). See docs/sweeps.md.
"""

from swingleg_pin.sweep.execute import SweepReport, run_sweep
from swingleg_pin.sweep.spec import SpecError, SweepSpec, read_spec
from swingleg_pin.sweep.table import load

__all__ = ["SpecError", "SweepReport", "SweepSpec", "load", "read_spec", "run_sweep"]
