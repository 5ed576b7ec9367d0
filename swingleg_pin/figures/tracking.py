"""Figures of tracking runs (seed 000, Figs. 6-33), written as PNG or SVG.

Angles are plotted in degrees, in seed 000's absolute coordinates (``theta1``
thigh, ``theta2`` shank, from the downward vertical) as the paper does; the
style is :mod:`swingleg_pin.figures.style`'s.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from swingleg_pin.figures.style import DESIRED, STYLE, TRACKED, plt, save_figure, shade_activations
from swingleg_pin.leg import Leg
from swingleg_pin.simulation.records import SimulationResult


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
    return save_figure(fig, path, formats)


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
    amap = leg.absolute_map
    th, thd = amap.to_absolute(result.q), amap.velocity_to_absolute(result.v)
    th_des, thd_des = amap.to_absolute(result.q_des), amap.velocity_to_absolute(result.v_des)
    # seed 000's motor torques are generalized forces on the absolute angles: S^-T tau
    tau_abs = amap.force_to_absolute(result.tau)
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
        desired_plots = (
            (th_des, "angle from vertical (deg)", "angles"),
            (thd_des, "angular velocity (deg/s)", "velocities"),
        )
        for values, ylabel, what in desired_plots:
            fig, ax = plt.subplots()
            for i, name, sym in rev:
                ax.plot(t, np.rad2deg(values[:, i]), label=f"{name} {sym}")
            shade_activations(ax, act)
            ax.set(xlabel="time (s)", ylabel=ylabel, title=f"Desired {what}")
            ax.legend()
            stem = out / f"fig{desired_figs[what]:02d}_desired_{what}"
            files += save_figure(fig, stem, formats)

        for i, name, sym in rev:
            n_ang, n_err, n_vel, n_tau = numbers[name]
            compared = (
                (th_des, th, f"{name} {sym} (deg)", "angle", n_ang),
                (thd_des, thd, f"{name} velocity (deg/s)", "velocity", n_vel),
            )
            for wanted, actual, ylabel, what, n in compared:
                stem = out / f"fig{n:02d}_{name}_{what}"
                files += _compare(
                    t, np.rad2deg(wanted[:, i]), np.rad2deg(actual[:, i]), act, ylabel,
                    f"{name} {what}", stem, formats,
                )  # fmt: skip

            fig, ax = plt.subplots()
            ax.plot(t, np.rad2deg(th[:, i] - th_des[:, i]), **TRACKED)
            shade_activations(ax, act)
            ax.set(xlabel="time (s)", ylabel=f"{name} angle error (deg)", title=f"{name} error")
            files += save_figure(fig, out / f"fig{n_err:02d}_{name}_error", formats)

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
            files += save_figure(fig, out / f"fig{n_tau:02d}_{name}_torque", formats)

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
                files += save_figure(fig, out / f"fig{n_force:02d}_origin_{sym}_force", formats)

                fig, ax = plt.subplots()
                osc = result.q_des[:, i] - (result.v_des[:, i].mean() * t if sym == "x" else 0.0)
                ax.plot(t, 1e3 * (osc - osc.mean()), **TRACKED)
                ax.set(
                    xlabel="time (s)",
                    ylabel=f"origin {sym} oscillation (mm)",
                    title=f"desired {name} displacement (mean progression removed)",
                )
                files += save_figure(fig, out / f"fig{n_des:02d}_desired_origin_{sym}", formats)
            fig, ax = plt.subplots()
            for i, _, sym in origin:
                ax.plot(t, result.v_des[:, i], label=f"{sym}")
            ax.set(xlabel="time (s)", ylabel="origin velocity (m/s)", title="desired")
            ax.legend()
            files += save_figure(fig, out / "fig10_desired_origin_velocities", formats)
    return files
