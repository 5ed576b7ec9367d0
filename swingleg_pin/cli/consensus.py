"""Commands of the consensus experiments: ``consensus``, ``seed001``."""

from __future__ import annotations

import argparse
from pathlib import Path

from swingleg_pin.cli.options import consensus_setup
from swingleg_pin.cli.viewing import check_replay, play


def consensus(args: argparse.Namespace) -> int:
    from swingleg_pin.experiments.consensus import run_consensus
    from swingleg_pin.figures.consensus import consensus_figures
    from swingleg_pin.reports.tables import consensus_table
    from swingleg_pin.results import RunDirectory

    setup = consensus_setup(args)
    check_replay(args)
    with RunDirectory(args.out, "consensus"):
        run = run_consensus(setup)
        figures = [] if args.no_figures else consensus_figures(run, Path(args.out) / "figures")
        paths = run.save(args.out)  # the summary last
    print(consensus_table([run.summary]))
    solver = run.summary["solver"]
    extra = ""
    if "real_time_factor" in solver:
        extra = (
            f"; {solver['gain_updates']} gain updates, {solver['real_time_factor']:.1f}x real time"
        )
    print(
        f"\nresults in {paths['result']}, summary in {paths['summary']}"
        + (f", {len(figures)} figures in {Path(args.out) / 'figures'}" if figures else "")
        + extra
    )
    if args.play or args.html:
        play(paths["result"], args)
    return 0


def seed001(args: argparse.Namespace) -> int:
    from swingleg_pin.reports.seed001 import reproduce_seed001
    from swingleg_pin.reports.tables import consensus_table
    from swingleg_pin.results import RunDirectory

    with RunDirectory(args.out, "seed001"):
        doc = reproduce_seed001(args.out)
    for key in ("linear_step", "nonlinear_step", "exact_vs_relinearize", "graphs", "three_joints"):
        print(f"{key}:")
        print(consensus_table(doc[key]))
        print()
    for key in ("gait_comparison_case_A", "gait_comparison_case_B"):
        print(f"{key} (max error per agent, rad; peak torque):")
        for name, row in doc[key].items():
            if name == "figure":
                continue
            if "diverged" in row:
                print(f"  {name:<24} diverged: {row['diverged']}")
            else:
                err = ", ".join(f"{e:.2e}" for e in row["max_error"])
                tau = ", ".join(f"{e:.3g}" for e in row["peak_torque"])
                print(f"  {name:<24} error [{err}]  torque [{tau}]")
    print(f"\n{len(doc['figures'])} figures and seed001_summary.json in {args.out}")
    return 0
