"""Figures of a sweep's table: a metric against one axis (lines) or two (a heat map).

One axis: the metric's mean over the other axes' values against ``x``, one
line per value of a series axis (the first other axis with at most 8 values),
the band between the smallest and largest over the rest. Two axes: the mean
over the others as a heat map on the ``x``-``y`` grid. Units come from the
table (``df.attrs["units"]``); only rows with ``status == "ok"`` are drawn.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from swingleg_pin.errors import InvalidParameterError
from swingleg_pin.figures.style import STYLE, plt, save_figure

#: Metrics drawn by default after a sweep, per kind (those the table has).
DEFAULT_METRICS = {
    "track": ("knee_max_error", "hip_max_error", "knee_peak_torque", "peak_stop_torque",
              "stop_engaged_time_s"),
    "passive": ("peak_stop_torque", "stop_engaged_time_s", "max_penetration_rad", "energy_lost_j"),
    "consensus": ("rhs_evaluations", "wall_time_s"),
}  # fmt: skip


def _label(name: str, units: dict[str, str]) -> str:
    unit = units.get(name, "")
    return f"{name} ({unit})" if unit else name


def _numeric(values: Any) -> bool:
    return bool(np.issubdtype(np.asarray(values).dtype, np.number)) or all(
        isinstance(v, (bool, np.bool_)) for v in values
    )


def sweep_figure(
    df: Any,
    x: str,
    metric: str,
    out: str | Path,
    y: str | None = None,
    formats: Sequence[str] = ("png",),
) -> list[Path]:
    """Draw ``metric`` against ``x`` (and ``y``) from a sweep table; returns the files."""
    units: dict[str, str] = dict(df.attrs.get("units", {}))
    for name, what in ((x, "--x"), (metric, "--metric")) + (((y, "--y"),) if y else ()):
        if name not in df.columns:
            raise InvalidParameterError(
                f"{what} {name!r} is not a column of the table (columns: "
                f"{', '.join(c for c in df.columns if c not in ('key', 'error'))})"
            )
    ok = df[df["status"] == "ok"] if "status" in df.columns else df
    if ok.empty:
        raise InvalidParameterError("the table has no finished cells to draw")
    if not _numeric(ok[metric]):
        raise InvalidParameterError(f"--metric {metric!r} is not numeric")
    with plt.rc_context(STYLE):
        fig, ax = plt.subplots()
    if y is None:
        axes = [a for a in df.attrs.get("axes", []) if a in df.columns and a != x]
        series = next((a for a in axes if 1 < ok[a].nunique() <= 8), None)
        groups = ok.groupby(series) if series else [(None, ok)]
        for value, part in groups:
            stats = part.groupby(x)[metric].agg(["mean", "min", "max"]).sort_index()
            xs = np.asarray(stats.index, dtype=float)
            label = None if series is None else f"{series} = {value}"
            ax.plot(xs, stats["mean"], marker="o", label=label)
            if (stats["max"] > stats["min"]).any():
                ax.fill_between(xs, stats["min"], stats["max"], alpha=0.15)
        ax.set_xlabel(_label(x, units))
        ax.set_ylabel(_label(metric, units))
        if series:
            ax.legend()
        name = f"{metric}_vs_{x}"
    else:
        grid = ok.pivot_table(index=y, columns=x, values=metric, aggfunc="mean")
        image = ax.imshow(
            grid.to_numpy(dtype=float), origin="lower", aspect="auto", interpolation="nearest"
        )
        ax.set_xticks(range(grid.shape[1]), [f"{v:g}" for v in grid.columns.astype(float)])
        ax.set_yticks(range(grid.shape[0]), [f"{v:g}" for v in grid.index.astype(float)])
        ax.set_xlabel(_label(x, units))
        ax.set_ylabel(_label(y, units))
        fig.colorbar(image, ax=ax, label=_label(metric, units))
        name = f"{metric}_vs_{x}_{y}"
    ax.set_title(f"{metric}: mean over the other axes", fontsize=9)
    out = Path(out)
    stem = out / name if out.suffix == "" else out.with_suffix("")
    return save_figure(fig, stem, formats)


def _walk_map(df: Any, axes: list[str], out_dir: str | Path) -> list[Path]:
    """A two-axis walk sweep's stability map (``walk_stability_map.png``)."""
    from swingleg_pin.figures.walking import stability_map_figure
    from swingleg_pin.walking.maps import stability_map

    if len(axes) != 2:
        return []
    rows = df.to_dict("records")
    return stability_map_figure(stability_map(rows, axes[0], axes[1]), out_dir)


#: Figures over a kind's two varied axes together, drawn after the per-axis ones.
DEFAULT_MAPS = {"walk": _walk_map}


def default_figures(df: Any, kind: str, out_dir: str | Path) -> list[Path]:
    """Each default metric against each numeric axis with more than one value; with
    exactly two such axes, the kind's map (:data:`DEFAULT_MAPS`) over them."""
    files: list[Path] = []
    ok = df[df["status"] == "ok"] if "status" in df.columns else df
    if ok.empty:
        return files
    varied = []
    for axis in df.attrs.get("axes", []):
        if axis not in ok.columns or ok[axis].nunique() < 2 or not _numeric(ok[axis]):
            continue
        varied.append(axis)
        for metric in DEFAULT_METRICS.get(kind, ()):
            if metric in ok.columns:
                files += sweep_figure(df, axis, metric, out_dir)
    if kind in DEFAULT_MAPS:
        files += DEFAULT_MAPS[kind](df, varied, out_dir)
    return files
