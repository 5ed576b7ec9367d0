"""Snapshot the outputs of every command, and compare two snapshots (for refactors).

    python scripts/compare_outputs.py snapshot DIR      # runs every command into DIR/runs
    python scripts/compare_outputs.py compare OLD NEW [--rtol 1e-6]

A snapshot records, for every command (demo, track A and B, study, consensus,
seed001, figures, view --html), the files it wrote and every number in its JSON
summaries and ``.npz`` results, leaving out wall-clock times and rates. ``compare``
lists files present in one snapshot only and numbers that differ by more than
``rtol`` (relative) or ``atol`` (absolute), and exits non-zero if any do.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

COMMANDS = {
    "demo": ["demo", "--quiet"],
    "track_A": ["track", "--quiet"],
    "track_B": ["track", "--case", "B", "--strides", "2", "--quiet"],
    "track_human": ["track", "--leg", "human", "--no-impact-compensation", "--quiet"],
    "study": ["study"],
    "consensus": ["consensus"],
    "consensus_gait": ["consensus", "--scenario", "gait", "--leg", "fixed", "--mode", "exact"],
    "seed001": ["seed001"],
    "figures": ["figures"],
}
#: Keys whose values are measurements of the machine, not results.
VOLATILE = ("wall", "real_time_factor", "started", "figure", "figures")


def _numbers(x: object, prefix: str, out: dict[str, object]) -> None:
    if isinstance(x, dict):
        for k, v in x.items():
            if not any(word in str(k) for word in VOLATILE):
                _numbers(v, f"{prefix}.{k}", out)
    elif isinstance(x, list):
        for i, v in enumerate(x):
            _numbers(v, f"{prefix}[{i}]", out)
    else:
        out[prefix] = x


def digest(root: Path) -> dict[str, object]:
    doc: dict[str, object] = {}
    for path in sorted(root.rglob("*")):
        if not path.is_file():
            continue
        rel = path.relative_to(root).as_posix()
        doc[f"file:{rel}"] = True
        if path.suffix == ".json" and path.name != "swingleg-manifest.json":
            _numbers(json.loads(path.read_text()), rel, doc)
        elif path.suffix == ".npz":
            with np.load(path) as data:
                for name in data.files:
                    arr = data[name]
                    if arr.dtype.kind in "fiub":
                        doc[f"{rel}:{name}"] = np.asarray(arr, dtype=float).ravel().tolist()
                    else:
                        doc[f"{rel}:{name}"] = str(arr)
    return doc


def snapshot(out: Path) -> int:
    runs = out / "runs"
    for name, argv in COMMANDS.items():
        cmd = [sys.executable, "-m", "swingleg_pin", *argv, "--out", str(runs / name)]
        print(" ".join(argv), flush=True)
        subprocess.run(cmd, check=True, capture_output=True)
    html = runs / "view.html"
    result = runs / "track_B" / "result.npz"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "swingleg_pin",
            "view",
            "--result",
            str(result),
            "--html",
            str(html),
        ],
        check=True,
        capture_output=True,
    )
    (out / "digest.json").write_text(json.dumps(digest(runs)))
    return 0


def _close(a: object, b: object, rtol: float, atol: float) -> bool:
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return False
        x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        return bool(np.allclose(x, y, rtol=rtol, atol=atol, equal_nan=True))
    if isinstance(a, int | float) and isinstance(b, int | float):
        return bool(np.isclose(a, b, rtol=rtol, atol=atol, equal_nan=True))
    return a == b


def compare(old: Path, new: Path, rtol: float, atol: float) -> int:
    a = json.loads((old / "digest.json").read_text())
    b = json.loads((new / "digest.json").read_text())
    problems = [f"only in {old}: {k}" for k in sorted(set(a) - set(b))]
    problems += [f"only in {new}: {k}" for k in sorted(set(b) - set(a))]
    for k in sorted(set(a) & set(b)):
        if not _close(a[k], b[k], rtol, atol):
            x, y = a[k], b[k]
            if isinstance(x, list) and isinstance(y, list) and len(x) == len(y):
                d = np.abs(np.asarray(x, float) - np.asarray(y, float))
                problems.append(f"differs: {k} (max abs difference {np.nanmax(d):.3g})")
            else:
                problems.append(f"differs: {k}: {str(x)[:60]} != {str(y)[:60]}")
    for p in problems:
        print(p)
    print(f"{len(a)} entries compared, {len(problems)} differences (rtol {rtol:g}, atol {atol:g})")
    return 1 if problems else 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="what", required=True)
    snap = sub.add_parser("snapshot")
    snap.add_argument("out", type=Path)
    comp = sub.add_parser("compare")
    comp.add_argument("old", type=Path)
    comp.add_argument("new", type=Path)
    comp.add_argument("--rtol", type=float, default=1e-6)
    comp.add_argument("--atol", type=float, default=1e-9)
    args = parser.parse_args()
    if args.what == "snapshot":
        return snapshot(args.out)
    return compare(args.old, args.new, args.rtol, args.atol)


if __name__ == "__main__":
    sys.exit(main())
