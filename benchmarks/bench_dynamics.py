"""Per-call cost of the leg's dynamics, side by side with the bare Pinocchio calls.

Targets (issue 2): forward dynamics with the self-impact layer within 5x one bare
``pinocchio.aba``; the full derivative set within 3x one bare
``pinocchio.computeABADerivatives``, with the knee stop engaged (the worst case)
and clear. Ratios are measured in the same run: ours and the bare call alternate
over many short timing windows and each keeps its best window. Exits non-zero
when a target is missed.

    python benchmarks/bench_dynamics.py [--legs fixed movable human] [--number 2000] [--repeat 50]
"""

from __future__ import annotations

import argparse
import timeit

import numpy as np
import pinocchio as pin

import swingleg_pin as sl


def best(fn, number: int, repeat: int) -> float:
    """Best time per call (s) over ``repeat`` runs of ``number`` calls."""
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def bench_leg(name: str, number: int, repeat: int) -> list[tuple[str, float, float, float]]:
    leg = sl.load_leg(name)
    m, d = leg.model, leg.model.createData()
    rng = np.random.default_rng(0)
    q = np.clip(rng.uniform(-0.5, 0.5, leg.nq), m.lowerPositionLimit, m.upperPositionLimit)
    # put the knee 0.01 rad past the stop, moving into it: the layer is engaged
    stop = leg.stop
    q[stop.index] = stop.stop_position + 0.01 * stop.direction
    v = rng.uniform(-1, 1, leg.nv)
    v[stop.index] = 0.5 * stop.direction
    tau = rng.uniform(-1, 1, leg.nv)
    assert stop.engaged(q, v)
    q_clear = q.copy()
    q_clear[stop.index] = stop.stop_position - 0.2 * stop.direction  # flexed 0.2 rad
    cases = [
        (
            "forward dynamics + layer / aba",
            lambda: leg.forward_dynamics(q, v, tau),
            lambda: pin.aba(m, d, q, v, tau),
            5.0,
        ),
        (
            "M + C + G / crba + coriolis + gravity",
            lambda: (leg.mass_matrix(q), leg.coriolis_matrix(q, v), leg.gravity(q)),
            lambda: (
                pin.crba(m, d, q),
                pin.computeCoriolisMatrix(m, d, q, v),
                pin.computeGeneralizedGravity(m, d, q),
            ),
            None,
        ),
        (
            "derivatives + layer / computeABADerivatives",
            lambda: leg.forward_dynamics_derivatives(q, v, tau),
            lambda: pin.computeABADerivatives(m, d, q, v, tau),
            3.0,
        ),
        (
            "  the same, stop clear",
            lambda: leg.forward_dynamics_derivatives(q_clear, v, tau),
            lambda: pin.computeABADerivatives(m, d, q_clear, v, tau),
            3.0,
        ),
    ]
    rows = []
    for label, ours, bare, target in cases:
        t_ours, t_bare = [], []
        for _ in range(repeat):  # interleave so both see the same machine load
            t_ours.append(best(ours, number, 1))
            t_bare.append(best(bare, number, 1))
        rows.append((label, min(t_ours), min(t_bare), target))
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--legs", nargs="+", default=["fixed", "movable", "human"])
    parser.add_argument("--number", type=int, default=2000, help="calls per timing window")
    parser.add_argument("--repeat", type=int, default=50, help="windows; the best counts")
    args = parser.parse_args()
    ok = True
    print(
        f"{'leg':9s} {'measurement':45s} {'ours (us)':>10s} {'bare (us)':>10s} "
        f"{'ratio':>7s} {'target':>7s}"
    )
    for name in args.legs:
        for label, t_ours, t_bare, target in bench_leg(name, args.number, args.repeat):
            ratio = t_ours / t_bare
            verdict = ""
            if target is not None:
                passed = ratio <= target
                ok &= passed
                verdict = f"<= {target:.0f}x {'ok' if passed else 'MISSED'}"
            print(
                f"{name:9s} {label:45s} {t_ours * 1e6:10.2f} {t_bare * 1e6:10.2f} "
                f"{ratio:6.2f}x {verdict}"
            )
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
