"""Compatibility module.

Compatibility: the names of ``swingleg_pin.tables`` now live in
:mod:`swingleg_pin.reports.tables`. Kept so that code written against earlier versions keeps
working; new code imports from the modules named here.
"""

from swingleg_pin.reports.tables import (  # noqa: F401
    consensus_table,
    format_table,
    metrics_table,
    reference_line,
)
