"""Regenerate the shipped normal-gait coefficients from the shared gait data.

    python scripts/fit_gait.py [--data-dir ../shared/data] [--check]

Inputs (not part of the repository; provenance in each file's header):
  normal_gait_cycle.csv  one stride of normal walking, 0..100 % of the cycle;
  subject01_walk1.csv    a measured trial with the pelvis translation.

Output: swingleg_pin/reference/normal_gait.json, holding the Fourier
coefficients of hip and knee flexion (degrees, over the cycle fraction) and of
the pelvis's forward and vertical oscillation (m), plus the fit errors.
``--check`` refits and fails if the committed file differs.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from swingleg_pin.reference import ClinicalGait, GaitColumns, read_gait_file
from swingleg_pin.reference.gait import ANGLE_HARMONICS, PELVIS_HARMONICS

ROOT = Path(__file__).resolve().parents[1]
OUTPUT = ROOT / "swingleg_pin" / "reference" / "normal_gait.json"


def align(trial: ClinicalGait, normal: ClinicalGait, samples: int = 2000) -> float:
    """Phase ``d`` (cycle fraction) with ``trial(s + d)`` closest to ``normal(s)``."""
    s = np.arange(samples) / samples
    target = normal.angles.sample(s)
    best, best_d = np.inf, 0.0
    for d in s:
        err = float(np.sum((trial.angles.shifted(d).sample(s) - target) ** 2))
        if err < best:
            best, best_d = err, float(d)
    return best_d


def block(series, scale: float = 1.0) -> dict:
    return {
        "mean": (scale * series.mean).tolist(),
        "cos": (scale * series.cos).tolist(),
        "sin": (scale * series.sin).tolist(),
    }


def _rms(e: np.ndarray, digits: int) -> float:
    return round(float(np.sqrt(np.mean(e**2))), digits)


def fit(data_dir: Path) -> dict:
    cycle_file = data_dir / "normal_gait_cycle.csv"
    trial_file = data_dir / "subject01_walk1.csv"
    cycle = read_gait_file(cycle_file, GaitColumns())
    normal = ClinicalGait.from_trial(cycle, ANGLE_HARMONICS, name="normal")
    # fit errors over every sample of the cycle file (including 100 %)
    fitted = np.rad2deg(normal.angles.sample(cycle.time))
    measured = np.rad2deg(np.vstack([cycle.hip_flexion, cycle.knee_flexion]))
    err = fitted - measured

    trial_data = read_gait_file(
        trial_file, GaitColumns(pelvis_forward="pelvis_tx", pelvis_up="pelvis_ty")
    )
    trial = ClinicalGait.from_trial(trial_data, ANGLE_HARMONICS, name="subject01_walk1")
    shift = align(trial, normal)
    pelvis = trial.pelvis.shifted(shift)
    phase = (trial_data.time - trial_data.time[0]) / trial.stride_s
    p_fit = trial.pelvis.sample(phase)
    # the oscillation about the trial's progression (its mean forward speed) and mean height
    t = trial_data.time - trial_data.time[0]
    p_meas = np.vstack([trial_data.pelvis_forward - trial.speed * t, trial_data.pelvis_up])
    p_err = p_fit - (p_meas - p_meas.mean(axis=1, keepdims=True))
    names = ("hip_flexion", "knee_flexion")
    return {
        "name": "normal",
        "description": (
            "Normal walking, one gait cycle from right heel strike, as Fourier series over the "
            "cycle fraction s in [0, 1): y(s) = mean + sum_k cos[k-1] cos(2 pi k s) + "
            "sin[k-1] sin(2 pi k s). Angles: clinical hip and knee flexion in degrees "
            "(positive = flexion). Pelvis: forward and upward oscillation about the mean, m, "
            "aligned to the same cycle."
        ),
        "generated_by": "scripts/fit_gait.py",
        "sources": {
            "angles": "normal_gait_cycle.csv: OpenSim normal.mot (opensim-models, "
            "Tutorials/Intro_to_Musculoskeletal_Modeling), right leg",
            "pelvis": "subject01_walk1.csv: OpenSim subject01_walk1_ik.mot (opensim-models, "
            "Pipelines/Gait2354_Simbody), pelvis_tx and pelvis_ty",
        },
        "harmonics": {"angles": ANGLE_HARMONICS, "pelvis": PELVIS_HARMONICS},
        "angles_deg": block(normal.angles, 180.0 / np.pi),
        "pelvis_m": block(pelvis),
        "stride_s": None,
        "fit_error_deg": {
            n: {
                "max": round(float(np.abs(e).max()), 4),
                "rms": round(float(np.sqrt(np.mean(e**2))), 4),
            }
            for n, e in zip(names, err, strict=True)
        },
        "pelvis_fit_error_mm": {
            n: {
                "max": round(1e3 * float(np.abs(e).max()), 3),
                "rms": _rms(1e3 * e, 3),
            }
            for n, e in zip(("forward", "up"), p_err, strict=True)
        },
        "trial_stride_s": round(trial.stride_s, 4),
        "trial_phase_shift": shift,
    }


#: A refit on another CPU or BLAS may differ in the last bits of a least-squares
#: solution (seen: 1e-14 deg); a real change of data or method moves far more.
CHECK_TOLERANCE = 1e-9


def _difference(old: object, new: object, where: str = "") -> str | None:
    """The first place where two fit documents differ beyond round-off, or None."""
    if isinstance(old, dict) and isinstance(new, dict):
        if old.keys() != new.keys():
            return f"{where or 'top level'}: keys {sorted(old)} != {sorted(new)}"
        for k in old:
            if (d := _difference(old[k], new[k], f"{where}.{k}")) is not None:
                return d
        return None
    if isinstance(old, list) and isinstance(new, list):
        if len(old) != len(new):
            return f"{where}: {len(old)} entries != {len(new)}"
        for i, (a, b) in enumerate(zip(old, new, strict=True)):
            if (d := _difference(a, b, f"{where}[{i}]")) is not None:
                return d
        return None
    numbers = (int, float)
    if isinstance(old, numbers) and isinstance(new, numbers) and not isinstance(old, bool):
        if abs(old - new) <= CHECK_TOLERANCE * max(1.0, abs(old), abs(new)):
            return None
    elif old == new:
        return None
    return f"{where}: {old!r} != {new!r}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data-dir", type=Path, default=ROOT.parent / "shared" / "data")
    parser.add_argument("--check", action="store_true", help="fail if the committed file differs")
    args = parser.parse_args(argv)
    doc = fit(args.data_dir)
    text = json.dumps(doc, indent=1) + "\n"
    if args.check:
        old = json.loads(OUTPUT.read_text())
        problem = _difference(old, json.loads(text))
        print("up to date" if problem is None else f"{OUTPUT} differs from a fresh fit: {problem}")
        return 0 if problem is None else 1
    OUTPUT.write_text(text)
    print(f"wrote {OUTPUT}")
    print(
        json.dumps(
            {
                k: doc[k]
                for k in (
                    "fit_error_deg",
                    "pelvis_fit_error_mm",
                    "trial_stride_s",
                    "trial_phase_shift",
                )
            },
            indent=1,
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
