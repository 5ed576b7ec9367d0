"""Option types and option groups shared by the commands, and setups built from options.

Every default lives in one place, the setup dataclasses
(:class:`~swingleg_pin.experiments.tracking.TrackingSetup`,
:class:`~swingleg_pin.reference.GaitColumns`,
:class:`~swingleg_pin.simulation.IntegratorOptions`,
:class:`~swingleg_pin.experiments.consensus.ConsensusSetup`): the options that set
their fields have ``default=argparse.SUPPRESS`` and a setup is built from the
options given only (:func:`tracking_setup`, :func:`consensus_setup`); the help
texts quote the dataclasses' defaults. Every numeric option is checked when it
is parsed (:func:`number`).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, NoReturn

from swingleg_pin import limits
from swingleg_pin.experiments.consensus import ConsensusSetup
from swingleg_pin.experiments.legs import CHAIN_OPTIONS, SUBJECT_OPTIONS
from swingleg_pin.experiments.passive import PassiveSetup
from swingleg_pin.experiments.tracking import TrackingSetup
from swingleg_pin.reference.files import GaitColumns
from swingleg_pin.simulation.simulate import IntegratorOptions

SUPPRESS = argparse.SUPPRESS

#: Options that set a TrackingSetup field: option dest -> field.
TRACKING_FIELDS = (
    {
        "leg": "leg",
        "gait": "gait",
        "strides": "strides",
        "stride_s": "stride_s",
        "speed": "speed",
        "stop_deg": "stop_deg",
        "mismatch": "mismatch",
        "omega": "natural_frequency",
        "zeta": "damping_ratio",
        "torque_limit": "torque_limit",
        "r": "sharpness",
        "stop_k": "stop_stiffness",
        "stop_c": "stop_damping",
        "switch": "switch",
        "ankle": "ankle",
        "follow": "follow",
        "stride_starts": "stride_starts",
        "accept_poor_fit": "accept_poor_fit",
        "smoothing_hz": "smoothing_hz",
        "gait_format": "gait_format",
    }
    | SUBJECT_OPTIONS
    | CHAIN_OPTIONS
)
#: Options that set a PassiveSetup field.
PASSIVE_FIELDS = {
    name: name
    for name in ("leg", "theta0", "thetadot0", "duration", "stop_deg", "switch")
} | {"r": "sharpness", "stop_k": "stop_stiffness", "stop_c": "stop_damping"}  # fmt: skip
PASSIVE_FIELDS |= SUBJECT_OPTIONS | CHAIN_OPTIONS
#: Options that set an IntegratorOptions field.
INTEGRATOR_FIELDS = {
    "rtol": "rtol",
    "atol": "atol",
    "dt": "output_dt",
    "max_samples": "max_samples",
    "max_rhs": "max_rhs_evaluations",
}
#: Options that set a GaitColumns field.
COLUMN_FIELDS = {
    "hip_column": "hip_flexion",
    "knee_column": "knee",
    "time_column": "time",
    "hip_sign": "hip_sign",
    "knee_sign": "knee_sign",
    "pelvis_tilt_column": "pelvis_tilt",
    "pelvis_tilt_sign": "pelvis_tilt_sign",
    "pelvis_forward_column": "pelvis_forward",
    "pelvis_up_column": "pelvis_up",
    "ankle_column": "ankle",
    "ankle_sign": "ankle_sign",
}
#: Options that set a ConsensusSetup field.
CONSENSUS_FIELDS = {
    name: name
    for name in (
        "leg", "graph", "alpha", "beta", "scenario", "mode", "duration", "initial", "agents",
        "control_period", "torque_limit", "ankle", "stop_deg", "max_samples",
    )
} | {"max_rhs": "max_rhs_evaluations"} | SUBJECT_OPTIONS | CHAIN_OPTIONS  # fmt: skip


def default(cls: type, name: str) -> Any:
    """The default of field ``name`` of dataclass ``cls``."""
    field = {f.name: f for f in dataclasses.fields(cls)}[name]
    if field.default_factory is not dataclasses.MISSING:
        return field.default_factory()
    return field.default


# ------------------------------------------------------------------ types
def number(
    bounds: tuple[float, float] | None = None,
    *,
    positive: bool = False,
    integer: bool = False,
    nonzero: bool = False,
) -> Callable[[str], float]:
    """An argparse type: a finite number (within ``bounds``, > 0, or != 0), checked at parse."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
        if integer:
            if value != int(value):
                raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}")
            value = int(value)
        if positive and value <= 0:
            raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
        if nonzero and value == 0:
            raise argparse.ArgumentTypeError(f"must not be 0, got {text!r}")
        if bounds is not None and not bounds[0] <= value <= bounds[1]:
            raise argparse.ArgumentTypeError(
                f"must be in [{bounds[0]:g}, {bounds[1]:g}], got {text!r}"
            )
        return value

    parse.__name__ = "number"
    return parse


def times(text: str) -> tuple[float, ...]:
    """An argparse type: comma-separated increasing finite times (s)."""
    parse = number()
    try:
        values = tuple(parse(part) for part in text.split(","))
    except argparse.ArgumentTypeError as exc:
        raise argparse.ArgumentTypeError(f"times in s separated by commas: {exc}") from None
    if len(values) < 2 or any(b <= a for a, b in zip(values, values[1:], strict=False)):
        raise argparse.ArgumentTypeError(f"at least 2 increasing times (s), got {text!r}")
    return values


def out_dir(text: str) -> str:
    """An argparse type for ``--out``: a non-empty path."""
    if not text.strip():
        raise argparse.ArgumentTypeError("must name a directory, got an empty string")
    return text


def html_path(text: str) -> str:
    """An argparse type for ``--html``: a file path that can be written (checked at parse)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("must name a file, got an empty string")
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text} is a directory, not a file")
    parent = next((p for p in [path.parent, *path.parent.parents] if p.exists()), Path("."))
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f"cannot write {text}: {parent} is not writable")
    if path.exists() and not os.access(path, os.W_OK):
        raise argparse.ArgumentTypeError(f"cannot write {text}: the file is read-only")
    return text


def torque_limit(text: str) -> str | float:
    """An argparse type: ``urdf`` or a limit > 0 (N m, and N for prismatic joints)."""
    if text == "urdf":
        return text
    try:
        return number(positive=True)(text)
    except argparse.ArgumentTypeError as exc:
        raise argparse.ArgumentTypeError(f"not 'urdf' or a limit: {exc}") from None


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (no usage dump)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


# ------------------------------------------------------------ option groups
def add_subject_options(p: argparse.ArgumentParser) -> None:
    """The subject of ``--leg anthropometric`` (height, mass, sex and table), and the hip
    and knee joints of a ``--leg`` URDF file or robot (``--hip``, ``--knee``)."""
    from swingleg_pin.models.anthropometry import HEIGHT_RANGE_M, MASS_RANGE_KG, SEXES, TABLES

    g = p.add_argument_group("subject (--leg anthropometric)")
    g.add_argument(
        "--height",
        type=number(HEIGHT_RANGE_M),
        default=SUPPRESS,
        help="the subject's height (m)",
    )
    g.add_argument(
        "--mass", type=number(MASS_RANGE_KG), default=SUPPRESS, help="the subject's body mass (kg)"
    )
    g.add_argument("--sex", choices=SEXES, default=SUPPRESS, help="male (default) or female")
    g.add_argument(
        "--table",
        choices=TABLES,
        default=SUPPRESS,
        help="anthropometric table: de_leva (1996, default) or winter (2009)",
    )
    c = p.add_argument_group("leg joints (--leg URDF or robot)")
    c.add_argument(
        "--hip", metavar="JOINT", default=SUPPRESS, help="the hip joint (reduces a full model)"
    )
    c.add_argument("--knee", metavar="JOINT", default=SUPPRESS, help="the knee joint")


def leg_load_options(args: argparse.Namespace, leg: str) -> dict[str, Any]:
    """``load_leg`` options of leg ``leg`` from the subject options given (``info``, ``view``);
    refused for a leg that is not ``anthropometric``."""
    from swingleg_pin.experiments.legs import leg_shape_options

    return leg_shape_options(leg, subject_fields(args))


def subject_fields(args: argparse.Namespace) -> dict[str, Any]:
    """The setup fields of the subject and leg-joint options given."""
    table = SUBJECT_OPTIONS | CHAIN_OPTIONS
    return {field: getattr(args, opt) for opt, field in table.items() if hasattr(args, opt)}


def add_gait_file_options(p: argparse.ArgumentParser) -> None:
    """Columns, units and signs of a gait file (GaitColumns), and how to follow it."""
    col = dataclasses.fields(GaitColumns)
    d = {f.name: f.default for f in col}
    sign = number(nonzero=True)
    p.add_argument(
        "--hip-column", default=SUPPRESS, help=f"gait file: hip flexion column ({d['hip_flexion']})"
    )
    p.add_argument(
        "--knee-column", default=SUPPRESS, help=f"gait file: knee angle column ({d['knee']})"
    )
    p.add_argument(
        "--time-column",
        default=SUPPRESS,
        help="gait file: time column (default: time, time_s or %%)",
    )
    p.add_argument(
        "--hip-sign",
        type=sign,
        default=SUPPRESS,
        help=f"hip flexion = sign x column (default {d['hip_sign']:g})",
    )
    p.add_argument(
        "--knee-sign",
        type=sign,
        default=SUPPRESS,
        help=f"knee flexion = sign x column (default {d['knee_sign']:g}: OpenSim's knee_angle)",
    )
    p.add_argument(
        "--angle-unit", choices=("deg", "rad"), help="gait file angles (default: from the file)"
    )
    p.add_argument(
        "--pelvis-tilt-column",
        metavar="NAME",
        default=SUPPRESS,
        help="gait file: pelvis tilt column, added to the thigh angle (default: pelvis upright)",
    )
    p.add_argument(
        "--pelvis-tilt-sign",
        type=sign,
        default=SUPPRESS,
        help=f"posterior tilt = sign x column (default {d['pelvis_tilt_sign']:g}: OpenSim's)",
    )
    p.add_argument(
        "--pelvis-forward-column",
        metavar="NAME",
        default=SUPPRESS,
        help="gait file: pelvis forward position (m): case B's hip speed and oscillation",
    )
    p.add_argument(
        "--pelvis-up-column",
        metavar="NAME",
        default=SUPPRESS,
        help="gait file: pelvis height (m), its oscillation moves the hip in case B",
    )
    p.add_argument(
        "--ankle-column",
        metavar="NAME",
        default=SUPPRESS,
        help="gait file: ankle angle column for a leg with an ankle (with --ankle for human)",
    )
    p.add_argument(
        "--ankle-sign",
        type=sign,
        default=SUPPRESS,
        help=f"dorsiflexion = sign x column (default {d['ankle_sign']:g}: OpenSim's ankle_angle)",
    )
    p.add_argument(
        "--follow",
        choices=("cycle", "trial"),
        default=SUPPRESS,
        help="a gait file: its mean cycle over all strides (default), or the trial itself",
    )
    p.add_argument(
        "--stride-starts",
        type=times,
        metavar="T1,T2,...",
        default=SUPPRESS,
        help="a gait file: stride start times (s), instead of detecting the strides",
    )
    p.add_argument(
        "--accept-poor-fit",
        action="store_true",
        default=SUPPRESS,
        help=f"run even if the reference misses the file by > {limits.RESIDUAL_REFUSE_DEG:g} deg",
    )
    p.add_argument(
        "--smoothing-hz",
        type=number(positive=True),
        default=SUPPRESS,
        help="--follow trial: smoothing spline cutoff "
        f"(default {default(TrackingSetup, 'smoothing_hz'):g} Hz)",
    )
    p.add_argument(
        "--format",
        dest="gait_format",
        choices=("csv", "mot", "sto"),
        default=SUPPRESS,
        help="read a gait file of another extension (.txt, .dat, ...) as this format",
    )


def add_tracking_options(p: argparse.ArgumentParser, out_default: str) -> None:
    """Every option of a tracking run (``track`` and ``demo``)."""

    def d(name: str) -> Any:
        return default(TrackingSetup, name)

    p.add_argument(
        "--leg",
        metavar="NAME|URDF",
        default=SUPPRESS,
        help="leg (default: fixed for A, movable for B)",
    )
    p.add_argument(
        "--gait",
        metavar="normal|FILE",
        default=SUPPRESS,
        help=f"gait: normal, .mot/.sto/.csv, .json (default {d('gait')})",
    )
    add_gait_file_options(p)
    p.add_argument(
        "--ankle",
        action="store_true",
        default=SUPPRESS,
        help="human, anthropometric or Talos leg: keep its ankle joint",
    )
    add_subject_options(p)
    p.add_argument(
        "--strides",
        type=number(positive=True),
        default=SUPPRESS,
        help="strides to simulate (default 1; not with --follow trial)",
    )
    p.add_argument(
        "--stride-s",
        type=number(limits.STRIDE_RANGE_S),
        default=SUPPRESS,
        help="stride duration in s (default: the gait's, else 1.1); refits a gait file",
    )
    p.add_argument(
        "--speed",
        type=number(limits.SPEED_RANGE),
        default=SUPPRESS,
        help="hip-origin speed, case B (m/s; default: the slope of --pelvis-forward-column, "
        "else 1.3)",
    )
    p.add_argument(
        "--stop-deg",
        type=number(limits.STOP_FLEXION_RANGE_DEG),
        default=SUPPRESS,
        help=f"knee flexion (deg) at which the stop engages (default {d('stop_deg'):g})",
    )
    p.add_argument(
        "--leg-stop", action="store_true", help="keep the leg's own stop angle (straight knee)"
    )
    p.add_argument(
        "--no-impact-compensation",
        action="store_true",
        help="leave the knee stop out of the controller's model",
    )
    p.add_argument(
        "--mismatch",
        type=number((-0.89, 9.99)),
        default=SUPPRESS,
        help="controller model masses and lengths off by this fraction (e.g. 0.1)",
    )
    p.add_argument(
        "--omega",
        type=number(limits.NATURAL_FREQUENCY_RANGE),
        default=SUPPRESS,
        help=f"error dynamics natural frequency, rad/s (default {d('natural_frequency'):g})",
    )
    p.add_argument(
        "--zeta",
        type=number(limits.DAMPING_RATIO_RANGE),
        default=SUPPRESS,
        help=f"error dynamics damping ratio (default {d('damping_ratio'):g})",
    )
    p.add_argument(
        "--torque-limit",
        type=torque_limit,
        default=SUPPRESS,
        help="'urdf' or a limit in N m (and N)",
    )
    add_stop_and_integrator_options(p, TrackingSetup)
    add_run_output_options(p, out_default)
    p.add_argument("--svg", action="store_true", help="also write SVG figures")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def add_run_output_options(p: argparse.ArgumentParser, out_default: str) -> None:
    """Where a run goes (``--out``, ``--no-figures``) and its replay (``--play``, ``--html``)."""
    p.add_argument(
        "--out", type=out_dir, default=out_default, metavar="DIR", help="output directory"
    )
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.add_argument("--play", action="store_true", help="replay the run in the meshcat viewer")
    p.add_argument(
        "--html", type=html_path, metavar="FILE", help="also write the replay as offline HTML"
    )
    add_view_options(p, "--replay-speed")


def add_limit_options(p: argparse.ArgumentParser) -> None:
    """``--max-samples`` and ``--max-rhs`` (IntegratorOptions)."""
    p.add_argument(
        "--max-samples",
        type=number(positive=True, integer=True),
        default=SUPPRESS,
        help=f"refuse runs with more output samples (default {limits.MAX_SAMPLES})",
    )
    p.add_argument(
        "--max-rhs",
        type=number(positive=True, integer=True),
        default=SUPPRESS,
        help=(
            "end a run after this many right-hand sides (default "
            f"{limits.RHS_BUDGET_BASE} + {limits.RHS_BUDGET_PER_S} per simulated second)"
        ),
    )


def add_view_options(p: argparse.ArgumentParser, speed_flag: str = "--speed") -> None:
    """Replay and serving options."""
    p.add_argument(
        speed_flag,
        dest="replay_speed",
        type=number(limits.REPLAY_SPEED_RANGE),
        default=1.0,
        help="replay speed (1 = real time)",
    )
    p.add_argument(
        "--fps", type=number(limits.FPS_RANGE), default=30.0, help="animation frames per second"
    )
    p.add_argument(
        "--max-frames",
        type=number(positive=True, integer=True),
        default=limits.MAX_FRAMES,
        help=f"refuse replays with more frames (default {limits.MAX_FRAMES})",
    )
    p.add_argument(
        "--port",
        type=number((1, 65535), integer=True),
        help="HTTP port of the viewer (default: first free >= 7000)",
    )
    p.add_argument("--keep-serving", action="store_true", help="serve until Ctrl-C")
    p.add_argument(
        "--serve-s",
        type=number(limits.SERVE_RANGE_S),
        help="seconds to serve (default: the replay + 2 s)",
    )


def add_consensus_options(p: argparse.ArgumentParser) -> None:
    """Every option of a consensus run."""

    def d(name: str) -> Any:
        return default(ConsensusSetup, name)

    p.add_argument("--leg", metavar="NAME|URDF", default=SUPPRESS, help=f"(default {d('leg')})")
    p.add_argument(
        "--graph", metavar="path|complete|FILE", default=SUPPRESS, help=f"(default {d('graph')})"
    )
    p.add_argument(
        "--alpha",
        type=number(limits.CONSENSUS_ALPHA_RANGE),
        default=SUPPRESS,
        help=f"velocity coupling ({d('alpha'):g})",
    )
    p.add_argument(
        "--beta",
        type=number(limits.CONSENSUS_BETA_RANGE),
        default=SUPPRESS,
        help=f"Laplacian scale ({d('beta'):g})",
    )
    p.add_argument("--scenario", choices=("step", "sine", "gait"), default=SUPPRESS)
    p.add_argument("--mode", choices=("linear", "relinearize", "exact"), default=SUPPRESS)
    p.add_argument(
        "--duration",
        type=number(positive=True),
        default=SUPPRESS,
        help="s (default 5, or one stride for gait)",
    )
    p.add_argument(
        "--initial",
        choices=("rest", "offset"),
        default=SUPPRESS,
        help="start at the default point, or seed 001's initial condition 1",
    )
    p.add_argument("--agents", choices=("absolute", "joint"), default=SUPPRESS)
    p.add_argument(
        "--control-period",
        type=number(limits.CONTROL_PERIOD_RANGE_S),
        default=SUPPRESS,
        help=f"s (default {d('control_period'):g})",
    )
    p.add_argument(
        "--torque-limit", type=number(positive=True), default=SUPPRESS, help="symmetric limit, N m"
    )
    p.add_argument(
        "--ankle",
        action="store_true",
        default=SUPPRESS,
        help="human, anthropometric or Talos leg: keep the ankle (3 agents)",
    )
    p.add_argument(
        "--stop-deg",
        type=number(limits.STOP_FLEXION_RANGE_DEG),
        default=SUPPRESS,
        help=f"knee stop flexion, gait (deg; default {d('stop_deg'):g})",
    )
    add_subject_options(p)
    add_limit_options(p)
    add_run_output_options(p, "runs/consensus")


# ------------------------------------------------------------------ setups
def _given(args: argparse.Namespace, table: dict[str, str]) -> dict[str, Any]:
    return {field: getattr(args, dest) for dest, field in table.items() if hasattr(args, dest)}


def tracking_setup(args: argparse.Namespace, case: str) -> TrackingSetup:
    """The :class:`TrackingSetup` of the options given (every other field its default)."""
    fields = _given(args, TRACKING_FIELDS)
    columns = _given(args, COLUMN_FIELDS)
    if getattr(args, "angle_unit", None):
        columns["degrees"] = args.angle_unit == "deg"
    if columns:
        fields["gait_columns"] = GaitColumns(**columns)
    integrator = _given(args, INTEGRATOR_FIELDS)
    if integrator:
        fields["integrator"] = IntegratorOptions(**integrator)
    if getattr(args, "leg_stop", False):
        fields["stop_deg"] = None
    if getattr(args, "no_impact_compensation", False):
        fields["impact_compensation"] = False
    return TrackingSetup(case=case, **fields)  # type: ignore[arg-type]


def consensus_setup(args: argparse.Namespace) -> ConsensusSetup:
    """The :class:`ConsensusSetup` of the options given (every other field its default)."""
    return ConsensusSetup(**_given(args, CONSENSUS_FIELDS))


def angles(text: str) -> tuple[float, ...]:
    """An argparse type: comma-separated finite numbers (angles in rad, or rates in rad/s)."""
    parse = number()
    try:
        return tuple(parse(part) for part in text.split(","))
    except argparse.ArgumentTypeError as exc:
        raise argparse.ArgumentTypeError(f"numbers separated by commas: {exc}") from None


def add_passive_options(p: argparse.ArgumentParser) -> None:
    """Every option of a passive swing (``swing``)."""

    def d(name: str) -> Any:
        return default(PassiveSetup, name)

    p.add_argument(
        "--leg", metavar="NAME|URDF", default=SUPPRESS, help=f"a fixed-hip leg (default {d('leg')})"
    )
    p.add_argument(
        "--theta0",
        type=angles,
        metavar="A,B",
        default=SUPPRESS,
        help="initial absolute angles, rad, from the downward vertical (seed 000's theta; "
        f"default {','.join(f'{x:g}' for x in d('theta0'))})",
    )
    p.add_argument(
        "--thetadot0",
        type=angles,
        metavar="A,B",
        default=SUPPRESS,
        help="initial absolute angular rates, rad/s (default 0)",
    )
    p.add_argument(
        "--duration",
        type=number(positive=True),
        default=SUPPRESS,
        help=f"simulated time, s (default {d('duration'):g})",
    )
    p.add_argument(
        "--stop-deg",
        type=number(limits.STOP_FLEXION_RANGE_DEG),
        default=SUPPRESS,
        help="knee flexion (deg) at which the stop engages (default: the leg's, a straight knee)",
    )
    add_subject_options(p)
    add_stop_and_integrator_options(p, PassiveSetup)
    add_run_output_options(p, "runs/swing")
    p.add_argument("--svg", action="store_true", help="also write SVG figures")


def passive_setup(args: argparse.Namespace) -> PassiveSetup:
    """The :class:`PassiveSetup` of the options given (every other field its default)."""
    fields = _given(args, PASSIVE_FIELDS)
    integrator = _given(args, INTEGRATOR_FIELDS)
    if integrator:
        fields["integrator"] = IntegratorOptions(**integrator)
    return PassiveSetup(**fields)


def add_stop_and_integrator_options(p: argparse.ArgumentParser, setup: type) -> None:
    """The knee stop's r, k, c and switch, the integrator's tolerances and output spacing, and
    the limits (the defaults quoted from the dataclass ``setup``)."""

    def d(name: str) -> Any:
        return default(setup, name)

    integ = d("integrator")
    p.add_argument(
        "--r",
        type=number(limits.SHARPNESS_RANGE),
        default=SUPPRESS,
        help=f"stop sharpness r, 1/rad (default {d('sharpness'):g})",
    )
    p.add_argument(
        "--stop-k",
        type=number(limits.STOP_STIFFNESS_RANGE),
        default=SUPPRESS,
        help=f"stop stiffness k, N m/rad (default {d('stop_stiffness'):g}, Table 1)",
    )
    p.add_argument(
        "--stop-c",
        type=number(limits.STOP_DAMPING_RANGE),
        default=SUPPRESS,
        help=f"stop damping c, N m s/rad (default {d('stop_damping'):g}, Table 1)",
    )
    p.add_argument("--switch", choices=("smooth", "exact"), default=SUPPRESS)
    p.add_argument(
        "--rtol",
        type=number(limits.RTOL_RANGE),
        default=SUPPRESS,
        help=f"integrator rtol (default {integ.rtol:g})",
    )
    p.add_argument(
        "--atol",
        type=number(limits.ATOL_RANGE),
        default=SUPPRESS,
        help=f"integrator atol (default {integ.atol:g})",
    )
    p.add_argument(
        "--dt",
        type=number(positive=True),
        default=SUPPRESS,
        help=f"output sample spacing, s (default {integ.output_dt:g})",
    )
    add_limit_options(p)
