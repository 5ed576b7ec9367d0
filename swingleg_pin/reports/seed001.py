"""Seed 001 reproduced: run every figure's scenario, draw the figures, write the summary."""

from __future__ import annotations

from pathlib import Path

from swingleg_pin.experiments.consensus import ConsensusRun
from swingleg_pin.experiments.seed001 import SATURATION_LIMITS, gait_comparison, seed001_runs
from swingleg_pin.figures.comparison import error_curves_figure
from swingleg_pin.figures.consensus import seed001_figures
from swingleg_pin.results import Summary
from swingleg_pin.writing import write_json


def compare_with_computed_torque(
    case: str = "A", figure: Path | None = None, formats: tuple[str, ...] = ("png",)
) -> Summary:
    """The two papers joined (:func:`~swingleg_pin.experiments.seed001.gait_comparison`); with
    ``figure``, the knee (shank) angle error of each controller drawn there."""
    rows, curves, shading, knee = gait_comparison(case)
    if figure is not None:
        files = error_curves_figure(
            [(label, t, err[:, knee]) for label, t, err in curves],
            shading,
            figure,
            ylabel="shank angle error (deg)",
            title=f"case {case}: computed torque vs consensus (alpha 0.3, beta 200)",
            formats=formats,
        )
        rows["figure"] = [str(f) for f in files]
    return rows


def reproduce_seed001(out_dir: str | Path, formats: tuple[str, ...] = ("png",)) -> Summary:
    """All of seed 001's runs (and the comparisons beyond it): figures plus summary."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = seed001_runs()
    doc: Summary = {}
    doc["saturation"] = [
        r.summary if isinstance(r, ConsensusRun) else {"torque_limit": lim, "diverged": r}
        for r, lim in zip(runs["saturation"], SATURATION_LIMITS, strict=True)
    ]
    done = {k: [r for r in group if isinstance(r, ConsensusRun)] for k, group in runs.items()}
    for key, group in done.items():
        if key != "saturation":
            doc[key] = [r.summary for r in group]
    for case in ("A", "B"):
        doc[f"gait_comparison_case_{case}"] = compare_with_computed_torque(
            case, out / f"gait_comparison_{case}", formats
        )
    doc["figures"] = [str(p) for p in seed001_figures(done, out, formats)]
    write_json(out / "seed001_summary.json", doc)
    return doc
