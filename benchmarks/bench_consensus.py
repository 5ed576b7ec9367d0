"""Consensus control cost: the per-step gain computation and a relinearize run.

1. Gain computation (linearization + K and W) per control step, side by side
   with one bare ``pinocchio.computeABADerivatives`` call in the same run:
   the controller's path (one ABA + one RNEA-derivative call, see
   ``ConsensusController.gains``) and the literal path through the
   foundation's derivative layer (``linearize`` + ``solve_gains``).
   Target (issue 4): within 3x of the bare call.
2. Seed 001's 5 s step scenario in relinearize mode with a 1 ms control
   period: wall time and real-time factor. Target: >= 10x real time.

    python benchmarks/bench_consensus.py [--number 20000] [--repeat 7]
"""

from __future__ import annotations

import argparse
import timeit

import numpy as np
import pinocchio as pin

import swingleg_pin as sl
from swingleg_pin.consensus_runs import ConsensusSetup, run_consensus
from swingleg_pin.control.consensus import AgentMap, ConsensusController, linearize, solve_gains
from swingleg_pin.control.graphs import Graph


def per_call(fn, number: int, repeat: int) -> float:
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def bench_leg(name: str, options: dict, number: int, repeat: int) -> None:
    leg = sl.load_leg(name, **options)
    n = leg.nv
    F = Graph.path(n).grounded(200.0)
    agents = AgentMap.absolute(leg)
    zero = np.zeros(n)
    ctl = ConsensusController(leg, F, 0.3, lambda t: (zero, zero), agents=agents)
    rng = np.random.default_rng(0)
    q, v, tau = rng.uniform(-0.3, 0.3, n), rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
    m, d = leg.model, leg.model.createData()

    def bare_call():
        return pin.computeABADerivatives(m, d, q, v, tau)

    def literal():
        lin = linearize(leg, q, v, tau, agents)
        return solve_gains(lin.A, lin.B, F, 0.3)

    bare = per_call(bare_call, number, repeat)
    fast = per_call(lambda: ctl.gains(q, v, tau), number, repeat)
    slow = per_call(literal, number // 10, repeat)
    bare = min(bare, per_call(bare_call, number, repeat))
    for label, t in (
        ("gains: ABA + RNEA derivatives (controller path)", fast),
        ("gains: derivative layer + solve (literal path)", slow),
    ):
        print(f"{name:<9} {label:<52} {1e6 * t:>8.2f} {1e6 * bare:>8.2f} {t / bare:>5.1f}x")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--number", type=int, default=20000)
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    print(f"{'leg':<9} {'measurement':<52} {'us':>8} {'bare us':>8} {'ratio':>6}")
    for name, options in (("inverted", {}), ("fixed", {}), ("human", {"ankle_joint": True})):
        bench_leg(name, options, args.number, args.repeat)
    best = None
    for _ in range(3):
        run = run_consensus(ConsensusSetup(scenario="step", mode="relinearize"))
        wall = run.summary["solver"]["wall_time_s"]
        best = wall if best is None else min(best, wall)
    print(
        f"\nseed 001 step, relinearize, 1 ms control period, 5 s: {1e3 * best:.0f} ms "
        f"({5.0 / best:.1f}x real time; {run.summary['solver']['gain_updates']} gain updates, "
        f"{run.summary['solver']['rhs_evaluations']} right-hand sides)"
    )


if __name__ == "__main__":
    main()
