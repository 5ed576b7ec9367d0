"""The ``human`` leg: one sagittal leg of example-robot-data's ``human.urdf``.

The file models every segment Y-up (x forward, y up, z to the right-hand
side), with the body fixed to the world when loaded without a free flyer.
Loaded as is, gravity (0, 0, -9.81) points along the hip and knee axes (z)
and the gravity torque is identically zero. We therefore reduce the model to
one leg's sagittal hip and knee (and optionally ankle) with
``pinocchio.buildReducedModel`` and mount it under a frame rotated by +90 deg
about x, which maps a file vector (x, y, z) to the world vector (x, -z, y):
the file's up axis y becomes the world's z and its joint axes (+-z) become
the world's -+y. Gravity then acts in the leg's sagittal plane. The pelvis
and the rest of the body, locked, belong to the "upper body" and are dropped
from the swing leg.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from swingleg_pin.errors import InvalidParameterError, ModelFileError
from swingleg_pin.models.mounting import mount_leg

#: Rotation taking the file's Y-up segment frames to the world's Z-up frame.
MOUNT_ROTATION = pin.utils.rotate("x", np.pi / 2)


def human_urdf_path() -> tuple[Path, Path]:
    """``(urdf_path, package_dir)`` of example-robot-data's human model."""
    try:
        import example_robot_data as erd
    except ImportError as exc:  # pragma: no cover - a declared dependency
        raise ModelFileError(
            "the 'human' leg needs example-robot-data (pip install example-robot-data "
            f"example-robot-data-loaders): {exc}"
        ) from None
    robots = Path(erd.getModelPath("human_description/robots/human.urdf")).resolve()
    urdf = robots / "human_description" / "robots" / "human.urdf"
    if not urdf.exists():  # pragma: no cover - depends on the installed package
        raise ModelFileError(f"example-robot-data has no human model at {urdf}")
    return urdf, robots.parent.parent  # package://example-robot-data/... resolves here


def human_joint_names(side: str, with_ankle: bool) -> list[str]:
    """Names of the kept joints, root first."""
    if side not in ("right", "left"):
        raise InvalidParameterError(f"human leg side must be 'right' or 'left', got {side!r}")
    names = [f"{side}_hip_Z", f"{side}_knee_Z"]
    if with_ankle:
        names.append(f"{side}_ankle_Z")
    return names


def build_human_leg(
    side: str = "right", with_ankle: bool = False, movable: bool = False, geometry: bool = False
) -> tuple[pin.Model, list[pin.GeometryModel], Path, list[str]]:
    """Reduce, mount and return the human leg.

    Returns:
        ``(model, [visual, collision] or [], urdf_path, kept_joint_names)``.
    """
    urdf, package_dir = human_urdf_path()
    keep = human_joint_names(side, with_ankle)
    full = pin.buildModelFromUrdf(str(urdf))
    missing = [n for n in keep if not full.existJointName(n)]
    if missing:  # pragma: no cover - depends on the installed file
        raise ModelFileError(f"{urdf}: no joint named {missing[0]!r}")
    lock = [j for j in range(1, full.njoints) if full.names[j] not in keep]
    q_ref = pin.neutral(full)
    geoms: list[pin.GeometryModel] = []
    if geometry:
        for gtype in (pin.GeometryType.VISUAL, pin.GeometryType.COLLISION):
            geoms.append(
                pin.buildGeomFromUrdf(full, str(urdf), gtype, package_dirs=[str(package_dir)])
            )
        reduced, geoms = pin.buildReducedModel(full, geoms, lock, q_ref)
        geoms = list(geoms)
    else:
        reduced = pin.buildReducedModel(full, lock, q_ref)
    model, geoms = mount_leg(
        reduced, geoms, movable, pin.SE3(MOUNT_ROTATION, np.zeros(3)), f"human_{side}_leg"
    )
    return model, geoms, urdf, keep
