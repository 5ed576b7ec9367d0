"""Figures of consensus runs (seed 001, Figs. 3-10 and 12, and the comparisons beyond it)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from swingleg_pin.conventions import joint_torques_to_seed001_inputs
from swingleg_pin.experiments.consensus import ConsensusRun
from swingleg_pin.figures.style import STYLE, plt, save_figure, shade_activations


def _label(run: ConsensusRun) -> str:
    s = run.setup
    return f"alpha={s.alpha:g}, beta={s.beta:g}"


def _angles_figure(
    runs: Sequence[ConsensusRun],
    agent: int,
    path: Path,
    title: str,
    formats: Sequence[str],
    label: Callable[[ConsensusRun], str] = _label,
    rates: bool = False,
) -> list[Path]:
    fig, ax = plt.subplots()
    for run in runs:
        y = run.xdot if rates else run.x
        ax.plot(run.t, np.rad2deg(y[:, agent]), label=label(run), lw=1.3)
    target = runs[0].gamma if rates else runs[0].delta
    ax.plot(runs[0].t, np.rad2deg(target[:, agent]), color="0.2", ls="--", lw=1.0, label="target")
    name = runs[0].agents.names[agent]
    unit = "deg/s" if rates else "deg"
    ax.set(xlabel="time (s)", ylabel=f"{name} ({unit})", title=title)
    ax.legend(fontsize=8)
    return save_figure(fig, path, formats)


def seed001_torques(run: ConsensusRun) -> tuple[np.ndarray, np.ndarray]:
    """The paper's ``(T1, T2)`` (ankle, hip; ``Tbar2 = T1 - T2``) of a run's joint torques."""
    u = np.array([joint_torques_to_seed001_inputs(tau, run.leg.absolute_map) for tau in run.tau])
    return u[:, 0], u[:, 0] - u[:, 1]


def _torque_figure(
    runs: Sequence[ConsensusRun],
    path: Path,
    title: str,
    formats: Sequence[str],
    label: Callable[[ConsensusRun], str],
) -> list[Path]:
    fig, axes = plt.subplots(1, 2, figsize=(9.0, 3.4))
    for run in runs:
        t1, t2 = seed001_torques(run)
        axes[0].plot(run.t, t1, label=label(run), lw=1.2)
        axes[1].plot(run.t, t2, label=label(run), lw=1.2)
    axes[0].set(xlabel="time (s)", ylabel="T1, ankle (N m)", title=title)
    axes[1].set(xlabel="time (s)", ylabel="T2, hip (N m)")
    axes[0].legend(fontsize=8)
    return save_figure(fig, path, formats)


def seed001_figures(
    runs: dict[str, list[ConsensusRun]], out: Path, formats: Sequence[str] = ("png",)
) -> list[Path]:
    """Write every figure of seed 001's reproduction (:mod:`swingleg_pin.experiments.seed001`)."""
    files: list[Path] = []
    with plt.rc_context(STYLE):
        lin_step, lin_sine = runs["linear_step"], runs["linear_sine"]
        for agent, n in ((0, "link1"), (1, "link2")):
            files += _angles_figure(
                lin_step, agent, out / f"fig03_linear_step_{n}", "linear model, step", formats
            )
            files += _angles_figure(
                lin_step,
                agent,
                out / f"fig04_linear_step_{n}_rate",
                "linear model, step",
                formats,
                rates=True,
            )
        files += _angles_figure(
            lin_sine, 0, out / "fig05_linear_sine_link1", "linear, sine", formats
        )
        files += _angles_figure(
            lin_sine, 1, out / "fig06_linear_sine_link2", "linear, sine", formats
        )

        def ic(run: ConsensusRun) -> str:
            return "initial condition 1" if run.setup.initial == "offset" else "initial condition 2"

        step, sine = runs["nonlinear_step"], runs["nonlinear_sine"]
        nonlinear = (
            (step, "step", 7, ic, ic),
            (sine, "sine", 9, lambda r: "response", lambda r: "torque"),
        )
        for group, scenario, number, label, torque_label in nonlinear:
            for agent, n in ((0, "link1"), (1, "link2")):
                stem = out / f"fig{number:02d}_nonlinear_{scenario}_{n}"
                files += _angles_figure(
                    group, agent, stem, "nonlinear, relinearized", formats, label=label
                )
            stem = out / f"fig{number + 1:02d}_nonlinear_{scenario}_torques"
            files += _torque_figure(group, stem, scenario, formats, torque_label)
        fig, ax = plt.subplots()
        run = sine[0]
        for agent in range(2):
            ax.plot(
                run.t,
                np.rad2deg(run.x[:, agent] - run.delta[:, agent]),
                label=run.agents.names[agent],
            )
        ax.set(xlabel="time (s)", ylabel="error to target (deg)", title="bounded error (Fig. 12)")
        ax.legend()
        files += save_figure(fig, out / "fig12_sine_error", formats)

        # beyond the paper
        fig, axes = plt.subplots(1, 2, figsize=(9.0, 3.4))
        for k, run in enumerate(runs["exact_vs_relinearize"]):
            ax = axes[k // 2]
            for agent in range(2):
                ls = "-" if run.setup.mode == "exact" else "--"
                ax.plot(
                    run.t,
                    np.rad2deg(run.x[:, agent] - run.delta[:, agent]),
                    ls=ls,
                    label=f"{run.setup.mode}, {run.agents.names[agent]}",
                )
            ax.set(xlabel="time (s)", ylabel="error to target (deg)", title=run.setup.scenario)
            ax.legend(fontsize=7)
        files += save_figure(fig, out / "exact_vs_relinearize", formats)
        files += _angles_figure(
            runs["graphs"],
            0,
            out / "path_vs_complete_link1",
            "graph topology",
            formats,
            label=lambda r: r.setup.graph,
        )
        files += _angles_figure(
            runs["saturation"],
            0,
            out / "saturation_link1",
            "torque saturation",
            formats,
            label=lambda r: f"limit {r.setup.torque_limit or 'none'} N m",
        )
        for run in runs["three_joints"]:
            fig, ax = plt.subplots()
            for agent in range(run.x.shape[1]):
                ax.plot(run.t, np.rad2deg(run.x[:, agent]), label=run.agents.names[agent])
                ax.plot(run.t, np.rad2deg(run.delta[:, agent]), color="0.3", ls="--", lw=0.8)
            shade_activations(ax, run.activations)
            ax.set(
                xlabel="time (s)",
                ylabel="absolute angle (deg)",
                title=f"human leg, 3 agents, {run.setup.graph} graph, {run.setup.scenario}",
            )
            ax.legend(fontsize=8)
            files += save_figure(
                fig, out / f"human3_{run.setup.scenario}_{run.setup.graph}", formats
            )
    return files


def consensus_figures(
    run: ConsensusRun, out: Path, formats: Sequence[str] = ("png",)
) -> list[Path]:
    """Angles, rates, errors and torques of one run."""
    files: list[Path] = []
    out.mkdir(parents=True, exist_ok=True)
    with plt.rc_context(STYLE):
        for agent, name in enumerate(run.agents.names):
            files += _angles_figure(
                [run],
                agent,
                out / f"{name}",
                f"{run.setup.mode}",
                formats,
                label=lambda r: "response",
            )
        fig, ax = plt.subplots()
        for agent, joint in enumerate(run.leg.joints.names):
            ax.plot(run.t, run.tau[:, agent], label=joint)
        shade_activations(ax, run.activations)
        ax.set(xlabel="time (s)", ylabel="joint torque (N m)", title="torques")
        ax.legend(fontsize=8)
        files += save_figure(fig, out / "torques", formats)
    return files
