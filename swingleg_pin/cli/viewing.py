"""Commands that show results: ``view``, ``figures``; replays after a run."""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from swingleg_pin.checkpoints import checkpoint
from swingleg_pin.errors import InvalidParameterError, SwingLegError
from swingleg_pin.models.loader import load_leg

if TYPE_CHECKING:
    from swingleg_pin.leg import Leg
    from swingleg_pin.visualization.replay import LoadedRun


def check_replay(args: argparse.Namespace) -> None:
    """Refuse replay options that cannot work before a run starts (the frames are checked
    against the run's own length once it is known)."""
    if getattr(args, "play", False) or getattr(args, "html", None):
        from swingleg_pin.visualization.scene import frame_count

        frame_count(0.0, args.fps, args.replay_speed, args.max_frames)
    if getattr(args, "html", None):
        probe_writable(Path(args.html), "--html")


def probe_writable(path: Path, option: str) -> None:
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


def view(args: argparse.Namespace) -> int:
    from swingleg_pin.visualization import load_run
    from swingleg_pin.visualization.replay import animation_html, pose_html, write_html

    if args.result is None and args.leg is None:
        raise SwingLegError("give --leg NAME|URDF or --result RUN.npz")
    if args.html:
        probe_writable(Path(args.html), "--html")
    from swingleg_pin.cli.options import leg_load_options

    options = leg_load_options(args, args.leg) if args.leg else {}
    given = load_leg(args.leg, **options) if options else args.leg
    run = load_run(args.result, given) if args.result else None
    if run is not None:
        leg = run.leg
    elif isinstance(given, str):
        leg = load_leg(given)
    else:
        leg = given
    if args.html:
        html = (
            animation_html(leg, run.frames, args.fps, args.replay_speed, args.max_frames)
            if run is not None
            else pose_html(leg)
        )
        path = write_html(html, args.html)
        print(f"wrote {path} ({path.stat().st_size / 1e6:.2f} MB, opens offline in a browser)")
        return 0
    return serve(leg, run, args)


def serve(leg: Leg, run: LoadedRun | None, args: argparse.Namespace) -> int:
    import signal

    # Ctrl-C only sets a flag while the viewer starts and runs: a KeyboardInterrupt raised
    # inside Pinocchio's, meshcat's or zmq's extension code can be lost there (seen: a viewer
    # that kept serving after Ctrl-C), a flag cannot. The loops below poll it.
    interrupted: list[bool] = []
    previous = signal.signal(signal.SIGINT, lambda *_: interrupted.append(True))
    try:
        return _serve(leg, run, args, interrupted)
    finally:
        signal.signal(signal.SIGINT, previous)


def _serve(
    leg: Leg, run: LoadedRun | None, args: argparse.Namespace, interrupted: list[bool]
) -> int:
    import signal

    from swingleg_pin.visualization import LegScene, LocalViewer
    from swingleg_pin.visualization.scene import frame_count

    if run is not None:  # refuse an oversized replay before starting a server
        span = float(run.frames.t[-1] - run.frames.t[0])
        frame_count(span, args.fps, args.replay_speed, args.max_frames)
    # a terminated command stops its server too (the with-block below closes it)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    if interrupted:
        raise KeyboardInterrupt
    checkpoint("viewer-start")
    with LocalViewer(port=args.port) as live:
        scene = LegScene(leg, live.viewer)
        if run is not None:
            scene.animate(run.frames, args.fps, args.replay_speed, max_frames=args.max_frames)
            replay = float(run.frames.t[-1] - run.frames.t[0]) / args.replay_speed
        else:
            scene.show(np.zeros(leg.nq))
            replay = 0.0
        checkpoint("viewer-drawn")
        if interrupted:  # during start-up: an interrupted command (exit 130)
            raise KeyboardInterrupt
        serve_s = args.serve_s if args.serve_s is not None else max(replay + 2.0, 10.0)
        print(f"meshcat viewer: {live.url}  (127.0.0.1 only)", flush=True)
        if args.keep_serving:
            print("serving until Ctrl-C", flush=True)
            deadline = math.inf
        else:
            print(f"serving for {serve_s:.0f} s (--keep-serving to stay)", flush=True)
            deadline = time.monotonic() + serve_s
        # Ctrl-C while serving ends a viewing session normally
        while live.running and not interrupted and time.monotonic() < deadline:
            time.sleep(min(0.2, max(0.0, deadline - time.monotonic())))
    print("viewer stopped")
    return 0


def play(result_path: Path, args: argparse.Namespace) -> None:
    """``--play``/``--html`` after a run: replay its result."""
    from swingleg_pin.visualization import load_run
    from swingleg_pin.visualization.replay import animation_html, write_html

    run = load_run(result_path)
    if getattr(args, "html", None):
        html = animation_html(run.leg, run.frames, args.fps, args.replay_speed, args.max_frames)
        path = write_html(html, args.html)
        print(f"wrote {path} ({path.stat().st_size / 1e6:.2f} MB)")
    if getattr(args, "play", False):
        serve(run.leg, run, args)


def figures(args: argparse.Namespace) -> int:
    from swingleg_pin.reports.gallery import SECTIONS, gallery
    from swingleg_pin.results import RunDirectory

    out = Path(args.out)
    formats = ("png", "svg") if args.svg else ("png",)
    with RunDirectory(out, "figures"):
        files = gallery(out, formats)
    print(f"{len(files)} figures ({' and '.join(formats)}) in {out}: {', '.join(SECTIONS)}")
    return 0
