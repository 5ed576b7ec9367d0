"""Consensus control cost: the per-step gain computation and a relinearize run.

1. Gain computation (linearization + K and W) per control step, side by side
   with one bare ``pinocchio.computeABADerivatives`` call in the same run, with
   the knee stop clear and engaged: the controller's path
   (``ConsensusController.gain_matrix``: one ABA-derivative call, one CRBA, the
   layers' Jacobian entries and one matrix product giving ``[K | W]``), the same
   split into ``(K, W)`` (``ConsensusController.gains``) and the literal path
   through the foundation's derivative layer (``linearize`` + ``solve_gains``).
   Target (issue 4): the controller's path within 3x of the bare call.
2. Seed 001's 5 s step scenario in relinearize mode with a 1 ms control
   period: wall time (best of ``--runs``) and real-time factor. Target: >= 10x real time.

Ours and the bare call alternate over many short timing windows, each keeping
its best. Exits non-zero when a target is missed.

    python benchmarks/bench_consensus.py [--number 2000] [--repeat 50] [--runs 10]
"""

from __future__ import annotations

import argparse
import timeit

import numpy as np
import pinocchio as pin

import swingleg_pin as sl
from swingleg_pin.control.consensus import AgentMap, ConsensusController, linearize, solve_gains
from swingleg_pin.control.graphs import Graph
from swingleg_pin.experiments.consensus import ConsensusSetup, run_consensus


def per_call(fn, number: int, repeat: int) -> float:
    """Best time per call (s) over ``repeat`` runs of ``number`` calls."""
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def side_by_side(ours, bare, number: int, repeat: int) -> tuple[float, float]:
    """Best per-call times of ``ours`` and ``bare``, interleaved (same machine load)."""
    t_ours, t_bare = [], []
    for _ in range(repeat):
        t_ours.append(per_call(ours, number, 1))
        t_bare.append(per_call(bare, number, 1))
    return min(t_ours), min(t_bare)


def states(leg: sl.Leg) -> list[tuple[str, np.ndarray, np.ndarray, np.ndarray]]:
    """A random state, and for a leg with a knee stop one with the stop engaged."""
    n = leg.nv
    rng = np.random.default_rng(0)
    q, v, tau = rng.uniform(-0.3, 0.3, n), rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
    stop = leg.stop
    if stop is None:
        return [("no stop", q, v, tau)]
    q[stop.index] = stop.stop_position - 0.2 * stop.direction  # flexed: stop clear
    out = [("stop clear", q.copy(), v.copy(), tau)]
    q[stop.index] = stop.stop_position + 0.01 * stop.direction  # 0.01 rad past, moving in
    v[stop.index] = 0.5 * stop.direction
    assert stop.engaged(q, v)
    out.append(("stop engaged", q, v, tau))
    return out


def bench_leg(name: str, options: dict, number: int, repeat: int) -> bool:
    leg = sl.load_leg(name, **options)
    n = leg.nv
    F = Graph.path(n).grounded(200.0)
    agents = AgentMap.absolute(leg)
    zero = np.zeros(n)
    ctl = ConsensusController(leg, F, 0.3, lambda t: (zero, zero), agents=agents)
    m, d = leg.model, leg.model.createData()
    ok = True
    for state, q, v, tau in states(leg):

        def bare_call(q=q, v=v, tau=tau):
            return pin.computeABADerivatives(m, d, q, v, tau)

        def literal(q=q, v=v, tau=tau):
            lin = linearize(leg, q, v, tau, agents)
            return solve_gains(lin.A, lin.B, F, 0.3)

        rows = [
            (
                "[K | W] (controller path)",
                *side_by_side(
                    lambda q=q, v=v, tau=tau: ctl.gain_matrix(q, v, tau), bare_call, number, repeat
                ),
                TARGET,
            ),
            (
                "(K, W): the same, split",
                *side_by_side(
                    lambda q=q, v=v, tau=tau: ctl.gains(q, v, tau), bare_call, number, repeat
                ),
                None,
            ),
            (
                "derivative layer + solve (literal)",
                *side_by_side(literal, bare_call, number // 10, repeat),
                None,
            ),
        ]
        for label, t, bare, target in rows:
            ratio = t / bare
            verdict = ""
            if target is not None:
                ok &= ratio <= target
                verdict = f"<= {target:.0f}x {'ok' if ratio <= target else 'MISSED'}"
            print(
                f"{name:<9} {state:<13} {label:<36} {1e6 * t:>8.2f} {1e6 * bare:>8.2f} "
                f"{ratio:>6.2f}x {verdict}"
            )
    return ok


TARGET = 3.0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--number", type=int, default=2000, help="calls per timing window")
    parser.add_argument("--repeat", type=int, default=50, help="windows; the best counts")
    parser.add_argument("--runs", type=int, default=10, help="seed 001 runs; the best counts")
    args = parser.parse_args()
    print(f"{'leg':<9} {'state':<13} {'measurement':<36} {'us':>8} {'bare us':>8} {'ratio':>7}")
    ok = True
    for name, options in (("inverted", {}), ("fixed", {}), ("human", {"ankle_joint": True})):
        ok &= bench_leg(name, options, args.number, args.repeat)
    best = None
    for _ in range(args.runs):
        run = run_consensus(ConsensusSetup(scenario="step", mode="relinearize"))
        wall = run.summary["solver"]["wall_time_s"]
        best = wall if best is None else min(best, wall)
    factor = 5.0 / best
    ok &= factor >= 10.0
    print(
        f"\nseed 001 step, relinearize, 1 ms control period, 5 s: {1e3 * best:.0f} ms "
        f"({factor:.1f}x real time, target >= 10x {'ok' if factor >= 10.0 else 'MISSED'}; "
        f"{run.summary['solver']['gain_updates']} gain updates, "
        f"{run.summary['solver']['rhs_evaluations']} right-hand sides)"
    )
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
