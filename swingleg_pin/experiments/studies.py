"""Beyond seed 000: the tracking runs repeated on the human leg, without impact
compensation, with model mismatch, and with the stop's sharpness r swept toward
the exact switch. Each study returns JSON-ready rows; :func:`run_all` writes
them with a comparison figure per study.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from swingleg_pin.experiments.tracking import Case, TrackingRun, TrackingSetup, run_tracking
from swingleg_pin.results import Summary

#: Sharpness values of the convergence study (1/rad).
SHARPNESS_SWEEP = (1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8)


def max_errors(run: TrackingRun) -> dict[str, float]:
    return {n: c["max_error"] for n, c in run.summary["coordinates"].items()}


def compensation_and_mismatch(
    case: Case, leg: str | None = None, subject: dict[str, Any] | None = None
) -> list[TrackingRun]:
    """Case ``case``: compensated, uncompensated, and 10 % / 20 % model mismatch.

    ``subject``: the setup's ``subject_*`` fields for ``leg="anthropometric"``.
    """
    base = TrackingSetup(case=case, leg=leg, **(subject or {}))
    setups = [
        base,
        replace(base, impact_compensation=False),
        replace(base, mismatch=0.1),
        replace(base, mismatch=0.2),
    ]
    return [run_tracking(s) for s in setups]


def sharpness_convergence(
    case: Case = "A", leg: str | None = None, subject: dict[str, Any] | None = None
) -> list[Summary]:
    """Uncompensated runs with the smooth stop for each r, against the exact switch.

    Returns rows ``{r, switch, max_angle_difference_to_exact_rad, activations_s,
    rhs_evaluations}``: ``max |q_r - q_exact|`` over every coordinate and output
    sample (rad); the exact switch's own row has ``switch = "exact"`` and no
    sharpness (``r = None``).
    """
    base = TrackingSetup(
        case=case,
        leg=leg,
        impact_compensation=False,
        **(subject or {}),
    )
    exact = run_tracking(replace(base, switch="exact"))
    rows: list[Summary] = []
    for r in SHARPNESS_SWEEP:
        run = run_tracking(replace(base, sharpness=r))
        diff = float(np.abs(run.result.q - exact.result.q).max())
        rows.append(
            {
                "r": r,
                "switch": "smooth",
                "max_angle_difference_to_exact_rad": diff,
                "activations_s": run.result.activations,
                "rhs_evaluations": run.result.stats["rhs_evaluations"],
            }
        )
    rows.append(
        {
            "r": None,
            "switch": "exact",
            "max_angle_difference_to_exact_rad": 0.0,
            "activations_s": exact.result.activations,
            "rhs_evaluations": exact.result.stats["rhs_evaluations"],
        }
    )
    return rows
