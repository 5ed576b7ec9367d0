"""Compatibility module.

Compatibility: the names of ``swingleg_pin.studies`` now live in
:mod:`swingleg_pin.experiments.studies` and :mod:`swingleg_pin.reports.studies`. Kept so that
code written against earlier versions keeps working; new code imports from the modules named
here.
"""

from swingleg_pin.experiments.studies import (  # noqa: F401
    SHARPNESS_SWEEP,
    compensation_and_mismatch,
    sharpness_convergence,
)
from swingleg_pin.reports.studies import run_all  # noqa: F401
