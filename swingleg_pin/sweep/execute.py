"""Running a sweep on Dask: chunks as tasks, results written as they arrive, resumable.

Without a scheduler address, :func:`run_sweep` starts a
``distributed.LocalCluster`` of worker processes on 127.0.0.1 (scheduler,
workers and nannies; the scheduler's HTTP server on a free loopback port) and
stops it at the end; with one, it uses that cluster (``dask scheduler`` /
``dask worker`` processes, see docs/sweeps.md). The cells still to run (those
whose key is in no chunk file) go in chunks of ``chunk`` cells, one task each
(through the batched simulator); each finished chunk is written at once,
atomically, so a killed command loses at most the chunks in flight, and Dask
reruns a task whose worker died (``retries``). A chunk is never written twice: a
rerun of the command skips every key already written.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from swingleg_pin.checkpoints import checkpoint
from swingleg_pin.errors import InvalidParameterError
from swingleg_pin.sweep.cells import run_chunk
from swingleg_pin.sweep.spec import Cell, SweepSpec
from swingleg_pin.sweep.table import done_keys, write_chunk, write_results
from swingleg_pin.writing import write_json, write_text

#: Cells per task when not given: about 4 tasks per worker, at most this many cells
#: (a batch of 1000 runs a cell about 1.7x faster than one of 250; a chunk in flight is
#: lost with the command).
MAX_AUTO_CHUNK = 1000
#: Times Dask reruns a task whose worker died.
RETRIES = 3


@dataclass
class SweepReport:
    """How a :func:`run_sweep` call went.

    Attributes:
        cells: cells in the spec; skipped: already done before this call;
        ran: run by this call; failed: rows with status "error" written by it;
        wall_time_s: this call's time; results: the table written (or None).
    """

    cells: int
    skipped: int
    ran: int
    failed: int
    wall_time_s: float
    results: Path | None


def chunk_id(cells: list[Cell]) -> str:
    """A chunk's file name: a hash of its cells' keys."""
    return hashlib.sha256("".join(c.key for c in cells).encode()).hexdigest()[:16]


def prepare_directory(spec: SweepSpec, out: Path, extend: bool) -> None:
    """Claim ``out`` for this spec: new, or a sweep of the same spec (or ``extend``)."""
    meta = out / "sweep.json"
    if out.exists() and not out.is_dir():
        raise InvalidParameterError(f"--out {out} is a file, not a directory")
    if meta.is_file():
        old = json.loads(meta.read_text())
        if old.get("digest") != spec.digest and not extend:
            raise InvalidParameterError(
                f"{out} holds a sweep of another spec ({old.get('spec', '?')}): choose another "
                "--out, or give --extend to add this spec's cells to it"
            )
    elif out.is_dir() and any(out.iterdir()):
        raise InvalidParameterError(
            f"--out {out} is not empty and holds no sweep (no sweep.json): choose another"
        )
    write_text(out / "sweep.toml", spec.text)
    write_json(
        meta,
        {
            "spec": str(spec.path),
            "digest": spec.digest,
            "kind": spec.kind,
            "axes": spec.axis_names,
            "cells": len(spec.cells()),
            "base": {k: v for k, v in spec.base.items()},
        },
    )


def _cost_class(cell: Cell) -> tuple:
    """Cells of like cost together: a batch runs as many passes as its longest member, so a
    chunk of cheap cells (the stop cancelled by impact compensation) should not wait for
    costly ones. The results do not depend on it (a member's run is independent of its batch)."""
    setup = cell.setup
    cancels = bool(getattr(setup, "impact_compensation", False)) and (
        getattr(setup, "torque_limit", None) is None
    )
    return (not cancels, getattr(setup, "stop_damping", 0.0) == 0.0)


def _chunks(cells: list[Cell], size: int) -> list[list[Cell]]:
    return [cells[i : i + size] for i in range(0, len(cells), size)]


def _auto_chunks(cells: list[Cell], workers: int) -> list[list[Cell]]:
    """Chunks of about ``len(cells) / (4 workers)`` cells, at most :data:`MAX_AUTO_CHUNK`,
    cut within each cost class (``cells`` sorted by :func:`_cost_class`) into a multiple of
    ``workers`` equal chunks: the workers finish a class together instead of one of them
    running its last costly chunk alone."""
    base = max(1, min(MAX_AUTO_CHUNK, -(-len(cells) // (4 * workers))))
    chunks: list[list[Cell]] = []
    start = 0
    while start < len(cells):
        cls = _cost_class(cells[start])
        end = start
        while end < len(cells) and _cost_class(cells[end]) == cls:
            end += 1
        size = end - start
        count = -(-size // base)
        count = min(size, -(-count // workers) * workers)
        # count parts whose sizes differ by at most one
        small, extra = divmod(size, count)
        for i in range(count):
            length = small + (i < extra)
            chunks.append(cells[start : start + length])
            start += length
    return chunks


def _task(kind: str, cells: list[Cell], keep: str | None) -> list[dict[str, Any]]:
    return run_chunk(kind, [(c.key, c.params, c.setup) for c in cells], keep)


def local_cluster(workers: int):
    """A LocalCluster of ``workers`` single-threaded processes, everything on 127.0.0.1."""
    from distributed import LocalCluster

    return LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        # the scheduler serves HTTP (health, metrics) even without a dashboard, on 8787 unless
        # told: a free port on 127.0.0.1, so that two sweeps at once neither collide nor warn
        dashboard_address="127.0.0.1:0",
        worker_dashboard_address=None,
        silence_logs=50,
    )


def connect(address: str):
    """A client of a running Dask scheduler, or :class:`InvalidParameterError` naming it."""
    from distributed import Client

    try:
        return Client(address, timeout="20s")
    except (ValueError, OSError, TimeoutError) as exc:
        raise InvalidParameterError(
            f"--scheduler {address}: cannot connect to a Dask scheduler there ({exc})"
        ) from None


class Progress:
    """Cells done, failed and the rate, on one line of stderr (a terminal only)."""

    def __init__(self, total: int, enabled: bool) -> None:
        self.total, self.done, self.failed = total, 0, 0
        self.enabled = enabled and sys.stderr.isatty()
        self.start = time.perf_counter()

    def update(self, done: int, failed: int) -> None:
        self.done += done
        self.failed += failed
        if self.enabled:
            rate = self.done / max(time.perf_counter() - self.start, 1e-9)
            frac = self.done / max(self.total, 1)
            bar = "#" * int(30 * frac)
            sys.stderr.write(
                f"\rsweep [{bar:<30}] {self.done}/{self.total} cells, {self.failed} failed, "
                f"{rate:.1f} cells/s"
            )
            sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")


def run_sweep(
    spec: SweepSpec,
    out_dir: str | os.PathLike[str],
    workers: int | None = None,
    scheduler: str | None = None,
    chunk: int | None = None,
    extend: bool = False,
    csv: bool = False,
    keep_runs: bool = False,
    progress: bool = True,
    on_chunk: Callable[[Path], None] | None = None,
) -> SweepReport:
    """Run the spec's cells not yet in ``out_dir`` on Dask; write the table.

    Args:
        workers: local worker processes (default: the machine's cores).
        scheduler: address of a running Dask scheduler (then ``workers`` is unused).
        chunk: cells per task (default: about the cells to run / (4 workers), at most
            1000, each cost class in a multiple of ``workers`` equal chunks).
        extend: allow a spec other than the one ``out_dir`` was started with (its
            new cells are added).
        csv: also write ``results.csv``; keep_runs: save each cell's run under ``runs/``.
        on_chunk: called with each chunk file written (tests, progress hooks).

    On Ctrl-C the cluster is stopped and what is written stays; the
    ``KeyboardInterrupt`` propagates.
    """
    from distributed import Client, as_completed

    if chunk is not None and (int(chunk) != chunk or chunk < 1):
        raise InvalidParameterError(f"--chunk must be a whole number >= 1, got {chunk!r}")
    n_workers = workers or os.cpu_count() or 1
    if int(n_workers) != n_workers or n_workers < 1:
        raise InvalidParameterError(f"--workers must be a whole number >= 1, got {workers!r}")
    out = Path(out_dir)
    prepare_directory(spec, out, extend)
    cells = spec.cells()
    done = done_keys(out)
    # costly chunks first (Dask runs tasks in the order given), cheap ones fill in
    todo = sorted((c for c in cells if c.key not in done), key=_cost_class, reverse=True)
    start = time.perf_counter()
    bar = Progress(len(cells), progress)
    bar.update(len(cells) - len(todo), 0)
    ran = failed = 0
    keep = str(out / "runs") if keep_runs else None
    plan = _auto_chunks(todo, int(n_workers)) if chunk is None else _chunks(todo, int(chunk))
    if todo:
        cluster = None if scheduler else local_cluster(int(n_workers))
        client = connect(scheduler) if scheduler else Client(cluster)
        try:
            futures = [
                client.submit(_task, spec.kind, part, keep, pure=False, retries=RETRIES)
                for part in plan
            ]
            parts = {f.key: part for f, part in zip(futures, plan, strict=True)}
            for future in as_completed(futures):
                rows = future.result()
                path = write_chunk(out, chunk_id(parts[future.key]), rows)
                checkpoint("chunk-written")  # where a test interrupts a sweep
                bad = sum(r["status"] == "error" for r in rows)
                ran += len(rows)
                failed += bad
                bar.update(len(rows), bad)
                if on_chunk is not None:
                    on_chunk(path)
        finally:
            bar.close()
            client.close()
            if cluster is not None:
                cluster.close()
    else:
        bar.close()
    results = write_results(out, spec.axis_names, csv, spec.axis_units)
    return SweepReport(
        len(cells), len(cells) - len(todo), ran, failed, time.perf_counter() - start, results
    )


def run_in_process(spec: SweepSpec, chunk: int = MAX_AUTO_CHUNK) -> list[dict[str, Any]]:
    """Every cell's row, run here in chunks as :func:`run_sweep` forms them (no Dask): the
    reference for Dask's overhead."""
    rows: list[dict[str, Any]] = []
    for part in _chunks(sorted(spec.cells(), key=_cost_class, reverse=True), chunk):
        rows += _task(spec.kind, part, None)
    return rows
