"""The powered walkers' speed (issue 29's targets), measured side by side in one run.

- Kuo's powered simplest walker on level ground (P = 0.06): a cycle with its Jacobian by
  Newton from a nearby guess (the gait moved by 1e-3), for scale;
- the actuated biped (computed torque, push-off 0.3, level ground): one closed-loop step, the
  same step with its variational equations, the passive knee-stop walker's step beside them,
  and a closed-loop cycle with its Jacobian from a nearby guess (``cycles.find_gait``:
  Newton on the coarse copy, then polished): target <= 1 s;
- one cell of a consensus gain map (``kind = "walk"``, ``model = "biped"``: the gait, its
  sensitivity norm, a 10-step walk), and the 20 x 20 map it implies on 2 cores
  (400 cells x the cell / 2; the map itself would take hours): target <= 5 min;
- the cycle and the cell again with the normal gait's swing as the targets (``reference =
  "normal"``, push-off 0.6, on both clocks): the swing knee stays off its stop there.

Best of ``--repeat`` runs each (cells once); exits non-zero when a target is missed.

    python benchmarks/bench_biped.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import math
import time
from typing import Any

import numpy as np

from swingleg_pin.walking.biped import BipedParameters, BipedWalker, passive_reference
from swingleg_pin.walking.cycles import find_gait, newton
from swingleg_pin.walking.knee_stop import KneeStopWalker
from swingleg_pin.walking.kneed import KneedParameters
from swingleg_pin.walking.powered import PoweredParameters
from swingleg_pin.walking.run import WalkCell, run_walk_cell
from swingleg_pin.walking.walker import section_state
from swingleg_pin.walking.walkers import models_for


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def cycle_target(label: str, seconds: float) -> bool:
    """Print a closed-loop cycle's time against the 1 s target; whether it is met."""
    ok = seconds <= 1.0
    print(f"{label}: closed-loop cycle + Jacobian from a nearby guess {seconds:.2f} s "
          f"(target <= 1 s: {'met' if ok else 'missed'})")  # fmt: skip
    return ok


def gain_map_cell(label: str, **cell: Any) -> bool:
    """Time one consensus gain-map cell on level ground (``cell``: its other keys, a 10-step
    walk), print the 20 x 20 map it implies on 2 cores against 5 min; whether it is met."""
    start = time.perf_counter()
    row = run_walk_cell(WalkCell(model="biped", controller="consensus", slope_deg=0.0,
                                 steps=10, **cell)).row()
    seconds = time.perf_counter() - start
    implied = 400 * seconds / 2
    ok = implied <= 300.0
    print(f"{label}, one consensus gain-map cell ({row['outcome']}, |lambda| "
          f"{row['max_abs_multiplier']}): {seconds:.1f} s; a 20 x 20 map on 2 cores: "
          f"{implied / 60:.0f} min (target <= 5 min: {'met' if ok else 'missed'})")  # fmt: skip
    return ok


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    failed = False

    kuo = models_for(PoweredParameters(push_off=0.06), 0.0)
    gait = newton(kuo, kuo.starting_guesses()[0]) or newton(kuo, np.array([-0.24, 0.78, -0.09]))
    assert gait is not None
    near = gait.z + 1e-3
    t_kuo = best(lambda: newton(kuo, near), args.repeat)
    print(f"Kuo's walker, cycle + Jacobian from a nearby guess: {t_kuo:.3f} s")

    slope = math.radians(2.3)
    reference = passive_reference(KneedParameters(knee="stop"), slope)
    biped = BipedWalker(BipedParameters(push_off=0.3), 0.0, reference=reference)
    cycle = newton(biped, np.array(reference.gait))
    assert cycle is not None
    x0 = section_state(biped, cycle.z)
    passive = KneeStopWalker(KneedParameters(knee="stop"), slope)
    t_passive = best(lambda: passive.step(section_state(passive, np.array(reference.gait))),
                     args.repeat)  # fmt: skip
    t_step = best(lambda: biped.step(x0), args.repeat)
    t_var = best(lambda: biped.step(x0, variational=True), args.repeat)
    t_cycle = best(lambda: find_gait(biped, cycle.z + 1e-3), args.repeat)
    print(f"passive knee-stop step: {t_passive:.3f} s; closed-loop step {t_step:.3f} s "
          f"({t_step / t_passive:.1f}x), with variational equations {t_var:.3f} s")  # fmt: skip
    failed |= not cycle_target("passive reference", t_cycle)
    failed |= not gain_map_cell("passive reference", push_off=0.3)

    # the same on the normal gait's swing (the knee stays off its stop: no stiff phase)
    for clock in ("phase", "time"):
        walker = BipedWalker(BipedParameters(push_off=0.6, reference="normal", clock=clock), 0.0)
        gait = find_gait(walker, walker.starting_guesses()[0])
        assert gait is not None
        t_gait = best(lambda w=walker, g=gait: find_gait(w, g.z + 1e-3), args.repeat)
        failed |= not cycle_target(f"normal-gait reference, {clock} clock", t_gait)
    failed |= not gain_map_cell("normal-gait reference", push_off=0.6, beta=1000.0,
                                reference="normal")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
