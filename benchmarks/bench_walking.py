"""The walkers' speed, side by side with Drake's CompassGait (issue 28's targets).

- one compass step (Goswami's walker on Drake's 0.0525 rad ramp, from its period-one gait)
  at rtol 1e-10, against Drake's ``CompassGait`` over the same step at accuracy 1e-10
  (``pip install drake``, the ``bench`` extra), timed in alternating windows: both times,
  both errors against a step at rtol 1e-13, and the ratio (target <= 1);
- a period-one cycle with its Jacobian (Newton from a nearby guess): <= 0.05 s;
- ``swingleg walk --model compass --slope-deg 1 --continue-to-deg 5 --points 81`` (the
  continuation, its stability boundary and period-two branch, figures and replay), the
  whole command as a user runs it: <= 10 s;
- the step map with its Jacobian against the map alone: <= 2x;
- one step of 10^4 compass walkers (the gait perturbed) in lockstep
  (:meth:`~swingleg_pin.walking.step.StraightLegWalker.step_batch`, 2 threads, rtol 1e-6)
  against Drake stepping them one by one (estimated from 200 of them): >= 20x;
- a 200 x 200 basin of the compass at 3 deg (``--basin --grid 200``, 2 threads): <= 60 s.

Best of ``--repeat`` runs each; exits non-zero when a target is missed.

    python benchmarks/bench_walking.py [--repeat 7]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time

import numpy as np

from swingleg_pin.walking.cycles import find_cycles, newton
from swingleg_pin.walking.models import WalkerParameters
from swingleg_pin.walking.step import build_models, full_state, step_map


def best(fn, repeat: int, number: int = 1) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - start) / number)
    return min(times)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args(argv)
    failed = False
    p = WalkerParameters(kind="compass")
    slope = 0.0525
    models = build_models(p, slope)
    cycle = find_cycles(models)[0]
    x0 = full_state(cycle.z)
    period = cycle.step_periods_s[0]
    at_1e10 = build_models(p, slope, tolerance=(1e-10, 1e-12))
    # accuracy at mid-step (dense samples on a common 2 ms grid), against rtol 1e-13
    tight = build_models(p, slope, tolerance=(1e-13, 1e-14)).step(x0, dense=True)
    mid = int(np.searchsorted(tight.t, 0.5 * period))
    t_mid, x_mid = float(tight.t[mid]), tight.x[mid]
    ours_err = float(np.max(np.abs(at_1e10.step(x0, dense=True).x[mid] - x_mid)))
    try:
        from pydrake.examples import CompassGait
        from pydrake.systems.analysis import Simulator

        plant = CompassGait()
        th1, th2, w1, w2 = x0
        state = np.array([th1 + slope, th1 + th2 + slope, w1, w1 + w2])

        def drake_step(until: float = period + 1e-7) -> np.ndarray:
            context = plant.CreateDefaultContext()
            context.SetAccuracy(1e-10)
            context.get_mutable_continuous_state_vector().SetFromVector(state)
            Simulator(plant, context).AdvanceTo(until)
            return np.array(context.get_continuous_state_vector().CopyToVector())

        def state_of_drake(x: np.ndarray) -> None:  # one step from our state x, in Drake
            context = plant.CreateDefaultContext()
            context.SetAccuracy(1e-10)
            t1, t2, r1, r2 = x
            context.get_mutable_continuous_state_vector().SetFromVector(
                np.array([t1 + slope, t1 + t2 + slope, r1, r1 + r2]))
            Simulator(plant, context).AdvanceTo(period + 1e-7)

        # Drake's state at mid-step in our coordinates: theta1 = a1 - slope, theta2 = a2 - a1
        d = drake_step(t_mid)
        drake_x = np.array([d[0] - slope, d[1] - d[0], d[2], d[3] - d[2]])
        drake_err = float(np.max(np.abs(drake_x - x_mid)))
        ours_t, theirs_t = [], []
        for _ in range(args.repeat):  # alternating windows: both see the same machine
            ours_t.append(best(lambda: at_1e10.step(x0), 1, 10))
            theirs_t.append(best(drake_step, 1, 10))  # the whole step, its impact included
        ours, theirs = min(ours_t), min(theirs_t)
        ratio = ours / theirs
        failed |= ratio > 1.0
        print(f"one compass step at rtol 1e-10: ours {ours * 1e3:.2f} ms, Drake CompassGait "
              f"{theirs * 1e3:.2f} ms, ratio {ratio:.2f} (target <= 1); error at mid-step: ours "
              f"{ours_err:.1e}, Drake's {drake_err:.1e} rad or rad/s")  # fmt: skip
    except ImportError:
        state_of_drake = None
        ours = best(lambda: at_1e10.step(x0), args.repeat, 10)
        print(f"one compass step at rtol 1e-10: ours {ours * 1e3:.2f} ms (error at mid-step "
              f"{ours_err:.1e}); Drake not installed (pip install drake)")  # fmt: skip
    guess = cycle.z + np.array([0.01, -0.02, 0.02])
    t_cycle = best(lambda: newton(models, guess), args.repeat)
    failed |= t_cycle > 0.05
    print(f"period-one cycle with its Jacobian (Newton from a nearby guess): {t_cycle:.3f} s "
          f"(target <= 0.05 s)")  # fmt: skip
    with tempfile.TemporaryDirectory() as out:
        command = ["swingleg", "walk", "--model", "compass", "--slope-deg", "1",
                   "--continue-to-deg", "5", "--points", "81", "--out", out]  # fmt: skip
        start = time.perf_counter()
        subprocess.run(command, check=True, capture_output=True)
        t_command = time.perf_counter() - start
    failed |= t_command > 10.0
    print(f"{' '.join(command[:-2])}: {t_command:.2f} s in all (target <= 10 s)")
    t_map, t_jac = [], []
    for _ in range(args.repeat):
        t_map.append(best(lambda: step_map(models, cycle.z), 1, 5))
        t_jac.append(best(lambda: step_map(models, cycle.z, jacobian=True), 1, 5))
    ratio = min(t_jac) / min(t_map)
    failed |= ratio > 2.0
    print(f"step map {min(t_map) * 1e3:.2f} ms, with its Jacobian {min(t_jac) * 1e3:.2f} ms: "
          f"ratio {ratio:.2f} (target <= 2)")  # fmt: skip
    failed |= batch_and_basin(models, cycle, x0, slope, state_of_drake)
    return 1 if failed else 0


def batch_and_basin(models, cycle, x0, slope, drake) -> bool:
    """The batched step against Drake one by one, and the 200 x 200 basin; True if missed."""
    from swingleg_pin.walking.basin import BasinSpec, basin

    failed = False
    rng = np.random.default_rng(0)
    Z = cycle.z + rng.normal(scale=[0.002, 0.02, 0.05], size=(10_000, 3))
    X = Z @ models.embedding.T
    start = time.perf_counter()
    models.step_batch(X, threads=2, rtol=1e-6, atol=1e-8)
    t_batch = time.perf_counter() - start
    if drake is not None:
        start = time.perf_counter()
        for x in X[:200]:
            drake(x)
        t_drake = (time.perf_counter() - start) / 200 * len(X)
        ratio = t_drake / t_batch
        failed |= ratio < 20.0
        print(f"one step of 10^4 compass walkers: lockstep {t_batch:.2f} s, Drake one by one "
              f"{t_drake:.2f} s (from 200): {ratio:.1f}x (target >= 20x)")  # fmt: skip
    else:
        print(f"one step of 10^4 compass walkers: lockstep {t_batch:.2f} s (Drake not installed)")
    walker = models.on_slope(np.radians(3.0))
    gait = find_cycles(walker)[0]
    start = time.perf_counter()
    result = basin(walker, gait.z, BasinSpec(grid=200), threads=2)
    t_basin = time.perf_counter() - start
    failed |= t_basin > 60.0
    share = 100 * result.area_fraction
    print(f"200 x 200 basin of the compass at 3 deg: {t_basin:.1f} s, {share:.2f} % converge "
          "(target <= 60 s)")  # fmt: skip
    return failed


if __name__ == "__main__":
    sys.exit(main())
