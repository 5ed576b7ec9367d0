"""A 10,000-cell Case A sweep on Dask: cells per second with 1 and 2 workers (issue 14).

The sweep: stop k (25 values, 10-200 N m/rad) x stop c (20 values, 0-10 N m s/rad)
x stop angle (10 values, 0-6 deg of knee flexion) x impact compensation (on,
off), one stride each (``--scale`` shrinks every axis for a quick look). It runs

1. in one process, the cells in chunks through the batched simulator (no Dask:
   the reference for Dask's overhead), on a sample of ``--sample`` cells;
2. on a LocalCluster (127.0.0.1) of 1 worker, then of 2 workers, the whole sweep.

Targets: 2 workers >= 1.7x the cells per second of 1 worker, and the whole
sweep on 2 workers in <= 60 s. Dask's overhead per cell: the 1-worker sweep's
wall time minus the time its chunks took inside the worker (the rows'
``wall_time_s``), per cell.

    python benchmarks/bench_sweep.py [--scale 1.0] [--sample 500] [--chunk 100]
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from swingleg_pin.sweep import load, read_spec, run_sweep
from swingleg_pin.sweep.execute import run_in_process

SPEC = """
kind = "track"
[base]
case = "A"
strides = 1
[grid]
stop_k = {{ linspace = [10.0, 200.0, {k}] }}
stop_c = {{ linspace = [0.0, 10.0, {c}] }}
stop_deg = {{ linspace = [0.0, 6.0, {a}] }}
impact_compensation = [true, false]
"""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scale", type=float, default=1.0, help="shrink every axis")
    parser.add_argument("--sample", type=int, default=500, help="cells run in process")
    parser.add_argument("--chunk", type=int, default=None, help="cells per task (default auto)")
    args = parser.parse_args(argv)
    k, c, a = (max(2, round(n * args.scale)) for n in (25, 20, 10))
    work = Path(tempfile.mkdtemp(prefix="bench_sweep_"))
    try:
        spec_path = work / "sweep.toml"
        spec_path.write_text(SPEC.format(k=k, c=c, a=a))
        start = time.perf_counter()
        spec = read_spec(spec_path)
        n = len(spec.cells())
        print(f"{n} cells (read and checked in {time.perf_counter() - start:.1f} s)", flush=True)

        sample = read_spec(spec_path)  # a seeded random sample of the cells
        picked = np.random.default_rng(14).choice(n, size=min(n, args.sample), replace=False)
        sample.cells()[:] = [spec.cells()[i] for i in sorted(picked)]
        start = time.perf_counter()
        run_in_process(sample, args.chunk or 500)
        in_process = (time.perf_counter() - start) / len(sample.cells())
        print(
            f"in process, no Dask: {1e3 * in_process:.2f} ms a cell (a random sample of "
            f"{len(sample.cells())} cells, chunked as the sweep chunks)"
        )

        rates = {}
        for workers in (1, 2):
            start = time.perf_counter()
            report = run_sweep(
                spec, work / f"out{workers}", workers=workers, chunk=args.chunk, progress=False
            )
            wall = time.perf_counter() - start
            rates[workers] = n / wall
            print(
                f"{workers} worker(s): {n} cells in {wall:.1f} s, {rates[workers]:.0f} cells/s, "
                f"{report.failed} failed",
                flush=True,
            )
            if workers == 1:
                # each row's wall_time_s is its share of its chunk's time in the worker
                compute = float(load(work / "out1")["wall_time_s"].sum())
                overhead = (wall - compute) / n
                print(
                    f"  Dask's overhead: {1e3 * overhead:.2f} ms a cell (the sweep's wall time "
                    f"minus the chunks' own time in the worker, {compute:.1f} s; the cluster's "
                    "start, scheduling, transfers and the table included)"
                )
        speedup = rates[2] / rates[1]
        total = n / rates[2]
        ok_speedup, ok_total = speedup >= 1.7, total <= 60.0 or n < 10000
        print(f"2 workers / 1 worker: {speedup:.2f}x (target >= 1.7x: "
              f"{'met' if ok_speedup else 'MISSED'})")  # fmt: skip
        print(f"whole sweep on 2 workers: {total:.1f} s (target <= 60 s for 10,000 cells: "
              f"{'met' if ok_total else 'MISSED'})")  # fmt: skip
        return 0 if ok_speedup and ok_total else 1
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
