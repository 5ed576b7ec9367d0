"""Commands of parameter studies: ``sweep`` (on Dask) and ``sweep-plot``."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from swingleg_pin.cli.options import number, out_dir
from swingleg_pin.errors import InvalidParameterError


def add_sweep_options(p: argparse.ArgumentParser) -> None:
    """Every option of ``sweep``."""
    p.add_argument("spec", metavar="SPEC", help="the sweep spec (TOML, see docs/sweeps.md)")
    p.add_argument("--out", type=out_dir, default="runs/sweep", metavar="DIR")
    p.add_argument(
        "--workers",
        type=number(positive=True, integer=True),
        help="local worker processes (default: the machine's cores)",
    )
    p.add_argument(
        "--scheduler", metavar="ADDRESS", help="a running Dask scheduler (tcp://host:8786)"
    )
    p.add_argument(
        "--chunk",
        type=number(positive=True, integer=True),
        help="cells per task (default: the cells / (4 x workers), at most 1000)",
    )
    p.add_argument("--dry-run", action="store_true", help="print the cells and an estimate only")
    p.add_argument("--extend", action="store_true", help="add a changed spec's cells to --out")
    p.add_argument("--csv", action="store_true", help="also write results.csv")
    p.add_argument(
        "--keep-runs", action="store_true", help="save each cell's run (runs/KEY/result.npz)"
    )
    p.add_argument("--no-figures", action="store_true", help="skip the default figures")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def add_sweep_plot_options(p: argparse.ArgumentParser) -> None:
    """Every option of ``sweep-plot``."""
    p.add_argument("dir", metavar="DIR", help="a sweep's --out directory")
    p.add_argument("--x", required=True, metavar="AXIS", help="the axis on the x axis")
    p.add_argument("--y", metavar="AXIS", help="a second axis: a heat map")
    p.add_argument("--metric", required=True, metavar="NAME", help="a metric column")
    p.add_argument("--out", metavar="DIR", help="where the figure goes (default DIR/figures)")
    p.add_argument("--svg", action="store_true", help="SVG as well as PNG")


def sweep(args: argparse.Namespace) -> int:
    from swingleg_pin.sweep import read_spec, run_sweep
    from swingleg_pin.sweep.cells import run_chunk

    spec = read_spec(args.spec)  # every cell checked before anything runs
    cells = spec.cells()
    workers = int(args.workers) if args.workers else None
    if args.dry_run:
        import os

        # a few cells spread over the sweep, run here as one batch (chunks are batched too,
        # and larger ones run a cell faster: the estimate errs on the long side)
        step = max(1, len(cells) // 16)
        sample = cells[::step][:16]
        start = time.perf_counter()
        run_chunk(spec.kind, [(c.key, c.params, c.setup) for c in sample])
        per_cell = (time.perf_counter() - start) / len(sample)
        n = workers or os.cpu_count() or 1
        print(f"{args.spec}: {spec.kind} sweep, {len(cells)} cells over axes {spec.axis_names}")
        print(
            f"estimate: {per_cell * 1e3:.1f} ms a cell here (from {len(sample)} cells spread over "
            f"the sweep, run as one batch), about {per_cell * len(cells) / n:.1f} s on "
            f"{n} worker(s)"
        )
        for c in cells[:5]:
            print(f"  {c.index}: " + ", ".join(f"{k} = {v!r}" for k, v in c.params.items()))
        return 0
    out = Path(args.out)
    try:
        report = run_sweep(
            spec,
            out,
            workers=workers,
            scheduler=args.scheduler,
            chunk=int(args.chunk) if args.chunk else None,
            extend=args.extend,
            csv=args.csv,
            keep_runs=args.keep_runs,
            progress=not args.quiet,
        )
    except KeyboardInterrupt:
        from swingleg_pin.sweep.table import done_keys, write_results

        kept = len(done_keys(out)) if out.is_dir() else 0
        if kept:
            write_results(out, spec.axis_names, args.csv, spec.axis_units)
        print(
            f"swingleg: interrupted: {kept} of {len(cells)} cells done and kept in {out} "
            "(run the command again to resume)",
            file=sys.stderr,
        )
        return 130
    figures = []
    if not args.no_figures and report.results is not None:
        from swingleg_pin.figures.sweep import default_figures
        from swingleg_pin.sweep import load

        figures = default_figures(load(out), spec.kind, out / "figures")
    print(
        f"sweep {args.spec}: {report.cells} cells, {report.skipped} already done, {report.ran} "
        f"run now ({report.failed} failed) in {report.wall_time_s:.1f} s; table in "
        f"{report.results}" + (f", {len(figures)} figures in {out / 'figures'}" if figures else "")
    )
    return 1 if report.failed else 0


def sweep_plot(args: argparse.Namespace) -> int:
    from swingleg_pin.figures.sweep import sweep_figure
    from swingleg_pin.sweep import load

    df = load(args.dir)
    if args.y is not None and args.y == args.x:
        raise InvalidParameterError("--x and --y must be different axes")
    out = Path(args.out) if args.out else Path(args.dir) / "figures"
    formats = ("png", "svg") if args.svg else ("png",)
    files = sweep_figure(df, args.x, args.metric, out, y=args.y, formats=formats)
    print("wrote " + ", ".join(str(f) for f in files))
    return 0
