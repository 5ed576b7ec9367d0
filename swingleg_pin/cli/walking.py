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

from swingleg_pin.cli.options import number, out_dir


def add_walk_options(p: argparse.ArgumentParser) -> None:
    """The ``walk`` command's options."""
    p.add_argument("--model", choices=("simplest", "compass", "kneed"), default="compass",
                   help="simplest (Garcia 1998), compass (Goswami 1996), kneed")  # fmt: skip
    slope = p.add_mutually_exclusive_group(required=True)
    slope.add_argument("--slope-deg", type=number(), help="slope (deg, > 0 downhill)")
    slope.add_argument("--slope-rad", type=number(), help="slope (rad, > 0 downhill)")
    p.add_argument("--cycle", action="store_true", help="find the gaits (always done)")
    p.add_argument("--period", type=number(positive=True, integer=True), default=1,
                   help="period-k gaits (default 1)")  # fmt: skip
    p.add_argument("--continue-to-deg", type=number(), default=None,
                   help="continue the period-1 gait to this slope (deg)")  # fmt: skip
    p.add_argument("--points", type=number(positive=True, integer=True), default=21,
                   help="continuation slopes, linspace in deg (>= 2; default 21)")  # fmt: skip
    p.add_argument("--steps", type=number(positive=True, integer=True), default=None,
                   help="simulate this many steps from the period-one gait")  # fmt: skip
    p.add_argument("--perturb", type=number(), default=0.0,
                   help="stance rate change after heel strike (rad/s, + = faster)")  # fmt: skip
    p.add_argument("--largest-push", action="store_true",
                   help="find the largest push each way (a stance rate change after heel "
                   "strike, rad/s) that the gait survives for 20 steps")  # fmt: skip
    p.add_argument("--leg-length", type=number(positive=True), default=1.0, help="l (m)")
    p.add_argument("--hip-mass", type=number(positive=True), default=None,
                   help="hip mass (kg; default 10 compass, 1 simplest)")  # fmt: skip
    p.add_argument("--leg-mass", type=number(positive=True), default=5.0,
                   help="compass: leg mass m (kg)")  # fmt: skip
    p.add_argument("--a", type=number(positive=True), default=None,
                   help="compass: leg mass distance from the foot (m; default l/2)")  # fmt: skip
    p.add_argument("--mass-ratio", type=number(positive=True), default=1e-6,
                   help="simplest: foot mass / hip mass beta (default 1e-6)")  # fmt: skip
    p.add_argument("--gravity", type=number(positive=True), default=9.81, help="g (m/s^2)")
    kneed = p.add_argument_group("kneed walker (defaults: Hsu Chen 2007; --hip-mass 0.5 kg)")
    for flag, default, text in (
        ("--thigh-mass", 0.5, "thigh mass (kg)"),
        ("--thigh-length", 0.5, "thigh length (m)"),
        ("--thigh-com", 0.325, "thigh mass below the hip (m)"),
        ("--shank-mass", 0.05, "shank mass (kg)"),
        ("--shank-length", 0.5, "shank length (m)"),
        ("--shank-com", 0.125, "shank mass below the knee (m)"),
    ):
        kneed.add_argument(flag, type=number(positive=True), default=default, help=text)
    kneed.add_argument("--leg", default=None,
                       help="build the kneed walker from this project leg's thigh and shank "
                       "(a built-in name or a URDF; see docs/legs.md)")  # fmt: skip
    kneed.add_argument("--knee", choices=("lock", "stop"), default="lock",
                       help="lock (plastic, default) or stop (KneeStop spring-damper)")  # fmt: skip
    for flag, default, text in (
        ("--stop-stiffness", 1e3, "--knee stop: k (N m/rad)"),
        ("--stop-damping", 5.0, "--knee stop: c (N m s/rad)"),
        ("--stop-sharpness", 1e6, "--knee stop: r (1/rad)"),
    ):
        kneed.add_argument(flag, type=number(positive=True), default=default, help=text)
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
    p.add_argument("--replay-steps", type=number(positive=True, integer=True), default=6,
                   help="steps in DIR/walk_replay.html (default 6)")  # fmt: skip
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


def walk(args: argparse.Namespace) -> int:
    """Run ``swingleg walk`` (see the module docstring)."""
    import sys

    from swingleg_pin.errors import InvalidParameterError
    from swingleg_pin.results import RunDirectory
    from swingleg_pin.walking.kneed import KneedParameters
    from swingleg_pin.walking.models import DEFAULT_HIP_MASS_KG, WalkerParameters
    from swingleg_pin.walking.run import NoGaitError, WalkSetup, run_walk
    from swingleg_pin.writing import write_json

    slope = args.slope_rad if args.slope_rad is not None else math.radians(args.slope_deg)
    default_hip = DEFAULT_HIP_MASS_KG[args.model]
    hip = args.hip_mass if args.hip_mass is not None else default_hip
    a = args.a if args.a is not None else args.leg_length / 2
    params: WalkerParameters | KneedParameters
    if args.leg is not None and args.model != "kneed":
        raise InvalidParameterError("--leg builds a kneed walker: use it with --model kneed")
    if args.model == "kneed" and args.leg is not None:
        from swingleg_pin.models.loader import load_leg
        from swingleg_pin.walking.kneed import kneed_from_leg

        params = kneed_from_leg(load_leg(args.leg), hip, args.gravity, knee=args.knee,
                                stop_stiffness=args.stop_stiffness,
                                stop_damping=args.stop_damping,
                                stop_sharpness=args.stop_sharpness)  # fmt: skip
    elif args.model == "kneed":
        params = KneedParameters(hip, args.thigh_mass, args.thigh_length, args.thigh_com,
                                 args.shank_mass, args.shank_length, args.shank_com,
                                 args.gravity, knee=args.knee,
                                 stop_stiffness=args.stop_stiffness,
                                 stop_damping=args.stop_damping,
                                 stop_sharpness=args.stop_sharpness)  # fmt: skip
    else:
        params = WalkerParameters(kind=args.model, leg_length=args.leg_length, hip_mass=hip,
                                  leg_mass=args.leg_mass, a=a, mass_ratio=args.mass_ratio,
                                  gravity=args.gravity)  # fmt: skip
    setup = WalkSetup(params, slope, int(args.period), args.continue_to_deg, int(args.points),
                      None if args.steps is None else int(args.steps), args.perturb,
                      largest_push=args.largest_push)  # fmt: skip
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
            summary["figures"] = _draw(setup, summary, out, int(args.replay_steps))
        write_json(out / "summary.json", summary)
    c = summary["cycle"]
    print(
        f"{args.model} walker at {math.degrees(slope):.4g} deg: step period "
        f"{c['step_period_s']:.6g} s, half inter-leg angle {c['half_interleg_angle_rad']:.6g} rad, "
        f"speed {c['speed_m_s']:.4g} m/s, max |multiplier| {c['max_abs_multiplier']:.4g} "
        f"({'stable' if c['stable'] else 'unstable'}); {len(summary['cycles'])} gait(s) found"
    )
    if "stability_boundary" in summary and summary["stability_boundary"]:
        b = summary["stability_boundary"]
        print(f"stability boundary: {b['kind']} at {math.degrees(b['slope_rad']):.5g} deg")
    gsn = (summary.get("gait_sensitivity_norm") or {}).get("value")
    if gsn is not None:
        print(f"gait sensitivity norm {gsn:.4g} {summary['gait_sensitivity_norm']['units']} "
              f"(disturbance: {summary['gait_sensitivity_norm']['disturbance']})")  # fmt: skip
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
        _view(setup, summary, int(args.replay_steps), args.serve_s)
    return 0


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
