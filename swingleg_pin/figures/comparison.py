"""Figures that compare runs: several controllers' errors on one axis."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from swingleg_pin.figures.style import STYLE, plt, save_figure, shade_activations
from swingleg_pin.leg import Leg
from swingleg_pin.simulation.records import SimulationResult


def comparison_figure(
    runs: Sequence[tuple[str, Leg, SimulationResult]],
    path: str | Path,
    coordinate: str = "knee",
    formats: Sequence[str] = ("png",),
) -> list[Path]:
    """Tracking error of one coordinate for several runs on one axis (deg or mm)."""
    with plt.rc_context(STYLE):
        fig, ax = plt.subplots()
        for label, leg, res in runs:
            i = res.names.index(coordinate) if coordinate in res.names else None
            if i is None:
                continue
            e = res.q[:, i] - res.q_des[:, i]
            prismatic = i in (leg.joints.hip_x, leg.joints.hip_z)
            ax.plot(res.t, 1e3 * e if prismatic else np.rad2deg(e), label=label, lw=1.2)
        if runs:
            shade_activations(ax, runs[0][2].activations)
        ax.set(xlabel="time (s)", ylabel=f"{coordinate} error (deg)", title=f"{coordinate} error")
        ax.legend(fontsize=8)
        return save_figure(fig, Path(path), formats)


def error_curves_figure(
    curves: Sequence[tuple[str, np.ndarray, np.ndarray]],
    activations: Sequence[tuple[float, float]],
    path: Path,
    ylabel: str,
    title: str,
    formats: Sequence[str] = ("png",),
) -> list[Path]:
    """Errors (rad, plotted in deg) of several runs over time, ``(label, t, error)`` each."""
    with plt.rc_context(STYLE):
        fig, ax = plt.subplots()
        for label, t, err in curves:
            ax.plot(t, np.rad2deg(err), label=label, lw=1.3)
        shade_activations(ax, activations)
        ax.set(xlabel="time (s)", ylabel=ylabel, title=title)
        ax.legend(fontsize=8)
        return save_figure(fig, path, formats)
