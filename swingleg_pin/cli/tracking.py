"""Commands of the tracking experiments: ``info``, ``track``, ``demo``, ``study``, ``swing``."""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from swingleg_pin.cli.options import tracking_setup
from swingleg_pin.cli.viewing import check_replay, play
from swingleg_pin.errors import GaitFitWarning
from swingleg_pin.experiments.tracking import Case
from swingleg_pin.models.loader import load_leg
from swingleg_pin.models.names import BUILTIN_LEGS


def info(args: argparse.Namespace) -> int:
    from swingleg_pin.cli.options import leg_load_options
    from swingleg_pin.experiments.legs import dynamically_similar_stride

    legs = args.leg or list(BUILTIN_LEGS)
    subject = [n for n in legs if n == "anthropometric"] or legs[:1]  # the others: refused
    for name in legs:
        leg = load_leg(name, **(leg_load_options(args, name) if name in subject else {}))
        print(leg.summary())
        stop = leg.stop
        if stop is not None:
            p = stop.params
            print(
                f"  knee stop: k = {p.stiffness} N m/rad, c = {p.damping} N m s/rad, "
                f"r = {p.sharpness:g} 1/rad, {p.switch} switch, engages at knee "
                f"q = {np.rad2deg(stop.stop_position):.2f} deg"
            )
        others = [layer.name for layer in leg.layers if layer is not stop]
        if others:
            print(f"  other layers: {', '.join(others)}")
        if leg.joints.knee is not None and leg.joints.hip_x is None:
            length, stride = dynamically_similar_stride(leg)
            print(
                f"  leg length {length:.3f} m: normal gait's stride scaled to it (equal Froude "
                f"number) {stride:.3f} s (--stride-s)"
            )
        print()
    return 0


class Progress:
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


def run_cases(args: argparse.Namespace, cases: list[Case], command: str) -> int:
    from swingleg_pin.experiments.tracking import run_tracking, save_tracking_run
    from swingleg_pin.figures.tracking import tracking_figures
    from swingleg_pin.reports.tables import metrics_table, reference_line
    from swingleg_pin.results import RunDirectory

    setups = [tracking_setup(args, case) for case in cases]  # every option checked first
    check_replay(args)
    out_root = Path(args.out)
    summaries, written = [], []
    with RunDirectory(out_root, command):
        for case, setup in zip(cases, setups, strict=True):
            bar = Progress(f"case {case}", enabled=not args.quiet)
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
            paths = save_tracking_run(run, out)  # the summary last: a run with one is complete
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


def track(args: argparse.Namespace) -> int:
    code = run_cases(args, [args.case], "track")
    if args.play or args.html:
        play(Path(args.out) / "result.npz", args)
    return code


def demo(args: argparse.Namespace) -> int:
    setup = tracking_setup(args, "A")
    stop = "the leg's own stop" if setup.stop_deg is None else f"{setup.stop_deg:g} deg of flexion"
    print("swingleg-pin demo: seed 000's swing leg tracking normal gait by computed torque,")
    print(
        f"knee stop at {stop} (k = {setup.stop_stiffness:g} N m/rad, "
        f"c = {setup.stop_damping:g} N m s/rad, r = {setup.sharpness:g} 1/rad), "
        f"{setup.strides or 1:g} stride(s)\n"
    )
    return run_cases(args, ["A", "B"], "demo")


def study(args: argparse.Namespace) -> int:
    from swingleg_pin.cli.options import subject_fields
    from swingleg_pin.reports.studies import run_all
    from swingleg_pin.results import RunDirectory

    with RunDirectory(args.out, "study"):
        doc = run_all(args.out, leg=args.leg, subject=subject_fields(args))
    print("\n\n".join(doc["_tables"]))
    print(f"\nstudies.json, studies.txt and comparison figures in {args.out}")
    return 0


def swing(args: argparse.Namespace) -> int:
    """A passive swing: zero motor torque from an initial state, onto the knee stop."""
    from swingleg_pin.cli.options import passive_setup
    from swingleg_pin.experiments.passive import run_passive, save_passive_run
    from swingleg_pin.figures.tracking import tracking_figures
    from swingleg_pin.results import RunDirectory

    setup = passive_setup(args)  # every option checked first
    check_replay(args)
    out = Path(args.out)
    with RunDirectory(out, "swing"):
        run = run_passive(setup)
        figures = []
        if not args.no_figures:
            formats = ("png", "svg") if args.svg else ("png",)
            figures = tracking_figures(run.plant, run.result, out / "figures", "A", formats)
        paths = save_passive_run(run, out)  # the summary last: a run with one is complete
    stop, solver = run.summary["stop"], run.summary["solver"]
    print(
        f"passive swing of {run.plant.name} for {setup.duration:g} s from theta0 = "
        f"{list(setup.theta0)} rad: the stop engaged {stop['engagements']} time(s) for "
        f"{stop['engaged_time_s']:.4f} s, peak stop torque {stop['peak_stop_torque']:.3g} N m, "
        f"energy lost {run.summary['energy_j']['lost']:.4g} J"
    )
    print(
        f"{solver['rhs_evaluations']} right-hand sides, {1e3 * solver['wall_time_s']:.1f} ms "
        f"integrating; results in {paths['result']}, summary in {paths['summary']}"
        + (f", {len(figures)} figures in {out / 'figures'}" if figures else "")
    )
    if args.play or args.html:
        play(paths["result"], args)
    return 0
