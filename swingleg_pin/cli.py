"""Command line: ``swingleg info | track | demo | study | consensus | seed001 | view | figures``.

Bad input gives a one-line error on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn

import numpy as np

from swingleg_pin import limits
from swingleg_pin.errors import (
    GaitFitWarning,
    InvalidParameterError,
    SimulationError,
    SwingLegError,
)
from swingleg_pin.models.loader import BUILTIN_LEGS, load_leg


def _number(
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


def _times(text: str) -> tuple[float, ...]:
    """An argparse type: comma-separated increasing finite times (s)."""
    parse = _number()
    try:
        times = tuple(parse(part) for part in text.split(","))
    except argparse.ArgumentTypeError as exc:
        raise argparse.ArgumentTypeError(f"times in s separated by commas: {exc}") from None
    if len(times) < 2 or any(b <= a for a, b in zip(times, times[1:], strict=False)):
        raise argparse.ArgumentTypeError(f"at least 2 increasing times (s), got {text!r}")
    return times


def _out_dir(text: str) -> str:
    """An argparse type for ``--out``: a non-empty path."""
    if not text.strip():
        raise argparse.ArgumentTypeError("must name a directory, got an empty string")
    return text


def _html_path(text: str) -> str:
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


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (no usage dump)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def _info(args: argparse.Namespace) -> int:
    legs = args.leg or list(BUILTIN_LEGS)
    for name in legs:
        leg = load_leg(name)
        print(leg.summary())
        stop = leg.stop
        if stop is not None:
            p = stop.params
            print(
                f"  knee stop: k = {p.stiffness} N m/rad, c = {p.damping} N m s/rad, "
                f"r = {p.sharpness:g} 1/rad, {p.switch} switch, engages at knee "
                f"q = {np.rad2deg(stop.stop_position):.2f} deg"
            )
        print()
    return 0


class _Progress:
    """A one-line progress bar on stderr, shown only once a run has taken 2 s."""

    def __init__(self, label: str, enabled: bool = True) -> None:
        self.label = label
        self.enabled = enabled and sys.stderr.isatty()
        self.start = time.perf_counter()
        self.shown = False
        self.last = 0.0

    def __call__(self, t: float, duration: float) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self.start < 2.0 or now - self.last < 0.2:
            return
        self.last = now
        frac = min(1.0, t / duration)
        bar = "#" * int(30 * frac)
        sys.stderr.write(f"\r{self.label} [{bar:<30}] {100 * frac:5.1f}%  t = {t:.3f} s")
        sys.stderr.flush()
        self.shown = True

    def close(self) -> None:
        if self.shown:
            sys.stderr.write("\n")


def _setup_from_args(args: argparse.Namespace, case: str):  # noqa: ANN202
    from swingleg_pin.reference.files import GaitColumns
    from swingleg_pin.simulation.simulate import IntegratorOptions
    from swingleg_pin.tracking import TrackingSetup

    columns = GaitColumns(
        hip_flexion=args.hip_column,
        knee=args.knee_column,
        time=args.time_column,
        hip_sign=args.hip_sign,
        knee_sign=args.knee_sign,
        degrees=args.angle_unit == "deg" if args.angle_unit else None,
        pelvis_tilt=args.pelvis_tilt_column,
        pelvis_tilt_sign=args.pelvis_tilt_sign,
        pelvis_forward=args.pelvis_forward_column,
        pelvis_up=args.pelvis_up_column,
        ankle=args.ankle_column,
        ankle_sign=args.ankle_sign,
    )
    return TrackingSetup(
        case=case,  # type: ignore[arg-type]
        leg=args.leg,
        gait=args.gait,
        strides=args.strides,
        stride_s=args.stride_s,
        speed=args.speed,
        stop_deg=None if args.leg_stop else args.stop_deg,
        impact_compensation=not args.no_impact_compensation,
        mismatch=args.mismatch,
        natural_frequency=args.omega,
        damping_ratio=args.zeta,
        torque_limit=args.torque_limit,
        sharpness=args.r,
        switch=args.switch,
        integrator=IntegratorOptions(
            rtol=args.rtol,
            atol=args.atol,
            output_dt=args.dt,
            max_samples=args.max_samples,
            max_rhs_evaluations=args.max_rhs,
        ),
        gait_columns=columns,
        ankle=args.ankle,
        follow=args.follow,
        stride_starts=args.stride_starts,
        accept_poor_fit=args.accept_poor_fit,
        smoothing_hz=args.smoothing_hz,
        gait_format=args.gait_format,
    )


def _run_cases(args: argparse.Namespace, cases: list[str], command: str) -> int:
    from swingleg_pin.plots import tracking_figures
    from swingleg_pin.results import RunDirectory
    from swingleg_pin.tracking import metrics_table, reference_line, run_tracking, save_run

    setups = [_setup_from_args(args, case) for case in cases]  # every option checked first
    _check_replay(args)
    out_root = Path(args.out)
    summaries, written = [], []
    with RunDirectory(out_root, command):
        for case, setup in zip(cases, setups, strict=True):
            bar = _Progress(f"case {case}", enabled=not args.quiet)
            try:
                with warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always", GaitFitWarning)
                    run = run_tracking(setup, progress=bar)
            finally:
                bar.close()
            for w in caught:
                if issubclass(w.category, GaitFitWarning):
                    print(f"swingleg: warning: {w.message}", file=sys.stderr)
            out = out_root / f"case_{case}" if len(cases) > 1 else out_root
            figures = []
            if not args.no_figures:
                formats = ("png", "svg") if args.svg else ("png",)
                figures = tracking_figures(run.plant, run.result, out / "figures", case, formats)
            paths = save_run(run, out)  # the summary last: a run with one is complete
            summaries.append(run.summary)
            written.append((case, paths, figures, out, run.summary))
    print(metrics_table(summaries))
    print()
    for case, paths, figures, out, summary in written:
        print(f"case {case}: {reference_line(summary)}")
        solver = summary["solver"]
        print(
            f"case {case}: {solver['rhs_evaluations']} right-hand sides, "
            f"{1e3 * solver['wall_time_s']:.1f} ms integrating "
            f"({solver['real_time_factor']:.0f}x real time); results in {paths['result']}, "
            f"summary in {paths['summary']}"
            + (f", {len(figures)} figures in {out / 'figures'}" if figures else "")
        )
    return 0


def _check_replay(args: argparse.Namespace) -> None:
    """Refuse replay options that cannot work before a run starts (the frames are checked
    against the run's own length once it is known)."""
    if getattr(args, "play", False) or getattr(args, "html", None):
        from swingleg_pin.visualization.scene import frame_count

        frame_count(0.0, args.fps, args.replay_speed, args.max_frames)
    if getattr(args, "html", None):
        _probe_writable(Path(args.html), "--html")


def _probe_writable(path: Path, option: str) -> None:
    """Refuse ``path`` now, not after a run, if a file cannot be written there."""
    import tempfile

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path.parent, prefix=".swingleg-probe-"):
            pass
    except OSError as exc:
        raise InvalidParameterError(
            f"{option} {path}: cannot write there ({exc.strerror or exc})"
        ) from None


def _track(args: argparse.Namespace) -> int:
    code = _run_cases(args, [args.case], "track")
    if args.play or args.html:
        _play(Path(args.out) / "result.npz", args)
    return code


def _demo(args: argparse.Namespace) -> int:
    print("swingleg-pin demo: seed 000's swing leg tracking normal gait by computed torque,")
    print(
        f"knee stop at {args.stop_deg:g} deg of flexion (k = 42 N m/rad, c = 2.4 N m s/rad, "
        f"r = {args.r:g} 1/rad), {args.strides or 1:g} stride(s)\n"
    )
    return _run_cases(args, ["A", "B"], "demo")


def _study(args: argparse.Namespace) -> int:
    from swingleg_pin.results import RunDirectory
    from swingleg_pin.studies import run_all

    with RunDirectory(args.out, "study"):
        doc = run_all(args.out)
    print("\n\n".join(doc["_tables"]))  # type: ignore[arg-type]
    print(f"\nstudies.json, studies.txt and comparison figures in {args.out}")
    return 0


def _consensus(args: argparse.Namespace) -> int:
    from swingleg_pin.consensus_runs import ConsensusSetup, consensus_table, run_consensus
    from swingleg_pin.plots_consensus import consensus_figures
    from swingleg_pin.results import RunDirectory

    setup = ConsensusSetup(
        leg=args.leg,
        graph=args.graph,
        alpha=args.alpha,
        beta=args.beta,
        scenario=args.scenario,
        mode=args.mode,
        duration=args.duration,
        initial=args.initial,
        agents=args.agents,
        control_period=args.control_period,
        torque_limit=args.torque_limit,
        ankle=args.ankle,
        stop_deg=args.stop_deg,
        max_samples=args.max_samples,
        max_rhs_evaluations=args.max_rhs,
    )
    _check_replay(args)
    with RunDirectory(args.out, "consensus"):
        run = run_consensus(setup)
        figures = [] if args.no_figures else consensus_figures(run, Path(args.out) / "figures")
        paths = run.save(args.out)  # the summary last
    print(consensus_table([run.summary]))
    solver = run.summary["solver"]
    extra = ""
    if "real_time_factor" in solver:  # type: ignore[operator]
        extra = (
            f"; {solver['gain_updates']} gain updates, "  # type: ignore[index]
            f"{solver['real_time_factor']:.1f}x real time"  # type: ignore[index]
        )
    print(
        f"\nresults in {paths['result']}, summary in {paths['summary']}"
        + (f", {len(figures)} figures in {Path(args.out) / 'figures'}" if figures else "")
        + extra
    )
    if args.play or args.html:
        _play(paths["result"], args)
    return 0


def _seed001(args: argparse.Namespace) -> int:
    from swingleg_pin.consensus_runs import consensus_table, reproduce_seed001
    from swingleg_pin.results import RunDirectory

    with RunDirectory(args.out, "seed001"):
        doc = reproduce_seed001(args.out)
    for key in ("linear_step", "nonlinear_step", "exact_vs_relinearize", "graphs", "three_joints"):
        print(f"{key}:")
        print(consensus_table(doc[key]))  # type: ignore[arg-type]
        print()
    for key in ("gait_comparison_case_A", "gait_comparison_case_B"):
        print(f"{key} (max error per agent, rad; peak torque):")
        for name, row in doc[key].items():  # type: ignore[union-attr]
            if name == "figure":
                continue
            if "diverged" in row:
                print(f"  {name:<24} diverged: {row['diverged']}")
            else:
                err = ", ".join(f"{e:.2e}" for e in row["max_error"])
                tau = ", ".join(f"{e:.3g}" for e in row["peak_torque"])
                print(f"  {name:<24} error [{err}]  torque [{tau}]")
    print(f"\n{len(doc['figures'])} figures and seed001_summary.json in {args.out}")  # type: ignore[arg-type]
    return 0


def _view(args: argparse.Namespace) -> int:
    from swingleg_pin.visualization import load_run
    from swingleg_pin.visualization.replay import animation_html, pose_html, write_html

    if args.result is None and args.leg is None:
        raise SwingLegError("give --leg NAME|URDF or --result RUN.npz")
    if args.html:
        _probe_writable(Path(args.html), "--html")
    run = load_run(args.result, args.leg) if args.result else None
    leg = run.leg if run is not None else load_leg(args.leg)
    if args.html:
        html = (
            animation_html(leg, run.frames, args.fps, args.replay_speed, args.max_frames)
            if run is not None
            else pose_html(leg)
        )
        path = write_html(html, args.html)
        print(f"wrote {path} ({path.stat().st_size / 1e6:.2f} MB, opens offline in a browser)")
        return 0
    return _serve(leg, run, args)


def _serve(leg, run, args: argparse.Namespace) -> int:  # noqa: ANN001
    import signal

    from swingleg_pin.visualization import LegScene, LocalViewer
    from swingleg_pin.visualization.scene import frame_count

    if run is not None:  # refuse an oversized replay before starting a server
        span = float(run.frames.t[-1] - run.frames.t[0])
        frame_count(span, args.fps, args.replay_speed, args.max_frames)
    # a terminated command stops its server too (the with-block below closes it)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    with LocalViewer(port=args.port) as live:
        scene = LegScene(leg, live.viewer)
        if run is not None:
            scene.animate(run.frames, args.fps, args.replay_speed, max_frames=args.max_frames)
            replay = float(run.frames.t[-1] - run.frames.t[0]) / args.replay_speed
        else:
            scene.show(np.zeros(leg.nq))
            replay = 0.0
        serve = args.serve_s if args.serve_s is not None else max(replay + 2.0, 10.0)
        print(f"meshcat viewer: {live.url}  (127.0.0.1 only)", flush=True)
        try:
            if args.keep_serving:
                print("serving until Ctrl-C", flush=True)
                while live.running:
                    time.sleep(0.5)
            else:
                print(f"serving for {serve:.0f} s (--keep-serving to stay)", flush=True)
                deadline = time.monotonic() + serve
                while live.running and time.monotonic() < deadline:
                    time.sleep(min(0.5, max(0.0, deadline - time.monotonic())))
        except KeyboardInterrupt:
            pass  # Ctrl-C ends a viewing session normally
    print("viewer stopped")
    return 0


def _add_view_options(p: argparse.ArgumentParser, speed_flag: str = "--speed") -> None:
    p.add_argument(
        speed_flag,
        dest="replay_speed",
        type=_number(limits.REPLAY_SPEED_RANGE),
        default=1.0,
        help="replay speed (1 = real time)",
    )
    p.add_argument(
        "--fps",
        type=_number(limits.FPS_RANGE),
        default=30.0,
        help="animation frames per second",
    )
    p.add_argument(
        "--max-frames",
        type=_number(positive=True, integer=True),
        default=limits.MAX_FRAMES,
        help=f"refuse replays with more frames (default {limits.MAX_FRAMES})",
    )
    p.add_argument(
        "--port",
        type=_number((1, 65535), integer=True),
        help="HTTP port of the viewer (default: first free >= 7000)",
    )
    p.add_argument("--keep-serving", action="store_true", help="serve until Ctrl-C")
    p.add_argument(
        "--serve-s",
        type=_number(limits.SERVE_RANGE_S),
        help="seconds to serve (default: the replay + 2 s)",
    )


def _play(result_path: Path, args: argparse.Namespace) -> None:
    """``--play``/``--html`` after a run: replay its result."""
    from swingleg_pin.visualization import load_run
    from swingleg_pin.visualization.replay import animation_html, write_html

    run = load_run(result_path)
    if getattr(args, "html", None):
        html = animation_html(run.leg, run.frames, args.fps, args.replay_speed, args.max_frames)
        path = write_html(html, args.html)
        print(f"wrote {path} ({path.stat().st_size / 1e6:.2f} MB)")
    if getattr(args, "play", False):
        _serve(run.leg, run, args)


def _figures(args: argparse.Namespace) -> int:
    from swingleg_pin.consensus_runs import reproduce_seed001
    from swingleg_pin.plots import tracking_figures
    from swingleg_pin.results import RunDirectory
    from swingleg_pin.studies import run_all
    from swingleg_pin.tracking import run_tracking

    out = Path(args.out)
    formats = ("png", "svg") if args.svg else ("png",)
    with RunDirectory(out, "figures"):
        for case in ("A", "B"):
            run = run_tracking(case=case)
            tracking_figures(run.plant, run.result, out / f"seed000_case_{case}", case, formats)
        run_all(out / "studies", formats=formats)
        reproduce_seed001(out / "seed001", formats=formats)
    n = len(list(out.rglob("*.png")))
    print(
        f"{n} figures ({' and '.join(formats)}) in {out}: "
        "seed000_case_A, seed000_case_B, studies, seed001"
    )
    return 0


def _add_tracking_options(p: argparse.ArgumentParser, out_default: str) -> None:
    from swingleg_pin.control.computed_torque import (
        DEFAULT_DAMPING_RATIO,
        DEFAULT_NATURAL_FREQUENCY,
    )
    from swingleg_pin.reference.gait import DEFAULT_SPEED
    from swingleg_pin.reference.spline import DEFAULT_SMOOTHING_HZ
    from swingleg_pin.tracking import DEFAULT_STOP_DEG

    p.add_argument("--leg", metavar="NAME|URDF", help="leg (default: fixed for A, movable for B)")
    p.add_argument(
        "--gait",
        default="normal",
        metavar="normal|FILE",
        help="gait: normal, .mot/.sto/.csv, .json",
    )
    p.add_argument("--hip-column", default="hip_flexion_r", help="gait file: hip flexion column")
    p.add_argument("--knee-column", default="knee_angle_r", help="gait file: knee angle column")
    p.add_argument("--time-column", help="gait file: time column (default: time, time_s or %%)")
    sign = _number(nonzero=True)
    p.add_argument("--hip-sign", type=sign, default=1.0, help="hip flexion = sign x column")
    p.add_argument(
        "--knee-sign",
        type=sign,
        default=-1.0,
        help="knee flexion = sign x column (default -1: OpenSim's knee_angle)",
    )
    p.add_argument(
        "--angle-unit", choices=("deg", "rad"), help="gait file angles (default: from the file)"
    )
    p.add_argument(
        "--pelvis-tilt-column",
        metavar="NAME",
        help="gait file: pelvis tilt column, added to the thigh angle (default: pelvis upright)",
    )
    p.add_argument(
        "--pelvis-forward-column",
        metavar="NAME",
        help="gait file: pelvis forward position (m), its oscillation moves the hip in case B",
    )
    p.add_argument(
        "--pelvis-up-column",
        metavar="NAME",
        help="gait file: pelvis height (m), its oscillation moves the hip in case B",
    )
    p.add_argument(
        "--ankle-column",
        metavar="NAME",
        help="gait file: ankle angle column for a leg with an ankle (with --ankle for human)",
    )
    p.add_argument(
        "--ankle-sign",
        type=sign,
        default=1.0,
        help="dorsiflexion = sign x column (default +1: OpenSim's ankle_angle)",
    )
    p.add_argument(
        "--ankle", action="store_true", help="human leg: keep its ankle joint (3 joints)"
    )
    p.add_argument(
        "--pelvis-tilt-sign",
        type=sign,
        default=1.0,
        help="posterior tilt = sign x column (default +1: OpenSim's pelvis_tilt)",
    )
    p.add_argument(
        "--strides",
        type=_number(positive=True),
        help="strides to simulate (default 1; not with --follow trial)",
    )
    p.add_argument(
        "--follow",
        choices=("cycle", "trial"),
        default="cycle",
        help="a gait file: its mean cycle over all strides (default), or the trial itself",
    )
    p.add_argument(
        "--stride-starts",
        type=_times,
        metavar="T1,T2,...",
        help="a gait file: stride start times (s), instead of detecting the strides",
    )
    p.add_argument(
        "--accept-poor-fit",
        action="store_true",
        help=f"run even if the reference misses the file by > {limits.RESIDUAL_REFUSE_DEG:g} deg",
    )
    p.add_argument(
        "--smoothing-hz",
        type=_number(positive=True),
        default=DEFAULT_SMOOTHING_HZ,
        help=f"--follow trial: smoothing spline cutoff (default {DEFAULT_SMOOTHING_HZ:g} Hz)",
    )
    p.add_argument(
        "--format",
        dest="gait_format",
        choices=("csv", "mot", "sto"),
        help="read a gait file of another extension (.txt, .dat, ...) as this format",
    )
    p.add_argument(
        "--stride-s",
        type=_number(limits.STRIDE_RANGE_S),
        help="stride duration in s (default: the gait's, else 1.1)",
    )
    p.add_argument(
        "--speed",
        type=_number(limits.SPEED_RANGE),
        help=(
            "hip-origin speed, case B (m/s; default: the slope of --pelvis-forward-column, "
            f"else {DEFAULT_SPEED:g})"
        ),
    )
    p.add_argument(
        "--stop-deg",
        type=_number(limits.STOP_FLEXION_RANGE_DEG),
        default=DEFAULT_STOP_DEG,
        help=f"knee flexion (deg) at which the stop engages (default {DEFAULT_STOP_DEG})",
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
        type=_number((-0.89, 9.99)),
        default=0.0,
        help="controller model masses and lengths off by this fraction (e.g. 0.1)",
    )
    p.add_argument(
        "--omega",
        type=_number(limits.NATURAL_FREQUENCY_RANGE),
        default=DEFAULT_NATURAL_FREQUENCY,
        help=f"error dynamics natural frequency, rad/s (default {DEFAULT_NATURAL_FREQUENCY:g})",
    )
    p.add_argument(
        "--zeta",
        type=_number(limits.DAMPING_RATIO_RANGE),
        default=DEFAULT_DAMPING_RATIO,
        help=f"error dynamics damping ratio (default {DEFAULT_DAMPING_RATIO:g})",
    )
    p.add_argument("--torque-limit", type=_torque_limit, help="'urdf' or a limit in N m (and N)")
    p.add_argument(
        "--r",
        type=_number(limits.SHARPNESS_RANGE),
        default=1e6,
        help="stop sharpness r, 1/rad (default 1e6)",
    )
    p.add_argument("--switch", choices=("smooth", "exact"), default="smooth")
    p.add_argument(
        "--rtol", type=_number(limits.RTOL_RANGE), default=1e-8, help="integrator rtol (1e-8)"
    )
    p.add_argument(
        "--atol", type=_number(limits.ATOL_RANGE), default=1e-10, help="integrator atol (1e-10)"
    )
    p.add_argument(
        "--dt", type=_number(positive=True), default=1e-3, help="output sample spacing, s"
    )
    _add_limit_options(p)
    p.add_argument(
        "--out", type=_out_dir, default=out_default, metavar="DIR", help="output directory"
    )
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--svg", action="store_true", help="also write SVG figures")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--play", action="store_true", help="replay the run in the meshcat viewer")
    p.add_argument(
        "--html", type=_html_path, metavar="FILE", help="also write the replay as offline HTML"
    )
    _add_view_options(p, "--replay-speed")


def _add_limit_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--max-samples",
        type=_number(positive=True, integer=True),
        default=limits.MAX_SAMPLES,
        help=f"refuse runs with more output samples (default {limits.MAX_SAMPLES})",
    )
    p.add_argument(
        "--max-rhs",
        type=_number(positive=True, integer=True),
        help=(
            "end a run after this many right-hand sides (default "
            f"{limits.RHS_BUDGET_BASE} + {limits.RHS_BUDGET_PER_S} per simulated second)"
        ),
    )


def _torque_limit(text: str) -> str | float:
    if text == "urdf":
        return text
    try:
        return _number(positive=True)(text)
    except argparse.ArgumentTypeError as exc:
        raise argparse.ArgumentTypeError(f"not 'urdf' or a limit: {exc}") from None


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="swingleg",
        description="swingleg-pin: dynamics, gait tracking and consensus control of a swing leg",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    info = sub.add_parser("info", help="load legs and print their dynamics summary")
    info.add_argument(
        "--leg",
        action="append",
        metavar="NAME|URDF",
        help=f"a built-in leg {BUILTIN_LEGS} or a URDF path (repeatable; default: all built-in)",
    )
    info.set_defaults(func=_info)

    track = sub.add_parser("track", help="computed-torque gait tracking with the knee stop")
    track.add_argument("--case", choices=("A", "B"), default="A", help="A fixed hip, B movable")
    _add_tracking_options(track, "runs/track")
    track.set_defaults(func=_track)

    demo = sub.add_parser("demo", help="the main job: cases A and B on the default leg and gait")
    _add_tracking_options(demo, "runs/demo")
    demo.set_defaults(func=_demo)

    study = sub.add_parser(
        "study",
        help="beyond seed 000: human leg, no compensation, 10/20 %% mismatch, r sweep",
    )
    study.add_argument(
        "--out", type=_out_dir, default="runs/study", metavar="DIR", help="output directory"
    )
    study.set_defaults(func=_study)

    cons = sub.add_parser("consensus", help="leader-follower consensus control (seed 001)")
    cons.add_argument("--leg", default="inverted", metavar="NAME|URDF")
    cons.add_argument("--graph", default="path", metavar="path|complete|FILE")
    cons.add_argument(
        "--alpha", type=_number(positive=True), default=0.3, help="velocity coupling (0.3)"
    )
    cons.add_argument(
        "--beta", type=_number(positive=True), default=200.0, help="Laplacian scale (200)"
    )
    cons.add_argument("--scenario", choices=("step", "sine", "gait"), default="step")
    cons.add_argument("--mode", choices=("linear", "relinearize", "exact"), default="relinearize")
    cons.add_argument(
        "--duration", type=_number(positive=True), help="s (default 5, or one stride for gait)"
    )
    cons.add_argument(
        "--initial",
        choices=("rest", "offset"),
        default="rest",
        help="start at the default point, or seed 001's initial condition 1",
    )
    cons.add_argument("--agents", choices=("absolute", "joint"), default="absolute")
    cons.add_argument(
        "--control-period",
        type=_number(limits.CONTROL_PERIOD_RANGE_S),
        default=1e-3,
        help="s (default 1e-3)",
    )
    cons.add_argument("--torque-limit", type=_number(positive=True), help="symmetric limit, N m")
    cons.add_argument("--ankle", action="store_true", help="human leg: keep the ankle (3 agents)")
    cons.add_argument(
        "--stop-deg",
        type=_number(limits.STOP_FLEXION_RANGE_DEG),
        default=3.0,
        help="knee stop flexion, gait (deg)",
    )
    _add_limit_options(cons)
    cons.add_argument("--out", type=_out_dir, default="runs/consensus", metavar="DIR")
    cons.add_argument("--no-figures", action="store_true")
    cons.add_argument("--play", action="store_true", help="replay the run in the meshcat viewer")
    cons.add_argument(
        "--html", type=_html_path, metavar="FILE", help="also write the replay as offline HTML"
    )
    _add_view_options(cons, "--replay-speed")
    cons.set_defaults(func=_consensus)

    view = sub.add_parser("view", help="meshcat viewer of a leg or a run (127.0.0.1 only)")
    view.add_argument("--leg", metavar="NAME|URDF", help="the leg to show (or the run's leg)")
    view.add_argument("--result", metavar="RUN.npz", help="a result file to replay")
    view.add_argument(
        "--html", type=_html_path, metavar="FILE", help="write offline HTML instead of serving"
    )
    _add_view_options(view)
    view.set_defaults(func=_view)

    figs = sub.add_parser("figures", help="the gallery: every figure of seed 000 and seed 001")
    figs.add_argument("--out", type=_out_dir, default="runs/figures", metavar="DIR")
    figs.add_argument("--svg", action="store_true", help="SVG as well as PNG")
    figs.set_defaults(func=_figures)

    seed = sub.add_parser("seed001", help="reproduce seed 001 (Figs. 3-10, 12) and compare")
    seed.add_argument("--out", type=_out_dir, default="runs/seed001", metavar="DIR")
    seed.set_defaults(func=_seed001)
    return parser


#: Exit codes of the ``swingleg`` command.
EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130


def main(argv: list[str] | None = None) -> int:
    """Run the ``swingleg`` command; returns its exit code.

    0: done. 1: a run could not finish (it diverged or used its work budget).
    2: bad input (an option, a file, a model, a busy port), refused
    before any work where it can be seen then. 130: interrupted (Ctrl-C); the
    outputs written so far are complete files and the run directory's
    manifest says the run is incomplete. Errors are one line on stderr.
    """
    try:
        parser = build_parser()
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:  # --help, or a bad option (already reported)
            return exc.code if isinstance(exc.code, int) else EXIT_BAD_INPUT
        return args.func(args)
    except KeyboardInterrupt:
        print("swingleg: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except SimulationError as exc:
        print(f"swingleg: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_FAILED
    except SwingLegError as exc:
        print(f"swingleg: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except MemoryError:
        print("swingleg: error: out of memory", file=sys.stderr)
        return EXIT_FAILED
    except OSError as exc:  # an unwritable output directory, ...
        if isinstance(exc, BrokenPipeError):  # output piped into `head` and closed early
            sys.stderr.close()
            return EXIT_OK
        print(f"swingleg: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


if __name__ == "__main__":
    raise SystemExit(main())
