"""The gallery: every figure of seed 000 (Cases A and B), the studies and seed 001."""

from __future__ import annotations

from pathlib import Path

from swingleg_pin.experiments.tracking import run_tracking
from swingleg_pin.figures.tracking import tracking_figures
from swingleg_pin.reports.seed001 import reproduce_seed001
from swingleg_pin.reports.studies import run_all

#: The gallery's sub-directories, in the order they are written.
SECTIONS = ("seed000_case_A", "seed000_case_B", "studies", "seed001")


def gallery(out_dir: str | Path, formats: tuple[str, ...] = ("png",)) -> list[Path]:
    """Run and draw every figure into ``out_dir``; returns the PNG files written."""
    out = Path(out_dir)
    for case in ("A", "B"):
        run = run_tracking(case=case)
        tracking_figures(run.plant, run.result, out / f"seed000_case_{case}", case, formats)
    run_all(out / "studies", formats=formats)
    reproduce_seed001(out / "seed001", formats=formats)
    return sorted(out.rglob("*.png"))
