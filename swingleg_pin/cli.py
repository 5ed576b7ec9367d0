"""Command line: ``swingleg info`` (the main job for now).

Bad input gives a one-line error on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from swingleg_pin.errors import SwingLegError
from swingleg_pin.models.loader import BUILTIN_LEGS, load_leg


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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="swingleg", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    info = sub.add_parser("info", help="load legs and print their dynamics summary")
    info.add_argument(
        "--leg",
        action="append",
        metavar="NAME|URDF",
        help=f"a built-in leg {BUILTIN_LEGS} or a URDF path (repeatable; default: all built-in)",
    )
    info.set_defaults(func=_info)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except SwingLegError as exc:
        print(f"swingleg: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into `head` and closed early
        sys.stderr.close()
        return 0


if __name__ == "__main__":
    raise SystemExit(main())
