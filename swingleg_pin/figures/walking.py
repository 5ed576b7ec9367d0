"""Figures of a walking run: the gait over one step, the phase portrait with the limit
cycle, the bifurcation diagram and the multipliers against slope; a walk sweep's stability
map."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from swingleg_pin.figures.style import DESIRED, STYLE, TRACKED, plt, save_figure
from swingleg_pin.walking.maps import StabilityMap
from swingleg_pin.walking.replay import WalkTrajectory


def walking_figures(
    summary: Mapping[str, Any],
    cycle_step: WalkTrajectory,
    out_dir: str | Path,
    formats: Sequence[str] = ("png",),
) -> list[Path]:
    """The gait over one step and its phase portrait (``cycle_step``: one step of the
    period-one gait), and with a continuation the bifurcation diagram and the multipliers."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files: list[Path] = []
    t = cycle_step.t
    stance, swing = cycle_step.stance, cycle_step.swing_thigh
    stance_rate, swing_rate = cycle_step.rates
    with plt.rc_context(STYLE):
        fig, ax = plt.subplots(figsize=(7, 3.5))
        ax.plot(t, np.degrees(stance), label="stance leg theta1", **TRACKED)
        ax.plot(t, np.degrees(swing), label="swing leg (thigh) theta1 + theta2", **DESIRED)
        if np.any(cycle_step.x[:, 2] != 0.0):
            ax.plot(t, np.degrees(cycle_step.x[:, 2]), color="tab:green", linewidth=1.0,
                    label="swing knee theta3")  # fmt: skip
        ax.set_xlabel("time from heel strike (s)")
        ax.set_ylabel("angle from the slope normal (deg)")
        ax.set_title(f"{summary['model']} walker, one step at {summary['slope_deg']:.3g} deg")
        ax.legend(loc="best")
        files += save_figure(fig, out / "walk_gait", formats)

        fig, ax = plt.subplots(figsize=(5.5, 4.5))
        ax.plot(np.degrees(stance), np.degrees(stance_rate), label="stance leg", **TRACKED)
        ax.plot(np.degrees(swing), np.degrees(swing_rate), label="swing leg (thigh)", **DESIRED)
        ax.set_xlabel("angle (deg)")
        ax.set_ylabel("angular rate (deg/s)")
        ax.set_title("limit cycle (one step, dense output; the impact closes it)")
        ax.legend(loc="best")
        files += save_figure(fig, out / "walk_phase_portrait", formats)

        rows = [r for r in summary.get("continuation") or [] if "step_period_s" in r]
        if rows:
            s = np.degrees([r["slope_rad"] for r in rows])
            a = np.array([r["half_interleg_angle_rad"] for r in rows])
            stable = np.array([r["stable"] for r in rows])
            lam = np.array([r["max_abs_multiplier"] for r in rows])
            fig, ax = plt.subplots(figsize=(6.5, 4))
            ax.plot(s, np.degrees(2 * a), color="0.6", linewidth=1.0)
            ax.plot(s[stable], np.degrees(2 * a[stable]), "o", markersize=3,
                    label="period 1, stable", color="tab:blue")  # fmt: skip
            ax.plot(s[~stable], np.degrees(2 * a[~stable]), "x", markersize=4,
                    label="period 1, unstable", color="tab:red")  # fmt: skip
            branch = summary.get("period_two_branch") or []
            if branch:
                s2 = [math.degrees(b["slope_rad"]) for b in branch for _ in
                      b["half_interleg_angles_rad"]]  # fmt: skip
                a2 = [math.degrees(2 * x) for b in branch for x in b["half_interleg_angles_rad"]]
                ax.plot(s2, a2, "s", markersize=3, color="tab:green",
                        label="period 2, stable (both steps)")  # fmt: skip
            fold = summary.get("fold")
            if fold:
                other = fold["other_branch"]
                ax.plot([math.degrees(r["slope_rad"]) for r in other],
                        [math.degrees(2 * r["half_interleg_angle_rad"]) for r in other], "x--",
                        markersize=4, color="tab:red", linewidth=0.8,
                        label="the other branch (through the fold)")  # fmt: skip
            b = summary.get("stability_boundary")
            if b:
                ax.axvline(math.degrees(b["slope_rad"]), color="0.4", linestyle=":",
                           label=f"{b['kind']} {math.degrees(b['slope_rad']):.3f} deg")  # fmt: skip
            ax.set_xlabel("slope (deg)")
            ax.set_ylabel("inter-leg angle at heel strike (deg)")
            ax.set_title("bifurcation diagram")
            ax.legend(loc="best", fontsize=8)
            files += save_figure(fig, out / "walk_bifurcation", formats)

            fig, ax = plt.subplots(figsize=(6.5, 3.5))
            ax.plot(s, lam, "o-", markersize=3, **TRACKED)
            ax.axhline(1.0, color="0.4", linestyle="--", linewidth=0.8)
            ax.set_xlabel("slope (deg)")
            ax.set_ylabel("max |multiplier|")
            ax.set_title("stability of the period-one gait")
            files += save_figure(fig, out / "walk_multipliers", formats)
    return files


#: The cells' colours by outcome (converged cells: shaded by steps to converge instead).
OUTCOME_COLORS = {"fell_backward": "#e08080", "hip_below_ground": "#8080e0",
                  "no_heel_strike": "#e0b060", "impact_needs_pull": "#80c060",
                  "heel_strike_before_knee_lock": "#c080e0", "max_steps": "#a0a0a0"}  # fmt: skip


def basin_figure(basin: Mapping[str, Any], out_dir: str | Path, title: str,
                 formats: Sequence[str] = ("png",)) -> list[Path]:  # fmt: skip
    """The basin slice: falls coloured by how they fall, converged cells shaded by the
    steps they took to converge, the gait marked. ``basin``: the arrays of ``basin.npz``."""
    from matplotlib.colors import ListedColormap

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    names = [str(n) for n in basin["outcomes"]]
    outcome, steps = np.asarray(basin["outcome"]), np.asarray(basin["steps"])
    v0, v1 = np.asarray(basin["values_0"]), np.asarray(basin["values_1"])
    axes = [str(a) for a in basin["axes"]]
    fixed = np.asarray(basin["fixed_point"])
    index = {"theta1_rad": 0, "theta1_dot_rad_s": 1, "theta2_dot_rad_s": 2}
    with plt.rc_context(STYLE):
        fig, ax = plt.subplots(figsize=(6.5, 5))
        extent = (v1[0], v1[-1], v0[0], v0[-1])
        falls = np.where(outcome == 0, np.nan, outcome.astype(float))
        colors = ["white"] + [OUTCOME_COLORS.get(n, "#999999") for n in names[1:]]
        ax.imshow(falls, origin="lower", extent=extent, aspect="auto",
                  cmap=ListedColormap(colors), vmin=-0.5, vmax=len(names) - 0.5,
                  interpolation="nearest")  # fmt: skip
        converged = np.where(outcome == 0, steps.astype(float), np.nan)
        image = ax.imshow(converged, origin="lower", extent=extent, aspect="auto",
                          cmap="viridis_r", interpolation="nearest")  # fmt: skip
        fig.colorbar(image, ax=ax, label="steps to converge")
        ax.plot(fixed[index[axes[1]]], fixed[index[axes[0]]], "*", color="red", markersize=12,
                markeredgecolor="black", label="the gait")  # fmt: skip
        for k, name in enumerate(names[1:], start=1):
            if np.any(outcome == k):
                ax.plot([], [], "s", color=OUTCOME_COLORS.get(name, "#999999"), markersize=8,
                        linestyle="none", label=name)  # fmt: skip
        ax.set_xlabel(axes[1].replace("_rad_s", " (rad/s)").replace("_rad", " (rad)"))
        ax.set_ylabel(axes[0].replace("_rad_s", " (rad/s)").replace("_rad", " (rad)"))
        share = float(np.mean(outcome == 0))
        ax.set_title(f"{title}: basin of attraction ({100 * share:.1f} % of the slice)")
        ax.legend(loc="best", fontsize=7)
        return save_figure(fig, out / "walk_basin", formats)


def actuation_figure(samples: Mapping[str, np.ndarray], out_dir: str | Path, title: str,
                     formats: Sequence[str] = ("png",)) -> list[Path]:  # fmt: skip
    """An actuated walker's step (``samples``: :func:`swingleg_pin.walking.biped.
    actuation_samples`): the swing leg's angles against the brain's targets, the
    controller's hip and knee torques, and the knee stop's torque."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t = samples["t"]
    names = ("swing thigh psi_t", "swing knee theta3")
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(3, 1, figsize=(7, 7.5), sharex=True)
        for i, (name, color) in enumerate(zip(names, ("tab:blue", "tab:green"), strict=True)):
            axes[0].plot(t, np.degrees(samples["q_swing"][:, i]), color=color, label=name)
            axes[0].plot(t, np.degrees(samples["q_target"][:, i]), color=color,
                         linestyle="--", linewidth=1.0, label=f"{name}, target")  # fmt: skip
        axes[0].set_ylabel("angle (deg)")
        axes[0].legend(loc="best", fontsize=7)
        axes[0].set_title(title)
        axes[1].plot(t, samples["tau"][:, 0], label="hip", color="tab:blue")
        axes[1].plot(t, samples["tau"][:, 1], label="knee", color="tab:green")
        axes[1].set_ylabel("controller torque (N m)")
        axes[1].legend(loc="best", fontsize=7)
        axes[2].plot(t, samples["stop_torque"], color="tab:red")
        axes[2].set_ylabel("knee stop torque (N m)")
        axes[2].set_xlabel("time from heel strike (s)")
        files = save_figure(fig, out / "walk_actuation", formats)
    return files


def stability_map_figure(stability: StabilityMap, out_dir: str | Path,
                         formats: Sequence[str] = ("png",)) -> list[Path]:  # fmt: skip
    """A walk sweep's stability map (:func:`swingleg_pin.walking.maps.stability_map`): the
    gait's largest multiplier modulus over the two axes, each cell marked stable, unstable,
    fell or no gait; beside it, when the cells have one, seed 001's consensus condition (its
    largest real eigenvalue part, a cell marked where it holds)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    m = stability
    panels = 2 if np.isfinite(m.condition).any() else 1
    ticks_x = [f"{v:g}" for v in m.xs]
    ticks_y = [f"{v:g}" for v in m.ys]
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(1, panels, figsize=(5.2 * panels, 4.2), squeeze=False)
        ax = axes[0, 0]
        top = max(1.0, float(np.where(np.isfinite(m.multiplier), m.multiplier, 0.0).max()))
        image = ax.imshow(m.multiplier, origin="lower", aspect="auto", interpolation="nearest",
                          cmap="viridis", vmin=0.0, vmax=top)  # fmt: skip
        fig.colorbar(image, ax=ax, label="max |multiplier|")
        for (i, j), outcome in np.ndenumerate(m.outcome):
            if outcome == "walking":
                text = f"{m.multiplier[i, j]:.2f}" + ("" if m.stable[i, j] else "\nunstable")
            else:
                text = {"fell": "fell", "no_gait": "no gait", "": ""}.get(outcome, outcome)
            value = m.multiplier[i, j]
            ax.text(j, i, text, ha="center", va="center", fontsize=7,
                    color=_ink(image, value) if np.isfinite(value) else "black")  # fmt: skip
        ax.set_title("the gait: stable where max |multiplier| < 1", fontsize=9)
        if panels == 2:
            ax2 = axes[0, 1]
            image2 = ax2.imshow(m.condition, origin="lower", aspect="auto",
                                interpolation="nearest", cmap="magma")  # fmt: skip
            fig.colorbar(image2, ax=ax2, label="max Re eig H (1/s)")
            for (i, j), value in np.ndenumerate(m.condition):
                if np.isfinite(value):
                    ax2.text(j, i, f"{value:.2f}" + ("" if value < 0 else "\nfails"),
                             ha="center", va="center", fontsize=7,
                             color=_ink(image2, value))  # fmt: skip
            ax2.set_title("seed 001's consensus condition: holds where < 0", fontsize=9)
        for a in axes[0]:
            a.grid(False)
            a.set_xticks(range(m.xs.size), ticks_x)
            a.set_yticks(range(m.ys.size), ticks_y)
            a.set_xlabel(m.x)
            a.set_ylabel(m.y)
        fig.tight_layout()
        files = save_figure(fig, out / "walk_stability_map", formats)
    return files


def _ink(image: Any, value: float) -> str:
    """Black or white, whichever reads on ``image``'s colour at ``value``."""
    r, g, b, _ = image.cmap(image.norm(value))
    return "black" if 0.299 * r + 0.587 * g + 0.114 * b > 0.5 else "white"
