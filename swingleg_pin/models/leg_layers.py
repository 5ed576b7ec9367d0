"""A loaded leg's force layers: the knee stop, limit stops at the URDF's limits, URDF damping."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from swingleg_pin.errors import InvalidParameterError, InvalidStateError
from swingleg_pin.forces import (
    ForceLayer,
    KneeStop,
    LimitStop,
    SelfImpactParameters,
    ViscousDamping,
)
from swingleg_pin.leg import Leg
from swingleg_pin.models.names import STOP_KEYS
from swingleg_pin.validation import finite, non_negative, real_array


def _knee_offset(leg: Leg) -> float:
    """``o`` of the hyperextension angle ``h = theta2 - theta1 = direction q_knee + o``."""
    knee, hip = leg.joints.knee, leg.joints.hip
    assert knee is not None
    return float(leg.absolute_map.offset[knee] - leg.absolute_map.offset[hip])


def _stop_coordinate(leg: Leg, direction: float, stop_angle: float) -> float:
    """The knee joint coordinate at hyperextension angle ``stop_angle`` (rad)."""
    return direction * (stop_angle - _knee_offset(leg))


def with_knee_stop(leg: Leg, params: SelfImpactParameters, stop_angle: float | None = None) -> Leg:
    """A copy of ``leg`` whose knee stop has ``params`` (and engages at ``stop_angle``, rad of
    hyperextension, if given), as ``load_leg(..., knee_stop=params, stop_angle=...)`` builds it.

    The Pinocchio model is shared (it is not changed); the other layers are kept,
    and joint-limit stops that had the knee stop's parameters (the default of
    ``limit_stops=True``) get ``params`` too, as ``load_leg`` gives them.
    Cheaper than loading the URDF again: what a parameter study does per cell.
    """
    stop = leg.stop
    if stop is None:
        raise InvalidParameterError(f"leg {leg.name!r} has no knee stop to set")
    position = (
        stop.stop_position
        if stop_angle is None
        else _stop_coordinate(leg, stop.direction, finite(stop_angle, "stop angle (rad)"))
    )
    new = KneeStop(stop.index, stop.direction, position, params, stop.name)
    layers: list[ForceLayer] = []
    for layer in leg.layers:
        if layer is stop:
            layers.append(new)
        elif isinstance(layer, LimitStop) and layer.params == stop.params:
            layers.append(dataclasses.replace(layer, params=params))
        else:
            layers.append(layer)
    return dataclasses.replace(leg, layers=layers)


def _stop_parameters(options: dict[str, object]) -> SelfImpactParameters:
    """The knee stop's parameters of ``load_leg``'s options (Table 1 where not given)."""
    stop_opt = options.get("knee_stop", True)
    if isinstance(stop_opt, SelfImpactParameters):
        return stop_opt
    kw: dict[str, Any] = {}  # checked by check_options, and by SelfImpactParameters
    for key, field in (
        ("k", "stiffness"),
        ("c", "damping"),
        ("r", "sharpness"),
        ("r_force", "force_sharpness"),
        ("switch", "switch"),
    ):
        if key in options:
            kw[field] = options[key]
    return SelfImpactParameters(**kw)


#: Limits this far from zero (rad) or farther mean "no limit" (Pinocchio's default for a
#: joint without one is 1.8e308): no stop is installed there, and a knee without a limit
#: gets its stop at the straight knee. Every other URDF limit is a stop, however wide
#: (Solo's and ANYmal's +-10 rad are, as their files say).
NO_LIMIT_RAD = 1e10


def _limit_stops(
    leg: Leg, knee_stop: KneeStop | None, option: object, base: SelfImpactParameters
) -> list[ForceLayer]:
    """A self-impact stop at each finite limit of the revolute joints (see :func:`load_leg`).

    The knee's limit on its stop's side is the knee stop itself (it is not doubled,
    even where ``stop_angle`` moved the knee stop off the limit).
    """
    if option is True:
        chosen: dict[str, object] = {}
    elif isinstance(option, dict):
        chosen = dict(option)
    else:
        raise InvalidParameterError(
            "load_leg option limit_stops must be True, False or a dict {stop name: "
            f"SelfImpactParameters}}, got {option!r}"
        )
    model = leg.model
    stops: list[ForceLayer] = []
    names = []
    for i in leg.joints.revolute:
        jname = leg.joints.names[i]
        iq = model.joints[model.getJointId(jname)].idx_q
        for end, position, direction in (
            ("lower", float(model.lowerPositionLimit[iq]), -1.0),
            ("upper", float(model.upperPositionLimit[iq]), 1.0),
        ):
            if not (math.isfinite(position) and abs(position) < NO_LIMIT_RAD):
                continue
            if knee_stop is not None and i == knee_stop.index and direction == knee_stop.direction:
                continue
            name = f"{jname}:{end}"
            names.append(name)
            params = chosen.pop(name, base)
            if not isinstance(params, SelfImpactParameters):
                raise InvalidParameterError(
                    f"load_leg option limit_stops[{name!r}] must be SelfImpactParameters, "
                    f"got {params!r}"
                )
            stops.append(LimitStop(i, direction, position, params, name))
    if chosen:
        raise InvalidParameterError(
            f"load_leg option limit_stops names no stop of leg {leg.name!r}: {sorted(chosen)}; "
            f"its limit stops: {names}"
        )
    return stops


def _urdf_damping(leg: Leg) -> list[ForceLayer]:
    """The URDF's ``<dynamics damping>`` of the revolute joints as a viscous layer (or none)."""
    model = leg.model
    rev = leg.joints.revolute
    ids = [model.joints[model.getJointId(leg.joints.names[i])].idx_v for i in rev]
    coeffs = [float(model.damping[j]) for j in ids]
    if not any(c > 0.0 for c in coeffs):
        return []
    return [ViscousDamping(indices=rev, coefficients=tuple(coeffs), name="urdf_damping")]


def install_layers(
    leg: Leg, signs: dict[int, float], options: dict[str, object], default_limit_stops: bool = False
) -> None:
    layers: list[ForceLayer] = []
    knee_stop: KneeStop | None = None
    knee = leg.joints.knee
    stop_opt = options.get("knee_stop", True)
    if knee is not None and stop_opt is not False and stop_opt is not None:
        params = _stop_parameters(options)
        direction = signs[knee]
        if "stop_angle" in options and options["stop_angle"] is not None:
            h_stop = finite(options["stop_angle"], "load_leg option stop_angle (rad)")
            stop_q = _stop_coordinate(leg, direction, h_stop)
        else:
            o_knee = _knee_offset(leg)
            jid = leg.model.getJointId(leg.joints.names[knee])
            iq = leg.model.joints[jid].idx_q
            limit = (
                leg.model.upperPositionLimit[iq]
                if direction > 0
                else leg.model.lowerPositionLimit[iq]
            )
            stop_q = (
                float(limit)
                if math.isfinite(limit) and abs(limit) < NO_LIMIT_RAD
                else direction * -o_knee
            )
        knee_stop = KneeStop(index=knee, direction=direction, stop_position=stop_q, params=params)
        layers.append(knee_stop)
    elif any(k in options for k in STOP_KEYS + ("stop_angle",)) and knee is None:
        raise InvalidParameterError(f"leg {leg.name!r} has no knee, so no knee stop to configure")
    limit_opt = options.get("limit_stops", default_limit_stops)
    if limit_opt is not False and limit_opt is not None:
        base = knee_stop.params if knee_stop is not None else _stop_parameters(options)
        layers += _limit_stops(leg, knee_stop, limit_opt, base)
    damping = options.get("joint_damping")
    if damping is None:
        layers += _urdf_damping(leg)
    else:
        rev = leg.joints.revolute
        try:
            values = real_array(damping, "load_leg option joint_damping (N m s/rad)")
            coeffs = np.broadcast_to(values, (len(rev),))
        except (InvalidStateError, ValueError):
            raise InvalidParameterError(
                f"load_leg option joint_damping must be one number or {len(rev)} (one per "
                f"revolute joint {[leg.joints.names[i] for i in rev]}), got {damping!r}"
            ) from None
        for b in coeffs:
            non_negative(b, "joint damping (load_leg option joint_damping, N m s/rad)")
        layers.append(ViscousDamping(indices=rev, coefficients=tuple(float(b) for b in coeffs)))
    leg.layers = layers
