"""One loader for the built-in legs and for users' URDFs: :func:`load_leg`."""

from __future__ import annotations

from functools import partial
from pathlib import Path

from swingleg_pin.errors import (
    InputFileError,
    InvalidParameterError,
    LegFileNotFoundError,
    ModelFileError,
    ResourceLimitError,
    UnknownModelError,
)
from swingleg_pin.leg import Leg
from swingleg_pin.limits import MAX_URDF_BYTES
from swingleg_pin.models import generator
from swingleg_pin.models.anthropometry import Subject, anthropometric_spec
from swingleg_pin.models.human import build_human_leg
from swingleg_pin.models.leg_layers import install_layers
from swingleg_pin.models.names import (
    BUILTIN_LEGS,
    GEOMETRY_KEYS,
    LEG_NAMES,
    ROLE_KEYS,
    check_option_names,
    check_options,
    split_leg_name,
)
from swingleg_pin.models.reduced_legs import (
    leg_links,
    load_reduced_file,
    load_robot,
    needs_reduction,
    optional_str,
)
from swingleg_pin.models.robots import ROBOT_LEGS
from swingleg_pin.models.sagittal import make_leg
from swingleg_pin.models.urdf_files import (
    build_model,
    check_inertia,
    human_geometry,
    package_dirs,
    urdf_directory,
    urdf_geometry,
)
from swingleg_pin.validation import flag, read_text_file, real


def load_leg(name_or_path: str | Path, **overrides: object) -> Leg:
    """Load a built-in leg, a subject's leg, a robot's leg or a user URDF as a :class:`Leg`.

    Three routes (docs/legs.md): a generated or built-in leg; ``"anthropometric"``,
    a subject's leg from a standard table; any URDF (example-robot-data's robots by
    name, or a file) reduced to one sagittal leg.

    Args:
        name_or_path: ``"fixed"`` (seed 000 Case A), ``"movable"`` (Case B),
            ``"inverted"`` (seed 001), ``"human"`` (example-robot-data's human,
            ``"human:left"`` its left leg), ``"anthropometric"``, a robot of
            :data:`~swingleg_pin.models.robots.ROBOT_LEGS` (``"solo12"``,
            ``"solo12:HR"``, ``"anymal"``, ``"go1"``, ``"a1"``, ``"talos"``), or a
            path to a URDF.
        **overrides:
            ``m1, m2, l1, l2`` (kg, m): regenerate a seed leg with other masses
            and lengths (``fixed``, ``movable``, ``inverted``).
            ``knee_stop``: ``False`` to leave out the self-impact layer, or a
            :class:`SelfImpactParameters`. ``k, c, r, r_force, switch``:
            its parameters (Table 1 defaults). ``stop_angle``: knee
            hyperextension ``theta2 - theta1`` (rad) at which the stop engages
            (default: the knee's URDF limit, i.e. a straight knee for our legs).
            ``limit_stops``: a stop at each other finite URDF limit of the revolute
            joints (``"<joint>:lower"``, ``"<joint>:upper"``), the knee stop's law and
            parameters; ``True``, ``False``, or ``{stop name: SelfImpactParameters}``
            (default True for reduced legs, else False).
            ``joint_damping``: viscous damping of the revolute joints (N m s/rad,
            scalar or one per joint; default the URDF's ``<dynamics damping>``).
            ``hip, knee, ankle, hip_x, hip_z``: joint names in a user URDF.
            ``side`` or ``leg`` (``"right"``/``"left"``), ``ankle_joint`` (keep the
            ankle), ``movable`` (add hip-origin joints): ``human``.
            ``height`` (m), ``mass`` (kg), ``sex`` (``"male"``/``"female"``),
            ``table`` (``"de_leva"``/``"winter"``), ``ankle_joint``, ``movable``:
            ``anthropometric``.
            ``leg`` (which leg), ``ankle_joint`` (keep an ankle, Talos), ``lock``
            (``"reference"``: the robot's SRDF posture, default; ``"zero"``; another
            posture name; or ``{joint: value}`` in rad or m, the others at zero),
            ``base`` (``"fixed"``, or ``"movable"`` for Case B's hip origin), or
            ``hip, knee`` (and ``ankle``) for a chain of one's own: robots.
            A URDF file is reduced when ``lock``, ``base`` or ``up`` is given or it
            has joints besides the named hip and knee (and ankle): ``lock``
            (default ``"zero"``; posture names from ``srdf=PATH`` or the SRDF found
            next to the file, docs/legs.md), ``base``,
            ``up`` (the file's up axis, default ``"z"``), ``forward`` (default ``"x"``).

    Raises:
        UnknownModelError, LegFileNotFoundError, ModelFileError, MissingJointError,
        InvalidParameterError.

    Example:
        >>> from swingleg_pin import load_leg
        >>> load_leg("human").joints.names
        ('right_hip_Z', 'right_knee_Z')
        >>> load_leg("fixed", k=40.0, stop_angle=0.02).stop.params.stiffness
        40.0
        >>> load_leg("solo12", leg="FL").joints.names
        ('FL_HFE', 'FL_KFE')
        >>> round(load_leg("anthropometric", height=1.75, mass=70.0).model.inertias[1].mass, 3)
        9.912
    """
    key, sub_leg = split_leg_name(str(name_or_path))
    options = dict(overrides)
    if sub_leg is not None:
        if "leg" in options or "side" in options:
            raise InvalidParameterError(
                f"load_leg({str(name_or_path)!r}) names its leg; do not also pass leg= or side="
            )
        options["leg"] = sub_leg
    check_option_names(key, options)
    check_options(options)
    if key in ROBOT_LEGS:
        leg, signs = load_robot(key, options)
        reduced = True
    elif key == "human":
        leg, signs = _load_human(options)
        reduced = False
    else:
        leg, signs, reduced = _load_urdf(key, options)
    check_inertia(leg)
    install_layers(leg, signs, options, default_limit_stops=reduced)
    friction = [
        f"{n} {leg.model.friction[i]:g} N m"
        for i, n in enumerate(leg.joints.names)
        if leg.model.friction[i] > 0.0
    ]
    if friction:
        leg.notes += (
            "URDF <dynamics friction> left out (Coulomb friction is not modelled): "
            + ", ".join(friction),
        )
    return leg


def _load_human(options: dict[str, object]) -> tuple[Leg, dict[int, float]]:
    """example-robot-data's human, one leg (``side``/``leg``, ``ankle_joint``, ``movable``)."""
    if "leg" in options and "side" in options:
        raise InvalidParameterError("load_leg('human'): pass side= or leg=, not both")
    side = str(options.get("leg", options.get("side", "right")))
    with_ankle = flag(options.get("ankle_joint", False), "load_leg option ankle_joint")
    movable = flag(options.get("movable", False), "load_leg option movable")
    model, _, urdf, kept = build_human_leg(side, with_ankle, movable)
    geometry = partial(human_geometry, side, with_ankle, movable)
    roles = {"hip": kept[0], "knee": kept[1], "ankle": kept[2] if with_ankle else None}
    return make_leg(model, "human", urdf, roles, geometry, ("hip", "knee"))


def _urdf_text(key: str, options: dict[str, object]) -> tuple[str, Path | None]:
    """The URDF of a generated leg or of a file: ``(xml, source file or None)``."""
    if key == "anthropometric":
        spec = anthropometric_spec(
            _subject(options),
            flag(options.get("ankle_joint", False), "load_leg option ankle_joint"),
            flag(options.get("movable", False), "load_leg option movable"),
        )
        return generator.urdf_string(spec), None
    if key in BUILTIN_LEGS:
        geo = {k: real(options[k], f"load_leg option {k}") for k in GEOMETRY_KEYS if k in options}
        if geo:
            return generator.urdf_string(generator.builtin_spec(key, **geo)), None
        source = urdf_directory() / f"{key}.urdf"
        return source.read_text(), source
    source = Path(key)
    if not source.exists():
        if source.suffix.lower() != ".urdf" and "/" not in key:
            raise UnknownModelError(f"unknown leg {key!r}: not one of {LEG_NAMES} and no such file")
        raise LegFileNotFoundError(f"URDF file not found: {source}")
    try:
        return read_text_file(source, "URDF file", MAX_URDF_BYTES), source
    except ResourceLimitError:
        raise
    except InputFileError as exc:
        raise ModelFileError(str(exc)) from None


def _load_urdf(key: str, options: dict[str, object]) -> tuple[Leg, dict[int, float], bool]:
    """A generated leg or a URDF file (reduced when it is more than a leg): ``(leg, signs,
    reduced)``."""
    xml, source = _urdf_text(key, options)
    generated = key in BUILTIN_LEGS or key == "anthropometric"
    name = key if generated else Path(key).stem
    required = ("ankle", "hip") if key == "inverted" else ("hip", "knee")
    end = "ankle" if key == "anthropometric" else None
    label = str(source) if source is not None else f"generated {key}"
    base_dir = source.parent if source is not None else None
    reduce = not generated and needs_reduction(xml, label, options)
    # a reduced leg keeps only the links below its hip: only their inertias matter
    kept_links = leg_links(xml, optional_str(options, "hip") or "") if reduce else None
    model = build_model(xml, label, base_dir, inertia_of=kept_links)
    model.name = name
    if reduce:
        assert source is not None
        leg, signs = load_reduced_file(model, source, xml, options)
        return leg, signs, True
    dirs = package_dirs(source) if source is not None else ()
    geometry = partial(urdf_geometry, model, xml, dirs)
    roles = {r: optional_str(options, r) for r in ROLE_KEYS}
    leg, signs = make_leg(model, name, source, roles, geometry, required, end)
    return leg, signs, False


def _subject(options: dict[str, object]) -> Subject:
    missing = [k for k in ("height", "mass") if k not in options]
    if missing:
        raise InvalidParameterError(
            f"the anthropometric leg needs the subject's {' and '.join(missing)} "
            "(load_leg options height= in m and mass= in kg; --height, --mass)"
        )
    return Subject(
        real(options["height"], "anthropometric leg option height (m)"),
        real(options["mass"], "anthropometric leg option mass (kg)"),
        str(options.get("sex", "male")),
        str(options.get("table", "de_leva")),
    )
