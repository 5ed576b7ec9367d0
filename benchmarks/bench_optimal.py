"""The optimal swing's speed: the differential model per call, and the default solve.

Targets (issue 23):

- ``calc + calcDiff`` of :func:`swingleg_pin.optimal.differential_model` within 3x the bare
  Pinocchio calls it makes (``pinocchio.aba`` + ``pinocchio.computeABADerivatives``), with the
  knee stop clear and engaged; measured side by side (ours and the bare calls alternate over
  many short timing windows, each keeps its best window);
- the default Case A least-effort swing (knots at 10 ms) solved in <= 1 s on one core.

Prints iterations, time per iteration and the ratios; exits non-zero when a target is missed.

    python benchmarks/bench_optimal.py [--number 2000] [--repeat 30] [--solves 3]
"""

from __future__ import annotations

import argparse
import sys
import timeit

import crocoddyl
import numpy as np
import pinocchio as pin

from swingleg_pin import load_leg
from swingleg_pin.optimal.dynamics import differential_model
from swingleg_pin.optimal.solve import solve_swing
from swingleg_pin.optimal.swing import OptimalSetup, plan_swing


def best_pair(ours, bare, number: int, repeat: int) -> tuple[float, float]:
    """Best time per call (s) of each, their timing windows alternating."""
    a, b = [], []
    for _ in range(repeat):
        a.append(timeit.timeit(ours, number=number))
        b.append(timeit.timeit(bare, number=number))
    return min(a) / number, min(b) / number


def per_call(number: int, repeat: int) -> list[tuple[str, float, float]]:
    leg = load_leg("fixed")
    nv = leg.nv
    state = crocoddyl.StateVector(2 * nv)
    costs = crocoddyl.CostModelSum(state, nv)
    control = crocoddyl.ResidualModelControl(state, nv)
    costs.addCost("effort", crocoddyl.CostModelResidual(state, control), 2.0)
    model = differential_model(leg, costs)
    data = model.createData()
    pdata = leg.model.createData()
    rows = []
    for label, x in (
        ("stop clear", np.array([0.3, -0.5, 1.0, -2.0])),
        ("stop engaged", np.array([0.3, 0.02, 1.0, 2.0])),
    ):
        u = np.array([1.0, 2.0])
        q, v = x[:nv].copy(), x[nv:].copy()

        def ours(x=x, u=u) -> None:
            model.calc(data, x, u)
            model.calcDiff(data, x, u)

        def bare(q=q, v=v, u=u) -> None:
            pin.aba(leg.model, pdata, q, v, u)
            pin.computeABADerivatives(leg.model, pdata, q, v, u)

        t_ours, t_bare = best_pair(ours, bare, number, repeat)
        rows.append((label, t_ours, t_bare))
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--number", type=int, default=2000)
    parser.add_argument("--repeat", type=int, default=30)
    parser.add_argument("--solves", type=int, default=3)
    args = parser.parse_args(argv)
    failed = False
    print("differential model, per call (calc + calcDiff vs aba + computeABADerivatives):")
    for label, t_ours, t_bare in per_call(args.number, args.repeat):
        ratio = t_ours / t_bare
        failed |= ratio > 3.0
        print(f"  {label:<13} ours {t_ours * 1e6:6.2f} us  bare {t_bare * 1e6:6.2f} us  "
              f"ratio {ratio:4.2f}x (target <= 3x)")  # fmt: skip
    plan = plan_swing(OptimalSetup(case="A", problem="effort"))
    times, iterations = [], 0
    for _ in range(args.solves):
        sol = solve_swing(plan.leg, plan.task, plan.warm_start)
        times.append(sol.solve_time_s)
        iterations = sol.iterations
        failed |= not sol.converged
    t = min(times)
    failed |= t > 1.0
    print(f"Case A least-effort swing, {plan.task.knots} knots of {plan.task.dt * 1e3:.0f} ms: "
          f"{iterations} iterations in {t:.3f} s (best of {args.solves}; target <= 1 s), "
          f"{t / iterations * 1e3:.2f} ms per iteration, "
          f"stages {[(s.sharpness, s.iterations) for s in sol.stages]}")  # fmt: skip
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
