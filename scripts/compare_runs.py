"""Compare two run directories (``--out DIR`` of a command): are they the same results?

    python scripts/compare_runs.py runs/demo_before runs/demo_after [--rtol 0]

Every file of either directory is compared with its namesake in the other:

- ``*.json``: the same keys and values; numbers equal to ``--rtol`` (default
  exact), except timing keys (wall, solve and integration times, the manifest's
  start time), which differ from run to run and are skipped.
- ``*.npz``: the same arrays, of the same dtype and shape, equal to ``--rtol``
  (NaN equals NaN).
- other files (figures, text): present in both (their bytes may differ: figure
  files embed nothing of the run but their pixels, which a renderer may round
  differently; pass ``--bytes`` to compare them byte for byte too).

Exit status 0 when the directories agree, 1 otherwise (each difference is printed).
Issue 21 used it to show that a refactoring left the demo's results unchanged.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

#: Keys whose values are times of the machine, not of the run.
TIMING_KEYS = {"wall_time_s", "total_wall_time_s", "solve_time_s", "real_time_factor",
               "integration_wall_time_s", "started", "wall_s"}  # fmt: skip


def _same_json(a: object, b: object, rtol: float, where: str, out: list[str]) -> None:
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            out.append(f"{where}: keys differ: {sorted(set(a) ^ set(b))}")
        for k in sorted(set(a) & set(b)):
            if k not in TIMING_KEYS and not k.endswith("_wall_s"):
                _same_json(a[k], b[k], rtol, f"{where}.{k}", out)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append(f"{where}: {len(a)} against {len(b)} entries")
        for i, (x, y) in enumerate(zip(a, b, strict=False)):
            _same_json(x, y, rtol, f"{where}[{i}]", out)
    elif isinstance(a, float | int) and isinstance(b, float | int) and not isinstance(a, bool):
        if not math.isclose(a, b, rel_tol=rtol, abs_tol=0.0):
            out.append(f"{where}: {a!r} against {b!r}")
    elif a != b:
        out.append(f"{where}: {a!r} against {b!r}")


def _same_npz(a: Path, b: Path, rtol: float, where: str, out: list[str]) -> None:
    with np.load(a) as x, np.load(b) as y:
        if set(x.files) != set(y.files):
            out.append(f"{where}: arrays differ: {sorted(set(x.files) ^ set(y.files))}")
        for name in sorted(set(x.files) & set(y.files)):
            p, q = x[name], y[name]
            if p.dtype != q.dtype or p.shape != q.shape:
                out.append(f"{where}:{name}: {p.dtype}{p.shape} against {q.dtype}{q.shape}")
            elif p.dtype.kind in "fc":
                if not np.allclose(p, q, rtol=rtol, atol=0.0, equal_nan=True):
                    worst = float(np.nanmax(np.abs(p - q)))
                    out.append(f"{where}:{name}: differs by up to {worst:.3g}")
            elif not np.array_equal(p, q):
                out.append(f"{where}:{name}: differs")


def compare(a: Path, b: Path, rtol: float = 0.0, by_bytes: bool = False) -> list[str]:
    """The differences between run directories ``a`` and ``b`` (empty: they agree)."""
    out: list[str] = []
    files_a = {p.relative_to(a) for p in a.rglob("*") if p.is_file()}
    files_b = {p.relative_to(b) for p in b.rglob("*") if p.is_file()}
    for missing in sorted(files_a ^ files_b):
        out.append(f"{missing}: only in {a if missing in files_a else b}")
    for rel in sorted(files_a & files_b):
        pa, pb = a / rel, b / rel
        if rel.suffix == ".json":
            _same_json(json.loads(pa.read_text()), json.loads(pb.read_text()), rtol, str(rel), out)
        elif rel.suffix == ".npz":
            _same_npz(pa, pb, rtol, str(rel), out)
        elif by_bytes and pa.read_bytes() != pb.read_bytes():
            out.append(f"{rel}: bytes differ")
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("a", type=Path)
    parser.add_argument("b", type=Path)
    parser.add_argument("--rtol", type=float, default=0.0, help="relative tolerance (0: exact)")
    parser.add_argument("--bytes", action="store_true", help="compare other files byte for byte")
    args = parser.parse_args()
    differences = compare(args.a, args.b, args.rtol, args.bytes)
    for line in differences:
        print(line)
    n = sum(1 for p in args.a.rglob("*") if p.is_file())
    verdict = f"{len(differences)} differences" if differences else "the same"
    print(f"{n} files compared: {verdict}")
    return 0 if not differences else 1


if __name__ == "__main__":
    sys.exit(main())
