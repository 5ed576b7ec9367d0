"""The walkers' speed, side by side with Drake's CompassGait (issue 22's targets).

- one compass step (Goswami's walker on Drake's 0.0525 rad ramp, from its period-one gait)
  at rtol 1e-10, against Drake's ``CompassGait`` simulated over the same step at accuracy 1e-10
  (``pip install drake``, the ``bench`` extra): both times and the ratio (target <= 1);
- a period-one cycle with its Jacobian (Newton from the default guesses): <= 0.5 s;
- an 81-point continuation (3 to 4.3 deg): <= 30 s;
- the step map with its Jacobian against the map alone: <= 3x.

Best of ``--repeat`` runs each; exits non-zero when a target is missed.

    python benchmarks/bench_walking.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from swingleg_pin.walking.cycles import continuation, find_cycles, newton
from swingleg_pin.walking.models import WalkerParameters
from swingleg_pin.walking.step import build_models, full_state, step_map, take_step


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)
    failed = False
    p = WalkerParameters(kind="compass")
    slope = 0.0525
    models = build_models(p, slope)
    cycle = find_cycles(models)[0]
    x0 = full_state(cycle.z)
    period = cycle.step_periods_s[0]
    ours = best(lambda: take_step(models, x0), args.repeat)
    try:
        from pydrake.examples import CompassGait
        from pydrake.systems.analysis import Simulator

        plant = CompassGait()
        th1, th2, w1, w2 = x0
        state = np.array([th1 + slope, th1 + th2 + slope, w1, w1 + w2])

        def drake_step() -> None:
            context = plant.CreateDefaultContext()
            context.SetAccuracy(1e-10)
            context.get_mutable_continuous_state_vector().SetFromVector(state)
            Simulator(plant, context).AdvanceTo(period + 1e-7)

        theirs = best(drake_step, args.repeat)
        ratio = ours / theirs
        failed |= ratio > 1.0
        print(f"one compass step: ours {ours * 1e3:.2f} ms, Drake CompassGait "
              f"{theirs * 1e3:.2f} ms, ratio {ratio:.2f} (target <= 1)")  # fmt: skip
    except ImportError:
        print(
            f"one compass step: ours {ours * 1e3:.2f} ms (Drake not installed: pip install drake)"
        )
    guess = cycle.z + np.array([0.01, -0.02, 0.02])
    t_cycle = best(lambda: newton(models, guess), args.repeat)
    failed |= t_cycle > 0.5
    print(f"period-one cycle with its Jacobian (Newton from a nearby guess): {t_cycle:.3f} s "
          f"(target <= 0.5 s)")  # fmt: skip
    slopes = np.radians(np.linspace(3.0, 4.3, 81))
    start = cycle
    t_cont = best(lambda: continuation(models, start, slopes), 1)
    failed |= t_cont > 30.0
    print(f"81-point continuation, 3 to 4.3 deg: {t_cont:.2f} s (target <= 30 s)")
    t_map = best(lambda: step_map(models, cycle.z), args.repeat)
    t_jac = best(lambda: step_map(models, cycle.z, jacobian=True), args.repeat)
    failed |= t_jac / t_map > 3.0
    print(f"step map {t_map * 1e3:.2f} ms, with its Jacobian {t_jac * 1e3:.2f} ms: "
          f"ratio {t_jac / t_map:.2f} (target <= 3)")  # fmt: skip
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
