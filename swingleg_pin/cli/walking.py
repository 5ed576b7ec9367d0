"""The ``walk`` command: passive walkers' gaits, stability and falls.

``swingleg walk --model simplest|compass|kneed (--slope-deg X | --slope-rad X) [--cycle
[--period K]] [--continue-to-deg X --points N] [--steps N [--perturb D]] [--basin [A,B]
[--grid N] [--range LO,HI,LO,HI] [--max-steps K]] [model options] --out DIR`` writes
``DIR/summary.json`` (docs/walking.md), with ``--basin`` also ``basin.npz`` and
``basin.parquet``. Exit codes: 0 done; 1 no gait
found at the slope (one line, no summary); 2 bad input (one line, nothing written).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any, cast

from swingleg_pin.cli.options import number, out_dir


def add_walk_options(p: argparse.ArgumentParser) -> None:
    """The ``walk`` command's options."""
    p.add_argument("--model", choices=("simplest", "compass", "kneed", "biped"),
                   default="compass",
                   help="simplest (Garcia 1998), compass (Goswami 1996), kneed, biped (the "
                   "kneed walker with the package's controllers at hip and knee)")  # fmt: skip
    slope = p.add_mutually_exclusive_group(required=True)
    slope.add_argument("--slope-deg", type=number(), help="slope (deg, > 0 downhill)")
    slope.add_argument("--slope-rad", type=number(), help="slope (rad, > 0 downhill)")
    p.add_argument("--cycle", action="store_true", help="find the gaits (always done)")
    p.add_argument("--period", type=number(positive=True, integer=True), default=1,
                   help="period-k gaits (default 1, at most 16)")  # fmt: skip
    p.add_argument("--continue-to-deg", type=number(), default=None,
                   help="continue the period-1 gait to this slope (deg)")  # fmt: skip
    p.add_argument("--points", type=number(positive=True, integer=True), default=None,
                   help="--continue-to-deg, --continue-gain: continuation points, linspace "
                   "(2 to 2001; default 21)")  # fmt: skip
    p.add_argument("--continue-gain", default=None, metavar="NAME",
                   help="powered walkers: continue the period-1 gait in this parameter (simplest: "
                   "push_off, hip_spring; biped: alpha, beta, natural_frequency, "
                   "damping_ratio, push_off, stride_s) to --gain-to")  # fmt: skip
    p.add_argument("--gain-to", type=number(), default=None,
                   help="--continue-gain: the parameter's last value")  # fmt: skip
    p.add_argument("--steps", type=number(positive=True, integer=True), default=None,
                   help="simulate this many steps from the period-one gait (at most 1e5)",
                   )  # fmt: skip
    p.add_argument("--perturb", type=number(), default=None,
                   help="--steps: stance rate change after heel strike (rad/s, + = faster)",
                   )  # fmt: skip
    p.add_argument("--largest-push", action="store_true",
                   help="find the largest push each way (a stance rate change after heel "
                   "strike, rad/s) that the gait survives for 20 steps")  # fmt: skip
    p.add_argument("--leg-length", type=number(positive=True), default=None,
                   help="simplest, compass: l (m; default 1)")  # fmt: skip
    p.add_argument("--hip-mass", type=number(positive=True), default=None,
                   help="hip mass (kg; default 10 compass, 1 simplest)")  # fmt: skip
    p.add_argument("--leg-mass", type=number(positive=True), default=None,
                   help="compass: leg mass m (kg; default 5)")  # fmt: skip
    p.add_argument("--a", type=number(positive=True), default=None,
                   help="compass: leg mass distance from the foot (m; default l/2)")  # fmt: skip
    p.add_argument("--mass-ratio", type=number(positive=True), default=None,
                   help="simplest: foot mass / hip mass beta (default 1e-6)")  # fmt: skip
    p.add_argument("--gravity", type=number(positive=True), default=9.81, help="g (m/s^2)")
    powered = p.add_argument_group("powered walkers (Kuo 2002; they walk on level ground)")
    powered.add_argument("--push-off", type=number(), default=None,
                         help="simplest, biped: impulse P along the trailing leg just before "
                         "heel strike (units of hip mass x sqrt(g l)), >= 0")  # fmt: skip
    powered.add_argument("--hip-spring", type=number(), default=None,
                         help="simplest: hip spring K (Kuo's units: the swing leg's equation "
                         "gains -K phi, time in sqrt(l/g)), >= 0")  # fmt: skip
    biped = p.add_argument_group(
        "actuated biped (docs/walking.md): the package's controllers on its hip and swing knee, "
        "tracking the brain's targets as functions of the stance angle: the passive gait of "
        "--reference-slope-deg, or a gait's swing (--reference)")
    biped.add_argument("--controller", choices=("computed-torque", "consensus", "passive"),
                       default=None, help="biped: the controller (default computed-torque)")
    for flag, default, text in (
        ("--natural-frequency", 20.0, "computed-torque: the PD gains' w (rad/s)"),
        ("--damping-ratio", 1.0, "computed-torque: the PD gains' zeta"),
        ("--alpha", 0.1, "consensus: velocity coupling alpha (s)"),
        ("--beta", 300.0, "consensus: the Laplacian's scale beta (1/s^2)"),
        ("--torque-limit", None, "biped: hip and knee torque limit (N m; default none)"),
        ("--reference-slope-deg", 2.3, "biped: the passive gait giving the targets (deg)"),
    ):
        biped.add_argument(flag, type=number(positive=True), default=None,
                           help=f"{text}; default {default}")  # fmt: skip
    biped.add_argument("--graph", default=None,
                       help="consensus: path (default), complete or a graph file")  # fmt: skip
    biped.add_argument("--reference", default=None, metavar="passive|normal|FILE",
                       help="biped: the brain's targets: the passive gait (default), the "
                            "package's normal gait or a gait file's mean cycle, its swing "
                            "over the step")  # fmt: skip
    biped.add_argument("--clock", choices=("phase", "time"), default=None,
                       help="biped: the targets as functions of the stance angle (default) or "
                            "of the time since heel strike")  # fmt: skip
    biped.add_argument("--stride-s", type=number(positive=True), default=None,
                       help="biped, a gait reference: the brain's stride (s; default 1.1): on "
                            "the time clock its swing lasts (1 - toe-off) of it")  # fmt: skip
    biped.add_argument("--toe-off-fraction", type=number(positive=True), default=None,
                       help="biped, a gait reference: where its swing starts in the cycle "
                            "(heel strike = 0; default 0.6)")  # fmt: skip
    biped.add_argument("--stance-knee", choices=("controller", "stop"), default=None,
                       help="biped: who holds the stance knee straight: a stance-knee "
                            "actuator (default; its torque reported) or the knee stop alone "
                            "(the step falls, stance_knee_buckled, where it cannot)")  # fmt: skip
    biped.add_argument("--compensate-impact", action="store_true", default=None,
                       help="biped: the controller's model includes the knee stop")  # fmt: skip
    kneed = p.add_argument_group("kneed walker (defaults: Hsu Chen 2007; --hip-mass 0.5 kg)")
    for flag, default, text in (
        ("--thigh-mass", 0.5, "thigh mass (kg)"),
        ("--thigh-length", 0.5, "thigh length (m)"),
        ("--thigh-com", 0.325, "thigh mass below the hip (m)"),
        ("--shank-mass", 0.05, "shank mass (kg)"),
        ("--shank-length", 0.5, "shank length (m)"),
        ("--shank-com", 0.125, "shank mass below the knee (m)"),
    ):
        kneed.add_argument(flag, type=number(positive=True), default=None,
                           help=f"{text}; default {default:g}")  # fmt: skip
    kneed.add_argument("--leg", default=None,
                       help="build the kneed walker from this project leg's thigh and shank "
                       "(a built-in name or a URDF; see docs/legs.md)")  # fmt: skip
    kneed.add_argument("--knee", choices=("lock", "stop"), default=None,
                       help="lock (plastic, default) or stop (KneeStop spring-damper)")  # fmt: skip
    for flag, default, text in (
        ("--stop-stiffness", 1e3, "--knee stop: k (N m/rad, at most 1e6)"),
        ("--stop-damping", 5.0, "--knee stop: c (N m s/rad, at most 1e4)"),
        ("--stop-sharpness", 1e6, "--knee stop: r (1/rad, at most 1e12)"),
    ):
        kneed.add_argument(flag, type=number(positive=True), default=None,
                           help=f"{text}; default {default:g}")  # fmt: skip
    basin = p.add_argument_group(
        "basin of attraction (docs/walking.md): a 2-D slice of the section around the gait, "
        "every cell stepped until it converges, falls or reaches --max-steps"
    )
    basin.add_argument("--basin", nargs="?", const="theta1,theta1_dot", default=None,
                       metavar="A,B",
                       help="the slice's two axes among theta1 (rad), theta1_dot, "
                       "theta2_dot (rad/s); the third at the gait's value (default "
                       "theta1,theta1_dot)")  # fmt: skip
    basin.add_argument("--grid", type=number(positive=True, integer=True), default=None,
                       help="--basin: cells a side (default 51, at most 2000)")  # fmt: skip
    basin.add_argument("--range", default=None, metavar="LO,HI,LO,HI",
                       help="--basin: the axes' ranges (rad, rad/s; default the gait's value "
                       "+- half of it, at least 0.05)")  # fmt: skip
    basin.add_argument("--max-steps", type=number(positive=True, integer=True), default=None,
                       help="--basin: steps at most per cell (default 30)")  # fmt: skip
    basin.add_argument("--basin-tolerance", type=number(positive=True), default=None,
                       help="--basin: converged within this of the gait (max norm, rad and "
                       "rad/s; default 1e-4)")  # fmt: skip
    basin.add_argument("--threads", type=number(positive=True, integer=True), default=None,
                       help="--basin: threads of Pinocchio's batched calls (default 2)",
                       )  # fmt: skip
    p.add_argument("--replay-steps", type=number(positive=True, integer=True), default=None,
                   help="steps in DIR/walk_replay.html (default 6, at most 1000)")  # fmt: skip
    p.add_argument("--no-figures", action="store_true", help="no figures, no HTML replay")
    p.add_argument("--view", action="store_true",
                   help="the walk in the live meshcat viewer (127.0.0.1 only)")  # fmt: skip
    p.add_argument("--serve-s", type=number(positive=True), default=None,
                   help="--view: serve this long (s; default replay + 2, >= 10)")  # fmt: skip

    p.add_argument("--out", type=out_dir, required=True, help="output directory")


def _section(summary: dict):
    """The period-one gait's section state ``z = (theta1, theta1', theta2')``."""
    import numpy as np

    c = summary["cycle"]["state_after_heel_strike"]
    values = dict(zip(c["names"], c["values"], strict=True))
    return np.array([values["theta1_rad"], values["theta1_dot_rad_s"], values["theta2_dot_rad_s"]])


def _basin(setup, summary: dict, spec, out: Path, args: argparse.Namespace) -> dict:
    """The basin slice around the period-one gait: ``basin.npz``, ``basin.parquet`` and,
    with figures, ``figures/walk_basin.png``; the summary's ``basin`` section."""
    import numpy as np

    from swingleg_pin.walking.basin import basin, save_basin
    from swingleg_pin.walking.cycles import models_for

    models = models_for(setup.parameters, setup.slope_rad)
    threads = 2 if args.threads is None else int(args.threads)
    result = basin(models, _section(summary), spec, threads=threads)
    files = save_basin(result, out)
    if not args.no_figures:
        from swingleg_pin.figures.walking import basin_figure

        with np.load(files[0]) as arrays:
            files += basin_figure(dict(arrays), out / "figures",
                                  f"{summary['model']} walker, {summary['slope_deg']:.3g} deg")
    doc = result.summary()
    doc["files"] = [str(Path(f).relative_to(out)) for f in files]
    return doc


def _draw(setup, summary: dict, out: Path, replay_steps: int) -> list[str]:
    """The figures and the HTML replay beside the summary; their paths relative to ``out``."""
    from swingleg_pin.figures.walking import walking_figures
    from swingleg_pin.visualization.replay import write_html
    from swingleg_pin.walking.cycles import models_for
    from swingleg_pin.walking.replay import replay_html, walk_trajectory

    models = models_for(setup.parameters, setup.slope_rad)
    z = _section(summary)
    one_step = walk_trajectory(models, z, 1)
    files = walking_figures(summary, one_step, out / "figures")
    if "actuation" in summary:  # an actuated walker: its torques and the brain's targets
        from swingleg_pin.figures.walking import actuation_figure
        from swingleg_pin.walking.biped import BipedWalker, actuation_samples

        biped = cast("BipedWalker", models)  # only an actuated walker reports actuation
        files += actuation_figure(actuation_samples(biped, z), out / "figures",
                                  f"biped, {summary['actuation']['controller']}, "
                                  f"{summary['slope_deg']:.3g} deg")  # fmt: skip
    title = f"{summary['model']} walker, {summary['slope_deg']:.3g} deg"
    html = write_html(replay_html(models, walk_trajectory(models, z, replay_steps), title),
                      out / "walk_replay.html")  # fmt: skip
    return [str(p.relative_to(out)) for p in [*files, html]]


def basin_spec(args: argparse.Namespace):
    """The ``--basin`` options as a :class:`~swingleg_pin.walking.basin.BasinSpec`, or None
    (refusing the basin's options without ``--basin``)."""
    from swingleg_pin.errors import InvalidParameterError
    from swingleg_pin.walking.basin import BasinSpec

    given = [f"--{name.replace('_', '-')}" for name in
             ("grid", "range", "max_steps", "basin_tolerance", "threads")
             if getattr(args, name) is not None]  # fmt: skip
    if args.basin is None:
        if given:
            raise InvalidParameterError(f"{given[0]} needs --basin")
        return None
    axes = tuple(a.strip() for a in args.basin.split(","))
    ranges = None
    if args.range is not None:
        parts = args.range.split(",")
        try:
            values = [float(v) for v in parts]
        except ValueError:
            values = []
        if len(values) != 4:
            raise InvalidParameterError(
                f"--range must be four numbers LO,HI,LO,HI (rad, rad/s), got {args.range!r}"
            )
        ranges = ((values[0], values[1]), (values[2], values[3]))
    fields = {"grid": args.grid, "max_steps": args.max_steps, "tolerance": args.basin_tolerance}
    return BasinSpec(axes=axes, ranges=ranges,
                     **{k: v for k, v in fields.items() if v is not None})  # fmt: skip


KNEED = ("kneed", "biped")
#: Options of one kind of walker: given for another, they are refused (not ignored).
MODEL_OPTIONS = {
    "leg_length": ("simplest", "compass"), "leg_mass": ("compass",), "a": ("compass",),
    "mass_ratio": ("simplest",), "push_off": ("simplest", "biped"), "hip_spring": ("simplest",),
    "thigh_mass": KNEED, "thigh_length": KNEED, "thigh_com": KNEED, "shank_mass": KNEED,
    "shank_length": KNEED, "shank_com": KNEED, "leg": KNEED, "knee": ("kneed",),
    "stop_stiffness": KNEED, "stop_damping": KNEED, "stop_sharpness": KNEED,
    "controller": ("biped",), "natural_frequency": ("biped",), "damping_ratio": ("biped",),
    "alpha": ("biped",), "beta": ("biped",), "graph": ("biped",), "torque_limit": ("biped",),
    "reference_slope_deg": ("biped",), "compensate_impact": ("biped",), "reference": ("biped",),
    "toe_off_fraction": ("biped",), "clock": ("biped",), "stride_s": ("biped",),
    "stance_knee": ("biped",),
}  # fmt: skip
#: Options that need another: option -> (the one it needs, its test on the arguments).
NEEDS = {
    "perturb": ("--steps", lambda a: a.steps is not None),
    "serve_s": ("--view", lambda a: a.view),
    "points": ("--continue-to-deg or --continue-gain",
               lambda a: a.continue_to_deg is not None or a.continue_gain is not None),
    "gain_to": ("--continue-gain", lambda a: a.continue_gain is not None),
    "continue_gain": ("--gain-to", lambda a: a.gain_to is not None),
    "stop_stiffness": ("--knee stop", lambda a: a.knee == "stop" or a.model == "biped"),
    "stop_damping": ("--knee stop", lambda a: a.knee == "stop" or a.model == "biped"),
    "stop_sharpness": ("--knee stop", lambda a: a.knee == "stop" or a.model == "biped"),
    "natural_frequency": ("--controller computed-torque",
                          lambda a: a.controller in (None, "computed-torque")),
    "damping_ratio": ("--controller computed-torque",
                      lambda a: a.controller in (None, "computed-torque")),
    "alpha": ("--controller consensus", lambda a: a.controller == "consensus"),
    "beta": ("--controller consensus", lambda a: a.controller == "consensus"),
    "graph": ("--controller consensus", lambda a: a.controller == "consensus"),
    "replay_steps": ("figures (not --no-figures) or --view", lambda a: not a.no_figures or a.view),
}  # fmt: skip


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def check_walk_args(args: argparse.Namespace) -> float:
    """Refuse what the walk command cannot do, before any work: one line naming the option
    and its bound, in the unit it was given; the slope (rad)."""
    from swingleg_pin.errors import InvalidParameterError
    from swingleg_pin.limits import (
        WALK_MAX_PERIOD,
        WALK_MAX_POINTS,
        WALK_MAX_REPLAY_STEPS,
        WALK_MAX_STEPS,
    )

    for name, kinds in MODEL_OPTIONS.items():
        if getattr(args, name) is not None and args.model not in kinds:
            raise InvalidParameterError(
                f"{_flag(name)} applies to --model {' or '.join(kinds)}, not {args.model}"
            )
    for name, (needed, given) in NEEDS.items():
        if getattr(args, name) is not None and not given(args):
            raise InvalidParameterError(f"{_flag(name)} needs {needed}")
    if args.slope_rad is not None:
        value, unit, bound = args.slope_rad, "rad", math.pi / 2
        slope = float(value)
    else:
        value, unit, bound = args.slope_deg, "deg", 90.0
        slope = math.radians(value)
    flag = f"--slope-{unit}"
    if not math.isfinite(value) or abs(value) >= bound:
        raise InvalidParameterError(
            f"{flag} must be in (-{bound:g}, {bound:g}) {unit}, got {value!r}"
        )
    for name in ("push_off", "hip_spring"):
        given = getattr(args, name)
        if given is not None and not (math.isfinite(given) and given >= 0.0):
            raise InvalidParameterError(f"{_flag(name)} must be >= 0 (Kuo's units), got {given!r}")
    pushing = args.push_off is not None and args.push_off > 0.0
    controlled = args.model == "biped" and args.controller != "passive"
    if value < 0.0 or value == 0.0 and not (pushing or controlled):
        raise InvalidParameterError(
            f"{flag} must be > 0 {unit} (downhill): a passive walker has no gait on level ground "
            f"or uphill (with --push-off P > 0 it may be 0), got {value!r}"
        )
    if args.continue_to_deg is not None:
        end = args.continue_to_deg
        if not (math.isfinite(end) and 0.0 < end < 90.0):
            raise InvalidParameterError(
                f"--continue-to-deg must be in (0, 90) deg (downhill), got {end!r}"
            )
        if abs(end - math.degrees(slope)) < 1e-9:
            raise InvalidParameterError(
                f"--continue-to-deg {end:g} is the starting slope ({math.degrees(slope):g} deg): "
                "nothing to continue over"
            )
    bounds = (("period", WALK_MAX_PERIOD), ("points", WALK_MAX_POINTS),
              ("replay_steps", WALK_MAX_REPLAY_STEPS), ("steps", WALK_MAX_STEPS))  # fmt: skip
    for name, top in bounds:
        value = getattr(args, name)
        if value is not None and value > top:
            raise InvalidParameterError(f"{_flag(name)} must be at most {top}, got {value:g}")
    return slope


def walk(args: argparse.Namespace) -> int:
    """Run ``swingleg walk`` (see the module docstring)."""
    import sys

    from swingleg_pin.errors import InvalidParameterError
    from swingleg_pin.results import RunDirectory
    from swingleg_pin.walking.kneed import KneedParameters
    from swingleg_pin.walking.models import DEFAULT_HIP_MASS_KG, WalkerParameters
    from swingleg_pin.walking.run import NoGaitError, WalkSetup, run_walk
    from swingleg_pin.writing import write_json

    slope = check_walk_args(args)
    default_hip = DEFAULT_HIP_MASS_KG[args.model]
    hip = args.hip_mass if args.hip_mass is not None else default_hip

    def given(**options: Any) -> dict[str, Any]:  # the options the user gave
        return {k: v for k, v in options.items() if v is not None}

    stop = given(knee=args.knee, stop_stiffness=args.stop_stiffness,
                 stop_damping=args.stop_damping, stop_sharpness=args.stop_sharpness)  # fmt: skip
    params: Any
    if args.model in KNEED and args.leg is not None:
        from swingleg_pin.errors import MissingJointError
        from swingleg_pin.models.loader import load_leg
        from swingleg_pin.walking.kneed import kneed_from_leg

        try:
            leg = load_leg(args.leg)
        except MissingJointError as exc:
            raise InvalidParameterError(
                f"--leg {args.leg}: a kneed walker needs a leg with a hip and a knee: "
                f"{str(exc).split(': ', 1)[-1].split('. Pass')[0]}"
            ) from None
        params = kneed_from_leg(leg, hip, args.gravity, **stop)
    elif args.model in KNEED:
        segments = given(thigh_mass=args.thigh_mass, thigh_length=args.thigh_length,
                         thigh_com=args.thigh_com, shank_mass=args.shank_mass,
                         shank_length=args.shank_length, shank_com=args.shank_com)  # fmt: skip
        fields: dict[str, Any] = {**segments, **stop}
        params = KneedParameters(hip_mass=hip, gravity=args.gravity, **fields)
    elif args.model == "simplest" and (args.push_off or args.hip_spring):
        from swingleg_pin.walking.powered import PoweredParameters

        params = PoweredParameters(
            push_off=args.push_off or 0.0, hip_spring=args.hip_spring or 0.0,
            leg_length=args.leg_length if args.leg_length is not None else 1.0, hip_mass=hip,
            mass_ratio=args.mass_ratio if args.mass_ratio is not None else 1e-6,
            gravity=args.gravity,
        )  # fmt: skip
    else:
        length = args.leg_length if args.leg_length is not None else 1.0
        params = WalkerParameters(
            kind=args.model, leg_length=length, hip_mass=hip,
            leg_mass=args.leg_mass if args.leg_mass is not None else 5.0,
            a=args.a if args.a is not None else length / 2,
            mass_ratio=args.mass_ratio if args.mass_ratio is not None else 1e-6,
            gravity=args.gravity,
        )  # fmt: skip
    if args.model == "biped":
        params = biped_parameters(params, args)
    points = int(args.points) if args.points is not None else WalkSetup.points
    setup = WalkSetup(params, slope, int(args.period), args.continue_to_deg, points,
                      None if args.steps is None else int(args.steps),
                      args.perturb if args.perturb is not None else 0.0,
                      largest_push=args.largest_push, continue_gain=args.continue_gain,
                      gain_to=args.gain_to)  # fmt: skip
    spec = basin_spec(args)
    try:
        summary = run_walk(setup)
    except NoGaitError as exc:
        print(f"swingleg: error: {exc}", file=sys.stderr)
        return 1
    out = Path(args.out)
    with RunDirectory(out, "walk"):
        if spec is not None:
            summary["basin"] = _basin(setup, summary, spec, out, args)
        if not args.no_figures:
            summary["figures"] = _draw(setup, summary, out, _replay_steps(args))
        write_json(out / "summary.json", summary)
    c = summary["cycle"]
    print(
        f"{args.model} walker at {math.degrees(slope):.4g} deg: step period "
        f"{c['step_period_s']:.6g} s, half inter-leg angle {c['half_interleg_angle_rad']:.6g} rad, "
        f"speed {c['speed_m_s']:.4g} m/s, max |multiplier| {c['max_abs_multiplier']:.4g} "
        f"({'stable' if c['stable'] else 'unstable'}); {len(summary['cycles'])} gait(s) found"
    )
    if "actuation" in summary:
        a = summary["actuation"]
        print(f"{a['controller']}: peak torque hip {a['torque_peak_N_m']['hip']:.4g}, knee "
              f"{a['torque_peak_N_m']['knee']:.4g} N m; cadence "
              f"{a['cadence_steps_per_min']:.4g} steps/min")  # fmt: skip
    if c["work_per_step_J"]:
        print(f"work per step {sum(c['work_per_step_J'].values()):.4g} J, cost of transport "
              f"{c['cost_of_transport']:.4g}")  # fmt: skip
    if "stability_boundary" in summary and summary["stability_boundary"]:
        b = summary["stability_boundary"]
        print(f"stability boundary: {b['kind']} at {math.degrees(b['slope_rad']):.5g} deg")
    gsn = (summary.get("gait_sensitivity_norm") or {}).get("value")
    if gsn is not None:
        print(f"gait sensitivity norm {gsn:.4g} {summary['gait_sensitivity_norm']['units']} "
              f"(disturbance: {summary['gait_sensitivity_norm']['disturbance']})")  # fmt: skip
    if "gain_continuation" in summary:
        g = summary["gain_continuation"]
        b = g["stability_boundary"]
        where = f"{b['kind']} at {g['parameter']} = {b['value']:.6g}" if b else "no boundary"
        if b and not b["bisected"]:
            lo, hi = b["bracket"]
            where = (f"stability changes between {g['parameter']} = {lo:.6g} and {hi:.6g}, not "
                     "located (the gait was lost inside: more --points)")  # fmt: skip
        print(f"continuation in {g['parameter']}: {len(g['points'])} points, {where}")
    if "largest_push_survived" in summary:
        lp = summary["largest_push_survived"]
        print(f"largest push survived ({lp['steps']} steps): faster {lp['faster_rad_s']:.4g}, "
              f"slower {lp['slower_rad_s']:.4g} rad/s")  # fmt: skip
    if "basin" in summary:
        b = summary["basin"]
        print(f"basin ({' x '.join(b['axes'])}, {b['grid']} x {b['grid']}): "
              f"{100 * b['area_fraction']:.2f} % converge within {b['max_steps']} steps "
              f"({b['wall_s']:.1f} s)")  # fmt: skip
    if "simulation" in summary:
        s = summary["simulation"]
        fall = s["fall"]
        detail = f" ({fall['kind']} at {fall['time_s']:.3g} s)" if fall else ""
        print(f"simulation: {s['steps_taken']} steps, {s['outcome']}{detail}")
    print(f"summary in {out / 'summary.json'}")
    if args.view:
        _view(setup, summary, _replay_steps(args), args.serve_s)
    return 0


def biped_parameters(legs: Any, args: argparse.Namespace) -> Any:
    """The biped of the legs ``legs`` (kneed parameters) and the biped options given."""
    from dataclasses import fields

    from swingleg_pin.walking.biped import BIPED_OPTIONS, BipedParameters
    from swingleg_pin.walking.kneed import KneedParameters

    own = {f.name: getattr(legs, f.name) for f in fields(KneedParameters)}
    own |= {"knee": "stop", "kind": "biped"}
    options = {name: getattr(args, name) for name in BIPED_OPTIONS}
    return BipedParameters(**own, **{k: v for k, v in options.items() if v is not None})


def _replay_steps(args: argparse.Namespace) -> int:
    return int(args.replay_steps) if args.replay_steps is not None else 6


def _view(setup, summary: dict, steps: int, serve_s: float | None) -> None:
    """Serve the walk in a live meshcat viewer on 127.0.0.1 until the time is up or Ctrl-C."""
    import time

    from swingleg_pin.visualization import LocalViewer
    from swingleg_pin.walking.cycles import models_for
    from swingleg_pin.walking.replay import draw_walk, walk_trajectory

    models = models_for(setup.parameters, setup.slope_rad)
    trajectory = walk_trajectory(models, _section(summary), steps)
    with LocalViewer() as live:
        span = draw_walk(live.viewer, models, trajectory)
        seconds = serve_s if serve_s is not None else max(span + 2.0, 10.0)
        print(f"meshcat viewer: {live.url}  (127.0.0.1 only); serving for {seconds:.0f} s",
              flush=True)  # fmt: skip
        deadline = time.monotonic() + seconds
        try:
            while live.running and time.monotonic() < deadline:
                time.sleep(min(0.2, max(0.0, deadline - time.monotonic())))
        except KeyboardInterrupt:  # Ctrl-C ends a viewing session normally
            pass
    print("viewer stopped")
