"""The names :func:`~swingleg_pin.models.loader.load_leg` takes: the legs by name and the options
of each route."""

from __future__ import annotations

from swingleg_pin.errors import InvalidParameterError
from swingleg_pin.forces import SelfImpactParameters
from swingleg_pin.models.robots import ROBOT_LEGS
from swingleg_pin.validation import real

#: The built-in legs that load without options (``swingleg info`` shows them).
BUILTIN_LEGS = ("fixed", "movable", "inverted", "human")

#: Every name :func:`load_leg` takes besides file paths: the built-in legs, a subject's
#: ``anthropometric`` leg and example-robot-data's robots (``"solo12"`` or ``"solo12:FL"``).
LEG_NAMES = BUILTIN_LEGS + ("anthropometric",) + tuple(ROBOT_LEGS)

#: The options of each route of ``load_leg`` (see its docstring): the seed legs' geometry,
#: the knee stop's parameters, a URDF's joint roles, the human leg, a subject's leg, a
#: reduction, a robot's leg.
GEOMETRY_KEYS = ("m1", "m2", "l1", "l2")
STOP_KEYS = ("k", "c", "r", "r_force", "switch")
ROLE_KEYS = ("hip", "knee", "ankle", "hip_x", "hip_z")
HUMAN_KEYS = ("side", "leg", "ankle_joint", "movable")
ANTHROPOMETRIC_KEYS = ("height", "mass", "sex", "table", "ankle_joint", "movable")
REDUCTION_KEYS = ("lock", "base", "up", "forward", "srdf")
ROBOT_KEYS = ("leg", "ankle_joint", "lock", "base", "hip", "knee", "ankle")
#: The options every route takes.
COMMON_KEYS = ("knee_stop", "stop_angle", "joint_damping", "limit_stops") + STOP_KEYS


def split_leg_name(name: str) -> tuple[str, str | None]:
    """``("solo12", "FL")`` of ``"solo12:FL"`` (a robot's or the human's leg).

    Any other name or path is ``(name, None)``.
    """
    base, sep, leg = name.partition(":")
    if sep and leg and (base in ROBOT_LEGS or base == "human"):
        return base, leg
    return name, None


def is_leg_name(name: str) -> bool:
    """True if ``name`` is a leg of :data:`LEG_NAMES` (with or without ``:LEG``), not a path."""
    return split_leg_name(name)[0] in LEG_NAMES


def check_options(options: dict[str, object]) -> None:
    """Refuse option values of the wrong type, naming the option."""
    for key in (
        "hip",
        "knee",
        "ankle",
        "hip_x",
        "hip_z",
        "side",
        "switch",
        "leg",
        "sex",
        "table",
        "up",
        "forward",
        "srdf",
    ):
        value = options.get(key)
        if value is not None and not isinstance(value, str):
            raise InvalidParameterError(f"load_leg option {key} must be a string, got {value!r}")
    for key in ("k", "c", "r", "r_force"):
        if key in options and not (key == "r_force" and options[key] is None):
            real(options[key], f"load_leg option {key}")
    stop = options.get("knee_stop", True)
    if not (stop is None or isinstance(stop, bool | SelfImpactParameters)):
        raise InvalidParameterError(
            f"load_leg option knee_stop must be True, False or SelfImpactParameters, got {stop!r}"
        )


def check_option_names(key: str, options: dict[str, object]) -> None:
    """Refuse options that leg ``key``'s route of ``load_leg`` does not take, naming them."""
    if key in ROBOT_LEGS:
        allowed = set(COMMON_KEYS) | set(ROBOT_KEYS)
    elif key == "anthropometric":
        allowed = set(COMMON_KEYS) | set(ANTHROPOMETRIC_KEYS)
    elif key in BUILTIN_LEGS:
        allowed = set(COMMON_KEYS)
        allowed |= set(HUMAN_KEYS) if key == "human" else set(GEOMETRY_KEYS)
    else:
        allowed = set(COMMON_KEYS) | set(ROLE_KEYS) | set(REDUCTION_KEYS)
    unknown = sorted(set(options) - allowed)
    if unknown:
        raise InvalidParameterError(
            f"load_leg({key!r}): unknown option(s) {unknown}; accepted: {sorted(allowed)}"
        )
