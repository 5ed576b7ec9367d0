"""Which joints form each leg of example-robot-data's robots, and where their files are.

``load_leg("solo12", leg="FL")`` (or ``"solo12:FL"``) reduces the robot to that leg's
sagittal hip and knee (:mod:`swingleg_pin.models.reduction`). Every entry is tested
(tests/test_legs.py): the joints exist, turn about parallel axes, and the reduced
leg's dynamics equal the full model's with the other joints locked.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from swingleg_pin.errors import InvalidParameterError, ModelFileError


@dataclass(frozen=True)
class RobotLegs:
    """The legs of one robot.

    Attributes:
        loader: example-robot-data's name of the robot.
        legs: leg name -> ``(hip, knee, ankle or None)`` joint names; the first is the default.
        posture: the SRDF reference posture that ``lock="reference"`` uses.
        up: the file's up axis (``"z"``, or ``"y"`` for a Y-up model).
    """

    loader: str
    legs: Mapping[str, tuple[str, str, str | None]]
    posture: str
    up: str = "z"

    @property
    def default_leg(self) -> str:
        """The leg loaded when none is named."""
        return next(iter(self.legs))


def _quadruped(names: tuple[str, ...], hip: str, knee: str) -> dict[str, tuple[str, str, None]]:
    return {n: (hip.format(n), knee.format(n), None) for n in names}


#: Robots of example-robot-data with sagittal legs (hip pitch and knee about one axis).
ROBOT_LEGS: dict[str, RobotLegs] = {
    "solo12": RobotLegs(
        "solo12", _quadruped(("FL", "FR", "HL", "HR"), "{}_HFE", "{}_KFE"), "standing"
    ),
    "anymal": RobotLegs(
        "anymal", _quadruped(("LF", "RF", "LH", "RH"), "{}_HFE", "{}_KFE"), "standing"
    ),
    "go1": RobotLegs(
        "go1",
        _quadruped(("FL", "FR", "RL", "RR"), "{}_thigh_joint", "{}_calf_joint"),
        "standing",
    ),
    "a1": RobotLegs(
        "a1",
        _quadruped(("FL", "FR", "RL", "RR"), "{}_thigh_joint", "{}_calf_joint"),
        "standing",
    ),
    "talos": RobotLegs(
        "talos",
        {
            side: (f"leg_{side}_3_joint", f"leg_{side}_4_joint", f"leg_{side}_5_joint")
            for side in ("left", "right")
        },
        "half_sitting",
    ),
}


@dataclass(frozen=True)
class RobotFiles:
    """A robot's URDF, its SRDF (or None) and the directory ``package://`` paths resolve in
    (``package://example-robot-data/robots/...``)."""

    urdf: Path
    srdf: Path | None
    package_dir: Path


def robot_files(name: str) -> RobotFiles:
    """Where example-robot-data keeps robot ``name``'s files."""
    try:
        import example_robot_data as erd
        from example_robot_data.robots_loader import ROBOTS
    except ImportError as exc:  # pragma: no cover - a declared dependency
        raise ModelFileError(
            f"robot legs need example-robot-data (pip install example-robot-data "
            f"example-robot-data-loaders): {exc}"
        ) from None
    entry = ROBOT_LEGS[name]
    loader = ROBOTS[entry.loader]
    sub = f"{loader.path}/{loader.urdf_subpath}/{loader.urdf_filename}"
    root = Path(erd.getModelPath(sub)).resolve()
    urdf = root / sub
    srdf = root / loader.path / "srdf" / loader.srdf_filename if loader.srdf_filename else None
    if not urdf.exists():  # pragma: no cover - depends on the installed package
        raise ModelFileError(f"example-robot-data has no {name} model at {urdf}")
    return RobotFiles(
        urdf, srdf if srdf is not None and srdf.exists() else None, root.parent.parent
    )


def robot_leg_joints(name: str, leg: str | None) -> tuple[str, tuple[str, str, str | None]]:
    """``(leg name, (hip, knee, ankle))`` of a robot's leg (its default leg if None)."""
    entry = ROBOT_LEGS[name]
    chosen = entry.default_leg if leg is None else leg
    if chosen not in entry.legs:
        raise InvalidParameterError(
            f"robot {name!r} has no leg {chosen!r}; its legs: {list(entry.legs)} "
            f"(load_leg({name!r}, leg=...) or --leg {name}:LEG)"
        )
    return chosen, entry.legs[chosen]
