"""Compatibility module.

Compatibility: the names of ``swingleg_pin.plots`` now live in
:mod:`swingleg_pin.figures.tracking`, :mod:`swingleg_pin.figures.comparison` and
:mod:`swingleg_pin.figures.style`.  Kept so that code written against earlier versions keeps
working; new code imports from the modules named here.
"""

from swingleg_pin.figures.comparison import comparison_figure  # noqa: F401
from swingleg_pin.figures.style import (  # noqa: F401
    DESIRED,
    SHADE,
    STYLE,
    TRACKED,
    plt,
    save_figure,
    shade_activations,
)
from swingleg_pin.figures.tracking import tracking_figures  # noqa: F401
