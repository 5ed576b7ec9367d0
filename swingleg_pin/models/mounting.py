"""Mounting a reduced leg in our frame, on a fixed hip or on Case B's hip origin.

Shared by the ``human`` leg (:mod:`swingleg_pin.models.human`) and any reduced URDF
(:mod:`swingleg_pin.models.reduction`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin


def carrier_model(
    movable: bool, name: str = "human_leg"
) -> tuple[pin.Model, pin.GeometryModel, int]:
    """Empty model, or two massless prismatic joints (hip_x, hip_z), with the mount frame."""
    model = pin.Model()
    model.name = name
    parent = 0
    if movable:
        for name, joint in (("hip_x", pin.JointModelPX()), ("hip_z", pin.JointModelPZ())):
            one = np.ones(1)
            parent = model.addJoint(
                parent,
                joint,
                pin.SE3.Identity(),
                name,
                1000.0 * one,
                20.0 * one,
                -100.0 * one,
                100.0 * one,
            )
    frame = model.addFrame(
        pin.Frame("hip_mount", parent, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME)
    )
    return model, pin.GeometryModel(), frame


def mount_leg(
    reduced: pin.Model,
    geometries: Sequence[pin.GeometryModel],
    movable: bool,
    placement: pin.SE3,
    name: str,
) -> tuple[pin.Model, list[pin.GeometryModel]]:
    """``reduced`` under ``placement`` (world <- file) on a fixed hip or Case B's carrier.

    The locked upper body (the reduced model's universe inertia) is dropped: it is
    not the swing leg. Returns ``(model, merged geometries)`` (empty without geometry).
    """
    reduced.inertias[0] = pin.Inertia.Zero()
    carrier, carrier_geom, frame = carrier_model(movable, name)
    if not geometries:
        model = pin.appendModel(carrier, reduced, frame, placement)
        model.name = name
        return model, []
    merged = []
    model = carrier
    for g in geometries:
        model, m = pin.appendModel(carrier, reduced, carrier_geom.copy(), g, frame, placement)
        merged.append(m)
    model.name = name
    return model, merged
