"""Compatibility module.

Compatibility: the names of ``swingleg_pin.plots_consensus`` now live in
:mod:`swingleg_pin.figures.consensus`. Kept so that code written against earlier versions keeps
working; new code imports from the modules named here.
"""

from swingleg_pin.figures.consensus import (  # noqa: F401
    consensus_figures,
    seed001_figures,
    seed001_torques,
)
