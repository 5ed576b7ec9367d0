"""Compatibility module.

Compatibility: the names of ``swingleg_pin.tracking`` now live in
:mod:`swingleg_pin.experiments.tracking` (the experiment), :mod:`swingleg_pin.results`
(``save_run`` is ``save_tracking_run``) and :mod:`swingleg_pin.reports.tables`.  Kept so that
code written against earlier versions keeps working; new code imports from the modules named
here.
"""

from swingleg_pin.experiments.tracking import (  # noqa: F401
    DEFAULT_STOP_DEG,
    TrackingRun,
    TrackingSetup,
    check_fit,
    leg_options,
    load_plant,
    percent_of_range,
    reference_section,
    run_tracking,
    summarize,
)
from swingleg_pin.reports.tables import metrics_table, reference_line  # noqa: F401
from swingleg_pin.results import save_tracking_run as save_run  # noqa: F401
