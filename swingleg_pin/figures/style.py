"""The figures' shared style: one look, one way to save, the stop's activations shaded.

Time in s on the x axis, units in every axis label. Uses matplotlib's
non-interactive Agg backend. Figures are saved atomically (a temporary name,
then renamed), in any of matplotlib's formats.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial
from pathlib import Path
from typing import IO, Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.typing import RcKeyType  # noqa: E402

from swingleg_pin.writing import atomic_write  # noqa: E402

STYLE: dict[RcKeyType, Any] = {
    "figure.figsize": (6.4, 3.6),
    "figure.dpi": 110,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "legend.frameon": False,
    "font.size": 10,
}
DESIRED: dict[str, Any] = {"color": "0.2", "linestyle": "--", "linewidth": 1.2}
TRACKED: dict[str, Any] = {"color": "tab:blue", "linewidth": 1.6}
SHADE: dict[str, Any] = {"color": "tab:orange", "alpha": 0.18, "linewidth": 0}


def shade_activations(ax: plt.Axes, activations: Sequence[tuple[float, float]]) -> None:
    """Shade the intervals with the knee stop engaged."""
    for k, (a, b) in enumerate(activations):
        ax.axvspan(a, b, label="stop engaged" if k == 0 else None, **SHADE)


def _savefig(fig: plt.Figure, fmt: str, f: IO[bytes]) -> None:
    fig.savefig(f, format=fmt)


def save_figure(fig: plt.Figure, path: Path, formats: Sequence[str]) -> list[Path]:
    """Write ``fig`` to ``path`` with each suffix of ``formats`` (atomically) and close it."""
    fig.tight_layout()
    out = []
    for fmt in formats:
        p = path.with_suffix("." + fmt)
        atomic_write(p, partial(_savefig, fig, fmt))
        out.append(p)
    plt.close(fig)
    return out


__all__ = ["DESIRED", "SHADE", "STYLE", "TRACKED", "plt", "save_figure", "shade_activations"]
