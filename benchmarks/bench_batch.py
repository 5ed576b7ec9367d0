"""Batched throughput: ``simulate_batch`` against a loop of scalar ``simulate`` calls (issue 13).

Three sets of 1000 members, every member with its own parameters:

* ``compensated``: one stride (1.0-1.2 s) of Case A with the r = 1e6 stop,
  computed torque with impact compensation; stop k 20-80 N m/rad, c 1.2-3.6
  N m s/rad, stop at 0-6 deg of knee flexion, gains 20-40 rad/s;
* ``uncompensated``: the same without impact compensation;
* ``passive``: 2 s swings of the fixed leg from rest into the stop, from
  absolute angles around (0.3, -0.6) rad, each with its own stop k and c.

The batch runs all 1000 members (on one thread, then on two); the scalar
loop runs every 10th member (100), in windows of 20: runs per second are
compared, the best window of the loop against the best of ``--repeat`` batch
runs, side by side in one run. Each sampled member's batch result is checked
against its scalar run (largest angle difference). Target: batch >= 10x the
loop's runs per second on one thread; the gain from two threads is reported.
Each set also reports its floor: the time per member of Pinocchio's batched
calls alone (``abaInParallel``, and ``rneaInParallel`` for a computed-torque
controller, at every right-hand side the member needed; one RNEA per output
sample for the motor torque), measured on 1000 columns at a time, against the
time per member a 10x ratio allows.
A set of consensus runs (per-step gains computed member by member, see
docs/batch.md) is measured too, without a target.

    python benchmarks/bench_batch.py [--members 1000] [--repeat 2]
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np

from swingleg_pin.control import ComputedTorque, TrackingGains
from swingleg_pin.conventions import stop_angle_from_flexion_deg
from swingleg_pin.experiments.consensus import (
    ConsensusSetup,
    run_consensus,
    run_consensus_batch,
)
from swingleg_pin.forces import SelfImpactParameters
from swingleg_pin.models.leg_layers import with_knee_stop
from swingleg_pin.models.loader import load_leg
from swingleg_pin.pools import ModelPools
from swingleg_pin.reference import gait_reference
from swingleg_pin.simulation import BatchMember, simulate, simulate_batch

TARGET = 10.0
SAMPLE_EVERY = 10
WINDOW = 20


def random_stop(rng: np.random.Generator) -> SelfImpactParameters:
    """A stop with k in 20-80 N m/rad and c in 1.2-3.6 N m s/rad."""
    return SelfImpactParameters(
        stiffness=float(rng.uniform(20, 80)), damping=float(rng.uniform(1.2, 3.6))
    )


def tracking_members(n: int, compensate: bool, rng: np.random.Generator) -> list[BatchMember]:
    leg = load_leg("fixed")
    members = []
    for _ in range(n):
        params = random_stop(rng)
        plant = with_knee_stop(leg, params, stop_angle_from_flexion_deg(float(rng.uniform(0, 6))))
        stride = float(rng.uniform(1.0, 1.2))
        ref = gait_reference(plant, stride_s=stride)
        gains = TrackingGains.from_frequency(2, float(rng.uniform(20.0, 40.0)))
        ctl = ComputedTorque(plant, ref, gains, compensate_impact=compensate)
        members.append(BatchMember(plant, ctl, stride, ref))
    return members


def passive_members(n: int, rng: np.random.Generator) -> list[BatchMember]:
    leg = load_leg("fixed")
    members = []
    for _ in range(n):
        plant = with_knee_stop(leg, random_stop(rng), 0.0)
        theta0 = np.array([0.3, -0.6]) + rng.uniform(-0.1, 0.1, 2)
        members.append(BatchMember(plant, None, 2.0, q0=leg.from_absolute(theta0), v0=np.zeros(2)))
    return members


def scalar(member: BatchMember):
    return simulate(
        member.plant,
        member.controller,
        member.duration,
        member.reference,
        member.q0,
        member.v0,
        member.options,
        None,
        member.control_period,
    )


def per_column_us(members: list[BatchMember], samples: int) -> tuple[float, float]:
    """Best-of-5 cost per column (us) of ``abaInParallel`` and ``rneaInParallel``
    (one thread) on ``samples`` columns of random states of the first member's model."""
    pools = ModelPools([members[0].plant.model])
    rng = np.random.default_rng(0)
    q, v, x = (rng.uniform(-1, 1, (samples, pools.nv)) for _ in range(3))
    rows = np.arange(samples)
    costs = []
    for call in (pools.aba, pools.rnea):
        best = math.inf
        for _ in range(5):
            start = time.perf_counter()
            call(rows, q, v, x)
            best = min(best, time.perf_counter() - start)
        costs.append(1e6 * best / samples)
    return costs[0], costs[1]


def pinocchio_floor(members: list[BatchMember], batch) -> tuple[float, str]:
    """Milliseconds per member that Pinocchio's batched calls alone take in this set."""
    aba, rnea = per_column_us(members, 1000)
    _, rnea_outputs = per_column_us(members, 100_000)
    results = [r for r in batch.outcomes if hasattr(r, "stats")]
    rhs = float(np.mean([r.stats["rhs_evaluations"] for r in results]))
    samples = float(np.mean([r.t.size for r in results]))
    controlled = members[0].controller is not None
    stage = aba + (rnea if controlled else 0.0)
    floor = 1e-3 * (rhs * stage + (samples * rnea_outputs if controlled else 0.0))
    parts = f"{rhs:.0f} right-hand sides x {stage:.2f} us"
    if controlled:
        parts += f" + {samples:.0f} output torques x {rnea_outputs:.2f} us"
    return floor, parts


def measure(name: str, members: list[BatchMember], repeat: int) -> tuple[float, str]:
    sample = members[::SAMPLE_EVERY]
    # scalar loop, in windows
    rates, scalar_results = [], []
    for w in range(0, len(sample), WINDOW):
        chunk = sample[w : w + WINDOW]
        start = time.perf_counter()
        scalar_results += [scalar(m) for m in chunk]
        rates.append(len(chunk) / (time.perf_counter() - start))
    loop_rate = max(rates)
    batch_rate, batch = 0.0, None
    for _ in range(repeat):
        start = time.perf_counter()
        batch = simulate_batch(members, threads=1)
        batch_rate = max(batch_rate, len(members) / (time.perf_counter() - start))
    start = time.perf_counter()
    simulate_batch(members, threads=2)
    two = len(members) / (time.perf_counter() - start)
    assert batch is not None
    failed = batch.failed
    worst = max(
        float(np.abs(batch.result(j * SAMPLE_EVERY).q - s.q).max())
        for j, s in enumerate(scalar_results)
    )
    ratio = batch_rate / loop_rate
    floor, parts = pinocchio_floor(members, batch)
    allowed = 1e3 / (TARGET * loop_rate)
    engaged = sum(bool(r.activations) for r in batch.outcomes if hasattr(r, "activations"))
    report = (
        f"{name}: {len(members)} members ({engaged} engage the stop, {len(failed)} failed)\n"
        f"  scalar loop: {loop_rate:.1f} runs/s (best window of {WINDOW}, "
        f"{len(sample)} sampled members)\n"
        f"  batch, 1 thread: {batch_rate:.1f} runs/s ({ratio:.1f}x); "
        f"2 threads: {two:.1f} runs/s ({two / batch_rate:.2f}x the 1-thread batch)\n"
        f"  largest |q_batch - q_scalar| over the sampled members: {worst:.1e} rad\n"
        f"  floor: Pinocchio's batched calls alone {floor:.3f} ms a member ({parts}); "
        f"{TARGET:g}x the loop allows {allowed:.3f} ms a member, the batch takes "
        f"{1e3 / batch_rate:.3f} ms"
    )
    return ratio, report


def consensus(n: int) -> str:
    setups = [
        ConsensusSetup(mode="relinearize", alpha=float(a), duration=1.0)
        for a in np.linspace(1.0, 4.0, n)
    ]
    start = time.perf_counter()
    for s in setups[: max(1, n // 4)]:
        run_consensus(s)
    loop_rate = max(1, n // 4) / (time.perf_counter() - start)
    start = time.perf_counter()
    run_consensus_batch(setups)
    batch_rate = n / (time.perf_counter() - start)
    return (
        f"consensus (relinearize, inverted leg, 1 s, {n} members; gains member by member): "
        f"loop {loop_rate:.2f} runs/s, batch {batch_rate:.2f} runs/s "
        f"({batch_rate / loop_rate:.2f}x, no target)"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--members", type=int, default=1000)
    parser.add_argument("--repeat", type=int, default=2, help="batch runs (best of)")
    parser.add_argument("--consensus", type=int, default=40, help="consensus members")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(13)
    sets = {
        "compensated tracking": tracking_members(args.members, True, rng),
        "uncompensated tracking": tracking_members(args.members, False, rng),
        "passive swings into the stop": passive_members(args.members, rng),
    }
    missed = []
    for name, members in sets.items():
        ratio, report = measure(name, members, args.repeat)
        ok = ratio >= TARGET and math.isfinite(ratio)
        print(report + f"\n  target >= {TARGET:g}x: {'met' if ok else 'MISSED'}", flush=True)
        if not ok:
            missed.append(name)
    if args.consensus:
        print(consensus(args.consensus))
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
