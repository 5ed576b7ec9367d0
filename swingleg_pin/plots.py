"""Figures of tracking runs (seed 000, Figs. 6-33), written as PNG or SVG.

One consistent style: time in s on the x axis, units in every axis label,
the stop's activation intervals shaded. Angles are plotted in degrees, in
seed 000's absolute coordinates (``theta1`` thigh, ``theta2`` shank, from the
downward vertical) as the paper does. Uses matplotlib's non-interactive Agg
backend.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from swingleg_pin.leg import Leg  # noqa: E402
from swingleg_pin.results import atomic_write
from swingleg_pin.simulation.simulate import SimulationResult  # noqa: E402

STYLE = {
    "figure.figsize": (6.4, 3.6),
    "figure.dpi": 110,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "legend.frameon": False,
    "font.size": 10,
}
DESIRED = {"color": "0.2", "linestyle": "--", "linewidth": 1.2}
TRACKED = {"color": "tab:blue", "linewidth": 1.6}
SHADE = {"color": "tab:orange", "alpha": 0.18, "linewidth": 0}


def shade_activations(ax: plt.Axes, activations: Sequence[tuple[float, float]]) -> None:
    """Shade the intervals with the knee stop engaged."""
    for k, (a, b) in enumerate(activations):
        ax.axvspan(a, b, label="stop engaged" if k == 0 else None, **SHADE)


def _save(fig: plt.Figure, path: Path, formats: Sequence[str]) -> list[Path]:
    fig.tight_layout()
    out = []
    for fmt in formats:
        p = path.with_suffix("." + fmt)
        atomic_write(p, lambda f, fmt=fmt: fig.savefig(f, format=fmt))
        out.append(p)
    plt.close(fig)
    return out


def _compare(
    t: np.ndarray,
    desired: np.ndarray,
    tracked: np.ndarray,
    activations: Sequence[tuple[float, float]],
    ylabel: str,
    title: str,
    path: Path,
    formats: Sequence[str],
) -> list[Path]:
    """One desired-vs-tracked figure with the activation intervals shaded."""
    fig, ax = plt.subplots()
    ax.plot(t, desired, label="desired", **DESIRED)
    ax.plot(t, tracked, label="tracked", **TRACKED)
    shade_activations(ax, activations)
    ax.set(xlabel="time (s)", ylabel=ylabel, title=title)
    ax.legend()
    return _save(fig, path, formats)


def _absolute(leg: Leg, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    S, o = leg.absolute_map.matrix, leg.absolute_map.offset
    return q @ S.T + o, v @ S.T


def tracking_figures(
    leg: Leg,
    result: SimulationResult,
    out_dir: str | Path,
    case: str,
    formats: Sequence[str] = ("png",),
) -> list[Path]:
    """Write the paper's tracking figures for one run; returns the files written.

    Case A: Figs. 12-19 (hip and knee angle, error, velocity, torque; torques both
    as joint torques and as seed 000's tau1, tau2 on theta1, theta2) plus the
    desired trajectories of Figs. 6 and 9. Case B adds the hip origin: Figs.
    20-33 and 7, 8, 10.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    j = leg.joints
    th, thd = _absolute(leg, result.q, result.v)
    th_des, thd_des = _absolute(leg, result.q_des, result.v_des)
    # seed 000's motor torques are generalized forces on the absolute angles: S^-T tau
    tau_abs = np.linalg.solve(leg.absolute_map.matrix.T, result.tau.T).T
    t = result.t
    act = result.activations
    files: list[Path] = []
    rev = [(j.hip, "hip", r"$\theta_1$"), (j.knee, "knee", r"$\theta_2$")]
    origin = [(j.hip_x, "horizontal", "x"), (j.hip_z, "vertical", "z")]
    if case == "A":
        numbers = {
            "hip": (12, 13, 16, 18),
            "knee": (14, 15, 17, 19),
        }
        desired_figs = {"angles": 6, "velocities": 9}
    else:
        numbers = {"hip": (22, 23, 28, 32), "knee": (24, 25, 29, 33)}
        desired_figs = {"angles": 6, "velocities": 9}
        onumbers = {"horizontal": (20, 26, 30, 7), "vertical": (21, 27, 31, 8)}

    with plt.rc_context(STYLE):
        # desired trajectories (Figs. 6 and 9)
        fig, ax = plt.subplots()
        for i, name, sym in rev:
            ax.plot(t, np.rad2deg(th_des[:, i]), label=f"{name} {sym}")
        shade_activations(ax, act)
        ax.set(xlabel="time (s)", ylabel="angle from vertical (deg)", title="Desired angles")
        ax.legend()
        files += _save(fig, out / f"fig{desired_figs['angles']:02d}_desired_angles", formats)
        fig, ax = plt.subplots()
        for i, name, sym in rev:
            ax.plot(t, np.rad2deg(thd_des[:, i]), label=f"{name} {sym}")
        shade_activations(ax, act)
        ax.set(xlabel="time (s)", ylabel="angular velocity (deg/s)", title="Desired velocities")
        ax.legend()
        files += _save(
            fig, out / f"fig{desired_figs['velocities']:02d}_desired_velocities", formats
        )

        for i, name, sym in rev:
            n_ang, n_err, n_vel, n_tau = numbers[name]
            files += _compare(
                t,
                np.rad2deg(th_des[:, i]),
                np.rad2deg(th[:, i]),
                act,
                f"{name} {sym} (deg)",
                f"{name} angle",
                out / f"fig{n_ang:02d}_{name}_angle",
                formats,
            )

            fig, ax = plt.subplots()
            ax.plot(t, np.rad2deg(th[:, i] - th_des[:, i]), **TRACKED)
            shade_activations(ax, act)
            ax.set(xlabel="time (s)", ylabel=f"{name} angle error (deg)", title=f"{name} error")
            files += _save(fig, out / f"fig{n_err:02d}_{name}_error", formats)

            files += _compare(
                t,
                np.rad2deg(thd_des[:, i]),
                np.rad2deg(thd[:, i]),
                act,
                f"{name} velocity (deg/s)",
                f"{name} velocity",
                out / f"fig{n_vel:02d}_{name}_velocity",
                formats,
            )

            fig, ax = plt.subplots()
            ax.plot(t, result.tau[:, i], label="motor, joint torque", **TRACKED)
            ax.plot(
                t,
                tau_abs[:, i],
                label=f"motor, seed 000's tau{1 if name == 'hip' else 2} (on {sym})",
                color="tab:green",
                lw=1.0,
                ls="-.",
            )
            if name == "knee":
                ax.plot(t, result.tau_layers[:, i], label="knee stop", color="tab:red", lw=1.0)
            shade_activations(ax, act)
            ax.set(xlabel="time (s)", ylabel=f"{name} torque (N m)", title=f"{name} torque")
            ax.legend()
            files += _save(fig, out / f"fig{n_tau:02d}_{name}_torque", formats)

        if case == "B":
            for i, name, sym in origin:
                n_pos, n_vel, n_force, n_des = onumbers[name]
                files += _compare(
                    t,
                    result.q_des[:, i],
                    result.q[:, i],
                    act,
                    f"hip origin {sym} (m)",
                    f"{name} origin",
                    out / f"fig{n_pos:02d}_origin_{sym}",
                    formats,
                )
                files += _compare(
                    t,
                    result.v_des[:, i],
                    result.v[:, i],
                    act,
                    f"origin {sym} velocity (m/s)",
                    name,
                    out / f"fig{n_vel:02d}_origin_{sym}_velocity",
                    formats,
                )

                fig, ax = plt.subplots()
                ax.plot(t, result.tau[:, i], **TRACKED)
                shade_activations(ax, act)
                ax.set(xlabel="time (s)", ylabel=f"origin force {sym} (N)", title=f"{name} force")
                files += _save(fig, out / f"fig{n_force:02d}_origin_{sym}_force", formats)

                fig, ax = plt.subplots()
                osc = result.q_des[:, i] - (result.v_des[:, i].mean() * t if sym == "x" else 0.0)
                ax.plot(t, 1e3 * (osc - osc.mean()), **TRACKED)
                ax.set(
                    xlabel="time (s)",
                    ylabel=f"origin {sym} oscillation (mm)",
                    title=f"desired {name} displacement (mean progression removed)",
                )
                files += _save(fig, out / f"fig{n_des:02d}_desired_origin_{sym}", formats)
            fig, ax = plt.subplots()
            for i, _, sym in origin:
                ax.plot(t, result.v_des[:, i], label=f"{sym}")
            ax.set(xlabel="time (s)", ylabel="origin velocity (m/s)", title="desired")
            ax.legend()
            files += _save(fig, out / "fig10_desired_origin_velocities", formats)
    return files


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
        return _save(fig, Path(path), formats)
