"""Single runs against MuJoCo's RK4 at equal accuracy (issue 13).

Two passive runs of the fixed leg (Case A), from rest at absolute angles:

* a free swing: the stop layer removed (a plain double pendulum), theta0 =
  (0.6, 0.2), 2 s, accuracy 1e-8 rad. Target: our ``simulate`` at least as
  fast as MuJoCo (ratio >= 1).
* a swing into the stop (Table 1's k, c, r = 1e6), theta0 = (0.3, -0.6), 2 s,
  accuracy 1e-5 rad. Target: >= 100x faster than MuJoCo.

MuJoCo's model is built from our URDF's numbers (masses, centres of mass,
inertias, joint placements and axes, read from the Pinocchio model); the stop
torque enters through ``mjcb_passive`` (a Python callback, evaluated at each
RK4 stage: the same law as our layer). Its accuracy is the largest angle error
at 20 instants (every 0.1 s) against a tight-tolerance run of ours (rtol
1e-13); the model's agreement is checked first (MuJoCo at a tiny step against
that reference). The coarsest MuJoCo step reaching the accuracy is found by
doubling the step count, then bisection; our loosest tolerance reaching it at
the same 20 instants is timed (``method="auto"``, outputs at those
instants as MuJoCo's; the time with a 1 ms output grid is reported too). Both
timings are the best of ``--repeat``
windows, side by side in one run. MuJoCo steps by ``mj_step`` in a Python loop
(``mujoco.rollout``, stepping in C, measured no faster here).

    pip install ".[bench]"          # MuJoCo
    python benchmarks/bench_mujoco.py [--repeat 5]

Exits 0 when both targets are met, 1 on a miss, and 0 with a message when
MuJoCo is not installed.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import replace

import numpy as np

from swingleg_pin.leg import Leg
from swingleg_pin.models.loader import load_leg
from swingleg_pin.simulation import IntegratorOptions, simulate

DURATION = 2.0
CHECK_TIMES = np.arange(1, 21) * 0.1  # s
TOLERANCES = tuple(float(f"{x:.1g}") for x in np.logspace(-4, -11, 29))  # 4 a decade
CASES = {
    # name: (stop, theta0 absolute (rad), accuracy (rad), target ratio)
    "free swing": (False, (0.6, 0.2), 1e-8, 1.0),
    "swing into the stop": (True, (0.3, -0.6), 1e-5, 100.0),
}


def mjcf(leg: Leg) -> str:
    """A MuJoCo model of a chain of revolute joints, from the Pinocchio model's numbers."""
    model = leg.model
    lines = [
        '<mujoco model="swingleg">',
        '  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81"/>',
        "  <worldbody>",
    ]
    depth = 0
    for j in range(1, model.njoints):
        placement, inertia = model.jointPlacements[j], model.inertias[j]
        axis = _axis(model.joints[j])
        pos = " ".join(f"{x:.17g}" for x in placement.translation)
        com = " ".join(f"{x:.17g}" for x in inertia.lever)
        inertia_matrix = inertia.inertia
        # MuJoCo wants positive principal inertias: a rod's zero axial one gets 1e-12
        full = " ".join(
            f"{x:.17g}"
            for x in (
                max(inertia_matrix[0, 0], 1e-12),
                max(inertia_matrix[1, 1], 1e-12),
                max(inertia_matrix[2, 2], 1e-12),
                inertia_matrix[0, 1],
                inertia_matrix[0, 2],
                inertia_matrix[1, 2],
            )
        )
        ax = " ".join(f"{x:.17g}" for x in axis)
        pad = "    " + "  " * depth
        lines += [
            f'{pad}<body name="b{j}" pos="{pos}">',
            f'{pad}  <joint name="{model.names[j]}" type="hinge" axis="{ax}" damping="0"/>',
            f'{pad}  <inertial pos="{com}" mass="{inertia.mass:.17g}" fullinertia="{full}"/>',
        ]
        depth += 1
    for d in reversed(range(depth)):
        lines.append("    " + "  " * d + "</body>")
    lines += ["  </worldbody>", "</mujoco>"]
    return "\n".join(lines)


def _axis(joint) -> np.ndarray:
    """A revolute joint's axis in its frame."""
    names = {"JointModelRX": (1, 0, 0), "JointModelRY": (0, 1, 0), "JointModelRZ": (0, 0, 1)}
    if joint.shortname() in names:
        return np.array(names[joint.shortname()], dtype=float)
    return np.asarray(joint.extract().axis, dtype=float)  # JointModelRevoluteUnaligned


def mujoco_run(mj, model, data, theta_q0: np.ndarray, n: int) -> np.ndarray:
    """Angles at CHECK_TIMES of an n-step RK4 run (n a multiple of 20)."""
    model.opt.timestep = DURATION / n
    mj.mj_resetData(model, data)
    data.qpos[:] = theta_q0
    every = n // CHECK_TIMES.size
    out = np.empty((CHECK_TIMES.size, model.nq))
    k = 0
    for i in range(1, n + 1):
        mj.mj_step(model, data)
        if i % every == 0:
            out[k] = data.qpos
            k += 1
    return out


def best_time(fn, repeat: int) -> float:
    best = math.inf
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def run_case(mj, name: str, stop: bool, theta0, accuracy: float, repeat: int) -> tuple[float, str]:
    leg = load_leg("fixed")
    plant = leg if stop else replace(leg, layers=[])
    q0 = leg.from_absolute(np.array(theta0))
    v0 = np.zeros(2)
    tight = IntegratorOptions(rtol=1e-13, atol=1e-15, max_step=0.01)
    reference = simulate(plant, None, DURATION, q0=q0, v0=v0, options=tight)
    ref_checks = reference.q[np.rint(CHECK_TIMES / 1e-3).astype(int)]

    model = mj.MjModel.from_xml_string(mjcf(plant))
    data = mj.MjData(model)
    if stop:
        stop_layer = plant.stop
        assert stop_layer is not None

        def passive(m, d) -> None:
            qv, vv = np.array(d.qpos), np.array(d.qvel)
            d.qfrc_passive[:] += stop_layer.torque(qv, vv)

        mj.set_mjcb_passive(passive)
    else:
        mj.set_mjcb_passive(None)
    try:
        fine = mujoco_run(mj, model, data, q0, 20 * 2**12 if not stop else 20 * 2**14)
        agreement = float(np.abs(fine - ref_checks).max())

        def error(n: int) -> float:
            return float(np.abs(mujoco_run(mj, model, data, q0, n) - ref_checks).max())

        n = 20
        while not error(n) <= accuracy:  # NaN (an unstable step) is a miss too
            n *= 2
            if n > 20 * 2**17:
                raise RuntimeError(f"{name}: MuJoCo does not reach {accuracy:g} rad")
        lo, hi = n // 2, n
        while hi - lo > 20 * max(1, hi // 400):  # to about 5 %
            mid = (lo + hi) // 40 * 20
            if error(mid) <= accuracy:  # False for NaN
                hi = mid
            else:
                lo = mid
        steps = hi
        t_mj = best_time(lambda: mujoco_run(mj, model, data, q0, steps), repeat)
    finally:
        mj.set_mjcb_passive(None)

    # ours: the loosest tolerance (method "auto") whose states at the same instants are
    # as accurate, output on those instants as MuJoCo's are; also on a 1 ms grid
    checks = np.rint(CHECK_TIMES / 0.1).astype(int)
    chosen = None
    for tol in TOLERANCES:
        opts = IntegratorOptions(rtol=tol, atol=tol * 1e-2, method="auto", output_dt=0.1)
        run = simulate(plant, None, DURATION, q0=q0, v0=v0, options=opts)
        if np.abs(run.q[checks] - ref_checks).max() <= accuracy:
            chosen = opts
            rhs = run.stats["rhs_evaluations"]
            method = run.stats["method"]
            break
    if chosen is None:
        raise RuntimeError(f"{name}: simulate does not reach {accuracy:g} rad")
    t_ours = best_time(
        lambda: simulate(plant, None, DURATION, q0=q0, v0=v0, options=chosen), repeat
    )
    grid_opts = replace(chosen, output_dt=1e-3)
    grid_run = simulate(plant, None, DURATION, q0=q0, v0=v0, options=grid_opts)
    grid_error = float(np.abs(grid_run.q - reference.q).max())
    t_grid = best_time(
        lambda: simulate(plant, None, DURATION, q0=q0, v0=v0, options=grid_opts), repeat
    )
    ratio = t_mj / t_ours
    report = (
        f"{name}: accuracy {accuracy:g} rad\n"
        f"  MuJoCo RK4: {steps} steps (dt {DURATION / steps:.3g} s) in {t_mj * 1e3:.2f} ms "
        f"(model agreement at a tiny step: {agreement:.1e} rad"
        f"{'; stop via mjcb_passive' if stop else ''})\n"
        f"  simulate: rtol {chosen.rtol:g}, {rhs} right-hand sides, {method}, "
        f"in {t_ours * 1e3:.2f} ms (on a 1 ms output grid: {t_grid * 1e3:.2f} ms, "
        f"error {grid_error:.1e} rad)\n"
        f"  ratio MuJoCo / ours: {ratio:.1f}x"
    )
    return ratio, report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=5, help="timing windows (best of)")
    args = parser.parse_args(argv)
    try:
        import mujoco
    except ImportError:
        print("MuJoCo is not installed (pip install '.[bench]'): benchmark skipped")
        return 0
    print(f"MuJoCo {mujoco.__version__}")
    missed = []
    for name, (stop, theta0, accuracy, target) in CASES.items():
        ratio, report = run_case(mujoco, name, stop, theta0, accuracy, args.repeat)
        ok = ratio >= target
        print(report + f" (target >= {target:g}x: {'met' if ok else 'MISSED'})")
        if not ok:
            missed.append(name)
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
