"""A long gait file through a whole run: peak memory beyond a plain run, and time.

    python benchmarks/bench_gait_file.py [--rows 1700000]

Writes a synthetic walking trial (1 kHz, 1.1 s strides with 3 % stride-to-stride
variation and 0.5 deg noise: time, hip and knee angles, about 54 MB as CSV for
1.7 million rows) as CSV, ``.mot`` and ``.sto``, then runs ``swingleg track
--gait FILE`` on each in a fresh process (read, stride detection over the whole
record, mean cycle, Fourier fit, the tracking run) beside a plain ``swingleg
track`` (the shipped normal gait). The memory a file costs is the run's peak
resident set size less the plain run's. Targets: at most 2x the file's size,
and at most 10 s a run (2026-12-21 before this benchmark's changes: 605 MB, 11x
a 54 MB CSV, and 10.4 s). Exits non-zero when a target is missed.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

MEMORY_TARGET = 2.0  # peak extra memory / file size
TIME_TARGET_S = 10.0


def write_trials(folder: Path, rows: int, seed: int = 3) -> dict[str, Path]:
    """The same trial as CSV, .mot and .sto (angles in degrees)."""
    from swingleg_pin.reference.gait import normal_gait

    rng = np.random.default_rng(seed)
    t = np.arange(rows) / 1000.0
    durations = 1.1 * (1 + 0.03 * rng.standard_normal(int(t[-1] / 1.1) + 3))
    edges = np.concatenate([[0.0], np.cumsum(durations)])
    k = np.searchsorted(edges, t, side="right") - 1
    y = np.rad2deg(normal_gait().angles.sample((t - edges[k]) / durations[k]))
    y += 0.5 * rng.standard_normal(y.shape)
    table = np.column_stack([t, y[0], -y[1]])
    files = {"csv": folder / "trial.csv"}
    np.savetxt(files["csv"], table, delimiter=",", fmt="%.6f",
               header="time,hip_flexion_r_deg,knee_angle_r_deg", comments="")  # fmt: skip
    for suffix in ("mot", "sto"):
        files[suffix] = folder / f"trial.{suffix}"
        head = (f"trial\nversion=1\nnRows={rows}\nnColumns=3\ninDegrees=yes\nendheader\n"
                "time\thip_flexion_r\tknee_angle_r")  # fmt: skip
        np.savetxt(files[suffix], table, delimiter="\t", fmt="%.6f", header=head, comments="")
    return files


#: Runs one command and prints its peak resident set (KiB) and wall time (s).
_MEASURE = ("import resource, subprocess, sys, time; t = time.perf_counter(); "
            "subprocess.run(sys.argv[1:], check=True, capture_output=True); "
            "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, "
            "time.perf_counter() - t)")  # fmt: skip


def measure(track_args: list[str], out: Path) -> tuple[float, float]:
    """``(peak RSS in MB, wall s)`` of ``swingleg track ARGS`` in a process of its own."""
    cmd = [sys.executable, "-c", _MEASURE, sys.executable, "-m", "swingleg_pin", "track",
           *track_args, "--no-figures", "--quiet", "--out", str(out)]  # fmt: skip
    peak_kib, wall = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout.split()
    return float(peak_kib) * 1024 / 1e6, float(wall)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=1_700_000)
    args = parser.parse_args()
    ok = True
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        files = write_trials(folder, args.rows)
        # the plain run first: RUSAGE_CHILDREN keeps the largest child's peak, so each
        # file's run is measured in a process of its own below
        plain, plain_s = measure([], folder / "plain")
        print(f"plain run: peak {plain:.0f} MB, {plain_s:.2f} s")
        print(f"{'file':<5} {'size MB':>8} {'extra MB':>9} {'extra/size':>11} {'run s':>7}")
        for kind, path in files.items():
            peak, wall = measure(["--gait", str(path)], folder / kind)
            size = path.stat().st_size / 1e6
            ratio = (peak - plain) / size
            ok &= ratio <= MEMORY_TARGET and wall <= TIME_TARGET_S
            print(f"{kind:<5} {size:>8.1f} {peak - plain:>9.1f} {ratio:>10.2f}x {wall:>7.2f}")
    print(f"targets: extra memory <= {MEMORY_TARGET:g}x the file, a run <= {TIME_TARGET_S:g} s: "
          f"{'met' if ok else 'MISSED'}")  # fmt: skip
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
