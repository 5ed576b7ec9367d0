"""One stride of seed 000's Case A with r = 1e6: our simulator against fixed-step RK4.

For each controller (with impact compensation, and without it so the stop is a
disturbance), the benchmark

1. makes a tight-tolerance reference run (rtol 1e-13);
2. picks the loosest tolerance of our simulator whose angles agree with the
   reference to 1e-8 rad on the whole 1 ms output grid, and times it;
3. finds the coarsest step of a classic fixed-step RK4 (in the plant's own
   state coordinates, as general-purpose simulators step) that reaches the
   same accuracy (doubling the number of steps, then bisection; compared with
   a tight run sampled at the RK4 steps), and times that, in the same run.

Targets (issue 3): with compensation >= 50x faster than real time, without it
>= 20x, and in both >= 10x faster than RK4 at equal accuracy.

    python benchmarks/bench_tracking.py [--repeat 5] [--rk4-budget 120]
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import replace

import numpy as np

from swingleg_pin.control import ComputedTorque, TrackingGains
from swingleg_pin.models.loader import load_leg
from swingleg_pin.reference import gait_reference
from swingleg_pin.simulation import IntegratorOptions, simulate

ACCURACY = 1e-8  # rad
STRIDE = 1.1  # s
TOLERANCES = (1e-5, 3e-6, 1e-6, 3e-7, 1e-7, 3e-8, 1e-8, 1e-9)


def rk4(f, y0: np.ndarray, duration: float, h: float, every: int) -> tuple[np.ndarray, int]:
    """Fixed-step RK4 with step ``h``; returns the state every ``every`` steps and f calls."""
    n = int(round(duration / h))
    out = [y0.copy()]
    y = y0.copy()
    for i in range(n):
        t = i * h
        k1 = f(t, y)
        k2 = f(t + h / 2, y + h / 2 * k1)
        k3 = f(t + h / 2, y + h / 2 * k2)
        k4 = f(t + h, y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if (i + 1) % every == 0:
            out.append(y)
    return np.array(out), 4 * n


def best_time(fn, repeat: int):
    best, value = math.inf, None
    for _ in range(repeat):
        start = time.perf_counter()
        value = fn()
        best = min(best, time.perf_counter() - start)
    return best, value


def bench(compensate: bool, repeat: int, rk4_budget: float) -> dict:
    leg = load_leg("fixed", stop_angle=-math.radians(3.0))
    ref = gait_reference(leg)
    ctl = ComputedTorque(leg, ref, TrackingGains.from_frequency(2), compensate_impact=compensate)
    tight = simulate(leg, ctl, STRIDE, ref, options=IntegratorOptions(rtol=1e-13, atol=1e-15))

    ours = None
    for tol in TOLERANCES:
        opts = IntegratorOptions(rtol=tol, atol=tol * 1e-2)
        res = simulate(leg, ctl, STRIDE, ref, options=opts)
        err = float(np.abs(res.q - tight.q).max())
        if err <= ACCURACY:
            walls = [
                simulate(leg, ctl, STRIDE, ref, options=opts).stats["wall_time_s"]
                for _ in range(repeat)
            ]
            ours = {
                "rtol": tol,
                "error": err,
                "wall": min(walls),  # integration only; output post-processing excluded
                "rhs": res.stats["rhs_evaluations"],
                "activations": res.activations,
            }
            break

    def f(t, y):
        q, v = y[:2], y[2:]
        return np.concatenate((v, leg.forward_dynamics(q, v, ctl(t, q, v))))

    qd, vd, _ = ref.evaluate(0.0)
    y0 = np.concatenate((qd, vd))
    # the reference is sampled on RK4's own grid, up to millions of points
    opts_tight = IntegratorOptions(rtol=1e-13, atol=1e-15, max_samples=10**8)

    def rk4_error(steps: int) -> float:
        h = STRIDE / steps
        ref_run = simulate(leg, ctl, STRIDE, ref, options=replace(opts_tight, output_dt=h))
        out, _ = rk4(f, y0, STRIDE, h, 1)
        n = min(len(out), len(ref_run.q))
        return float(np.abs(out[:n, :2] - ref_run.q[:n]).max())

    # coarsest step meeting the accuracy: doubling the step count until it does
    # (within the time budget), then bisection on the number of steps
    lo, hi = 0, 275  # steps: 4 ms
    err_hi = rk4_error(hi)
    while err_hi > ACCURACY:
        start = time.perf_counter()
        lo, hi = hi, 2 * hi
        err_hi = rk4_error(hi)
        if 2.5 * (time.perf_counter() - start) > rk4_budget:
            break
    reached = err_hi <= ACCURACY
    if reached:
        while hi - lo > max(1, hi // 50):
            mid = (lo + hi) // 2
            if rk4_error(mid) <= ACCURACY:
                hi = mid
            else:
                lo = mid
        err_hi = rk4_error(hi)
    walls = []
    for _ in range(repeat if reached and hi < 20000 else 1):
        start = time.perf_counter()
        _, nfev = rk4(f, y0, STRIDE, STRIDE / hi, 1)
        walls.append(time.perf_counter() - start)
    fixed = {"h": STRIDE / hi, "error": err_hi, "wall": min(walls), "rhs": nfev, "reached": reached}
    return {"compensate": compensate, "ours": ours, "rk4": fixed}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument(
        "--rk4-budget", type=float, default=120.0, help="stop refining RK4 beyond this (s)"
    )
    args = parser.parse_args()
    print(f"one stride ({STRIDE} s) of Case A, r = 1e6, stop at 3 deg; accuracy {ACCURACY:g} rad")
    print(
        f"{'controller':<24} {'integrator':<34} {'error (rad)':>11} {'RHS':>9} "
        f"{'wall (ms)':>10} {'x real time':>11}"
    )
    for compensate in (True, False):
        r = bench(compensate, args.repeat, args.rk4_budget)
        label = "impact compensation" if compensate else "no compensation"
        o, k = r["ours"], r["rk4"]
        print(
            f"{label:<24} {'dopri5 + events, rtol ' + format(o['rtol'], 'g'):<34} "
            f"{o['error']:>11.1e} {o['rhs']:>9d} {1e3 * o['wall']:>10.1f} "
            f"{STRIDE / o['wall']:>11.1f}"
        )
        tag = "" if k["reached"] else " (not reached)"
        print(
            f"{'':<24} {'RK4, h = ' + format(k['h'], '.3g') + ' s' + tag:<34} "
            f"{k['error']:>11.1e} {k['rhs']:>9d} {1e3 * k['wall']:>10.1f} "
            f"{STRIDE / k['wall']:>11.1f}"
        )
        bound = "" if k["reached"] else "at least "
        print(
            f"{'':<24} speed-up over RK4 at equal accuracy: {bound}{k['wall'] / o['wall']:.0f}x; "
            f"activations {', '.join(f'{a:.3f}-{b:.3f}' for a, b in o['activations'])} s"
        )


if __name__ == "__main__":
    main()
