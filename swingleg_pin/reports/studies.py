"""The studies beyond seed 000, reported: studies.json, studies.txt and comparison figures."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from swingleg_pin.experiments.legs import case_b_options
from swingleg_pin.experiments.studies import (
    compensation_and_mismatch,
    max_errors,
    sharpness_convergence,
)
from swingleg_pin.experiments.tracking import Case
from swingleg_pin.figures.comparison import comparison_figure
from swingleg_pin.reports.tables import metrics_table
from swingleg_pin.results import Summary
from swingleg_pin.writing import write_json, write_text


def run_all(
    out_dir: str | Path,
    formats: tuple[str, ...] = ("png",),
    leg: str | None = None,
    subject: dict[str, Any] | None = None,
) -> Summary:
    """Run every study, write ``studies.json``, tables and figures; return the document.

    By default on the seed legs and the human leg; with ``leg`` (and ``subject``, the
    ``subject_*`` setup fields of an anthropometric leg) on that leg, in case A and,
    where it can carry Case B's hip origin (:func:`~swingleg_pin.experiments.legs.case_b_options`),
    in case B too.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    doc: Summary = {}
    tables = []
    if leg is None:
        cases: list[tuple[Case, str | None]] = [
            ("A", None),
            ("B", None),
            ("A", "human"),
            ("B", "human"),
        ]
    else:
        cases = [("A", leg)]
        if case_b_options(leg):
            cases.append(("B", leg))
    for case, name in cases:
        runs = compensation_and_mismatch(case, name, subject)
        key = f"case_{case}_{runs[0].plant.name}"
        doc[key] = [
            {
                "impact_compensation": r.setup.impact_compensation,
                "mismatch": r.setup.mismatch,
                "max_error": max_errors(r),
                "peak_torque": {n: c["peak_torque"] for n, c in r.summary["coordinates"].items()},
                "activations_s": r.result.activations,
            }
            for r in runs
        ]
        tables.append(metrics_table([r.summary for r in runs]))
        labels = ["compensated", "no compensation", "mismatch 10 %", "mismatch 20 %"]
        comparison_figure(
            [(lab, r.plant, r.result) for lab, r in zip(labels, runs, strict=True)],
            out / f"{key}_knee_error",
            formats=formats,
        )
    conv = sharpness_convergence("A", leg, subject)
    doc["sharpness_convergence_case_A"] = conv
    lines = ["r (1/rad)   max |q_r - q_exact| (rad)   RHS evaluations"]
    for row in conv:
        r = "exact" if row["r"] is None else f"{row['r']:g}"
        lines.append(
            f"{r:<10}  {row['max_angle_difference_to_exact_rad']:<26.3e}  {row['rhs_evaluations']}"
        )
    tables.append("\n".join(lines))
    write_text(out / "studies.txt", "\n\n".join(tables) + "\n")
    write_json(out / "studies.json", doc)
    doc["_tables"] = tables
    return doc
