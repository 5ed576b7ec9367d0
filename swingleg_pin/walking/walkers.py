"""Every walker by name: the one table from parameters to a walker.

A new walker is a new module (its parameters dataclass with a ``walker_kind``, its walker
class) and one row here.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from swingleg_pin.errors import InvalidParameterError
from swingleg_pin.walking.biped import BipedParameters, BipedWalker
from swingleg_pin.walking.knee_stop import KneeStopWalker
from swingleg_pin.walking.kneed import KneedParameters, KneedWalker
from swingleg_pin.walking.models import WalkerParameters
from swingleg_pin.walking.powered import PoweredParameters, PoweredSimplestWalker
from swingleg_pin.walking.step import StraightLegWalker
from swingleg_pin.walking.walker import Walker

Parameters = WalkerParameters | KneedParameters | PoweredParameters | BipedParameters

#: ``walker_kind`` -> the walker's class (built as ``cls(parameters, slope)``).
WALKERS: dict[str, Callable[[Any, float], Walker]] = {
    "simplest": StraightLegWalker,
    "compass": StraightLegWalker,
    "kneed": KneedWalker,
    "kneed-stop": KneeStopWalker,
    "simplest-powered": PoweredSimplestWalker,
    "biped": BipedWalker,
}


def models_for(p: Parameters, slope: float) -> Walker:
    """The walker of parameters ``p`` on ``slope`` (rad)."""
    build = WALKERS.get(p.walker_kind)
    if build is None:  # pragma: no cover - a parameters class without its row
        raise InvalidParameterError(f"no walker for parameters of kind {p.walker_kind!r}")
    return build(p, slope)


build_walker = models_for
