"""Reading and fitting a long gait file: 1.7 million rows of CSV (about 65 MB).

    python benchmarks/bench_gait_file.py [--rows N]

Writes a synthetic walking trial (1 kHz, 1.1 s strides with 3 % stride-to-stride
variation and 0.5 deg noise, time, hip and knee angles and two more columns, as a
motion-capture export has) to a temporary directory, then, in a fresh process,
reads it (``read_gait_file``) and fits its mean cycle (``ClinicalGait.from_trial``:
stride detection over the whole record, segmentation, mean cycle, Fourier fit).
Targets: at most 10 s, and at most 4x the file's size in memory (the peak
resident set of the process minus its size after the imports). Exits non-zero on
a miss.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

TIME_TARGET_S = 10.0
MEMORY_TARGET = 4.0

CHILD = r"""
import json, resource, sys, time
import numpy as np
from swingleg_pin.reference import read_gait_file
from swingleg_pin.reference.gait import ClinicalGait
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
start = time.perf_counter()
trial = read_gait_file(sys.argv[1])
read = time.perf_counter() - start
gait = ClinicalGait.from_trial(trial)
total = time.perf_counter() - start
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
print(json.dumps({"read_s": read, "total_s": total, "memory_bytes": peak - base,
                  "stride_s": gait.stride_s, "strides": gait.fit.strides_detected,
                  "residual_deg": gait.fit.angle_residual_deg()}))
"""


def write_trial(path: Path, rows: int, seed: int = 3) -> None:
    from swingleg_pin.reference.gait import normal_gait

    rng = np.random.default_rng(seed)
    rate = 1000.0
    t = np.arange(rows) / rate
    durations = 1.1 * (1 + 0.03 * rng.standard_normal(int(t[-1] / 1.1) + 3))
    edges = np.concatenate([[0.0], np.cumsum(durations)])
    k = np.searchsorted(edges, t, side="right") - 1
    y = np.rad2deg(normal_gait().angles.sample((t - edges[k]) / durations[k]))
    y += 0.5 * rng.standard_normal(y.shape)
    table = np.column_stack([t, y[0], -y[1], 0.2 * y[0], 1.0 + 0.001 * y[1]])
    header = "time,hip_flexion_r_deg,knee_angle_r_deg,pelvis_tilt_deg,pelvis_ty_m"
    np.savetxt(path, table, delimiter=",", fmt="%.6f", header=header, comments="")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=1_700_000)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "long_trial.csv"
        write_trial(path, args.rows)
        size = path.stat().st_size
        out = subprocess.run(
            [sys.executable, "-c", CHILD, str(path)], capture_output=True, text=True, check=True
        )
    r = json.loads(out.stdout)
    ratio = r["memory_bytes"] / size
    print(f"file: {args.rows} rows, {size / 1e6:.1f} MB")
    print(
        f"read {r['read_s']:.2f} s, read + fit {r['total_s']:.2f} s (target <= {TIME_TARGET_S} s)"
    )
    mb = r["memory_bytes"] / 1e6
    print(f"memory {mb:.0f} MB = {ratio:.2f}x the file (target <= {MEMORY_TARGET}x)")
    print(f"{r['strides']} strides of {r['stride_s']:.4f} s; residual {r['residual_deg']}")
    ok = r["total_s"] <= TIME_TARGET_S and ratio <= MEMORY_TARGET
    print("targets met" if ok else "TARGET MISSED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
