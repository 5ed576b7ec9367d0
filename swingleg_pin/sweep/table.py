"""A sweep's results table: chunk files as they arrive, one ``results.parquet`` at the end.

Layout of a sweep directory::

    DIR/sweep.json          the spec's digest, kind, axes and cell count (written first)
    DIR/sweep.toml          the spec as given
    DIR/chunks/*.parquet    one file per finished chunk, written atomically
    DIR/results.parquet     every row, one per cell (and DIR/results.csv with --csv)
    DIR/runs/KEY/           per-cell result.npz and summary.json (--keep-runs)
    DIR/figures/            the default figures

Columns (docs/sweeps.md): ``key``, the axes (as the spec names them),
``status`` (``"ok"``/``"error"``), ``error`` (the message), the metrics of the
run's summary (:func:`swingleg_pin.sweep.rows.metrics`), ``worker_pid``. The
metrics' units are in the Parquet schema's metadata (``units``, JSON).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from swingleg_pin.errors import InputFileError
from swingleg_pin.sweep.rows import unit_of
from swingleg_pin.writing import atomic_write

RESULTS = "results.parquet"


def _table(rows: list[dict[str, Any]], units: dict[str, str] | None = None) -> pa.Table:
    columns: dict[str, None] = {}  # every row's keys, in order (error rows have fewer)
    for row in rows:
        columns.update(dict.fromkeys(row))
    table = pa.Table.from_pydict({c: [row.get(c) for row in rows] for c in columns})
    meta = {"units": json.dumps(units or {c: unit_of(c) for c in table.column_names})}
    return table.replace_schema_metadata(meta)


def write_chunk(out_dir: Path, chunk_id: str, rows: list[dict[str, Any]]) -> Path:
    """Write one chunk's rows atomically to ``chunks/CHUNK.parquet``."""
    table = _table(rows)
    return atomic_write(
        out_dir / "chunks" / f"{chunk_id}.parquet", lambda f: pq.write_table(table, f)
    )


def read_chunks(out_dir: Path) -> pa.Table | None:
    """Every chunk's rows as one table (columns united), or None if there is none."""
    files = sorted((out_dir / "chunks").glob("*.parquet"))
    if not files:
        return None
    tables = []
    for f in files:
        try:
            tables.append(pq.read_table(f))
        except (pa.ArrowInvalid, OSError) as exc:
            raise InputFileError(f"{f}: not a readable chunk file ({exc})") from None
    table = pa.concat_tables(tables, promote_options="default")
    return table.replace_schema_metadata(tables[0].schema.metadata)


def done_keys(out_dir: Path) -> set[str]:
    """Keys of the cells already in the chunk files."""
    table = read_chunks(out_dir)
    return set() if table is None else set(table.column("key").to_pylist())


def write_results(
    out_dir: Path, axes: list[str], csv: bool = False, axis_units: dict[str, str] | None = None
) -> Path | None:
    """Combine the chunks into ``results.parquet`` (axes first), and CSV if asked."""
    table = read_chunks(out_dir)
    if table is None:
        return None
    first = ["key", *[a for a in axes if a in table.column_names], "status", "error"]
    rest = [c for c in table.column_names if c not in first]
    order = [c for c in first if c in table.column_names] + rest
    table = table.select(order)
    units = {c: unit_of(c) for c in table.column_names} | (axis_units or {})
    table = table.replace_schema_metadata({"units": json.dumps(units), "axes": json.dumps(axes)})
    path = atomic_write(out_dir / RESULTS, lambda f: pq.write_table(table, f))
    if csv:
        import pyarrow.csv as pcsv

        atomic_write(out_dir / "results.csv", lambda f: pcsv.write_csv(table, f))
    return path


def load(out_dir: str | os.PathLike[str]):
    """A sweep's results as a pandas DataFrame (``results.parquet``, else the chunks so far).

    The metrics' units are in ``df.attrs["units"]``, the axes in ``df.attrs["axes"]``.
    """
    out = Path(out_dir)
    path = out / RESULTS
    if path.is_file():
        table = pq.read_table(path)
    else:
        table = read_chunks(out)
        if table is None:
            raise InputFileError(f"{out}: no sweep results (no {RESULTS}, no chunks)")
    df = table.to_pandas()
    meta = table.schema.metadata or {}
    df.attrs["units"] = json.loads(meta.get(b"units", b"{}"))
    axes = meta.get(b"axes")
    if axes is None and (out / "sweep.json").is_file():
        axes = json.dumps(json.loads((out / "sweep.json").read_text())["axes"]).encode()
    df.attrs["axes"] = json.loads(axes or b"[]")
    return df
