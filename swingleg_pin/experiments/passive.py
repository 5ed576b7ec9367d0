"""Passive swings: a leg released from an initial state with zero motor torque.

The swing falls under gravity onto its knee stop (seed 000's self-impact
layer, with its own k, c, r and angle): the run the stop's parameters are
studied on without a controller in the way. The initial state is given in
absolute angles (seed 000's theta, from the downward vertical, rad) and their
rates (rad/s). Only legs with a fixed hip swing passively (a hip origin on
prismatic joints would fall).
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from swingleg_pin.errors import InvalidParameterError, SwingLegError
from swingleg_pin.experiments.legs import KneeStopFields, LegShapeFields, setup_from
from swingleg_pin.experiments.summaries import passive_summary
from swingleg_pin.forces import DEFAULT_STOP
from swingleg_pin.leg import Leg
from swingleg_pin.limits import (
    SHARPNESS_RANGE,
    STOP_DAMPING_RANGE,
    STOP_FLEXION_RANGE_DEG,
    STOP_STIFFNESS_RANGE,
)
from swingleg_pin.models.loader import load_leg
from swingleg_pin.results import Summary, save_simulated_run
from swingleg_pin.simulation.batch import BatchMember, simulate_by_structure
from swingleg_pin.simulation.records import IntegratorOptions, SimulationResult, output_samples
from swingleg_pin.simulation.simulate import simulate
from swingleg_pin.validation import finite, in_range, positive


@dataclass(frozen=True)
class PassiveSetup(LegShapeFields, KneeStopFields):
    """Everything that defines a passive swing.

    Attributes:
        leg: built-in name or URDF path (a fixed hip).
        theta0: initial absolute angles (rad), one per coordinate of the leg.
        thetadot0: their initial rates (rad/s); default zero.
        duration: simulated time (s).
        stop_deg: knee flexion at which the stop engages (deg); ``None`` = the
            leg's own stop (a straight knee).
        sharpness, stop_stiffness, stop_damping, switch: the stop's r (1/rad),
            k (N m/rad), c (N m s/rad) and switch.
        integrator: integration settings.
        hip_joint, knee_joint: the chain of a URDF file or robot leg (``--hip``, ``--knee``).
        subject_height, subject_mass, subject_sex, subject_table: the subject of
            ``leg="anthropometric"`` (:mod:`swingleg_pin.experiments.legs`).
    """

    leg: str = "fixed"
    theta0: tuple[float, ...] = (0.3, -0.6)
    thetadot0: tuple[float, ...] | None = None
    duration: float = 2.0
    stop_deg: float | None = None
    sharpness: float = DEFAULT_STOP.sharpness
    stop_stiffness: float = DEFAULT_STOP.stiffness
    stop_damping: float = DEFAULT_STOP.damping
    switch: Literal["smooth", "exact"] = "smooth"
    integrator: IntegratorOptions = field(default_factory=IntegratorOptions)
    subject_height: float | None = None
    subject_mass: float | None = None
    subject_sex: str = "male"
    subject_table: str = "de_leva"
    hip_joint: str | None = None
    knee_joint: str | None = None

    def __post_init__(self) -> None:
        theta0 = tuple(finite(x, "initial angle theta0 (rad)") for x in self.theta0)
        object.__setattr__(self, "theta0", theta0)
        if self.thetadot0 is not None:
            rates = tuple(finite(x, "initial rate thetadot0 (rad/s)") for x in self.thetadot0)
            if len(rates) != len(theta0):
                raise InvalidParameterError(
                    f"thetadot0 has {len(rates)} entries, theta0 has {len(theta0)}"
                )
            object.__setattr__(self, "thetadot0", rates)
        positive(self.duration, "duration (s)")
        if self.stop_deg is not None:
            in_range(self.stop_deg, STOP_FLEXION_RANGE_DEG, "stop angle (deg of knee flexion)")
        in_range(self.sharpness, SHARPNESS_RANGE, "stop sharpness r (1/rad)")
        in_range(self.stop_stiffness, STOP_STIFFNESS_RANGE, "stop stiffness k (N m/rad)")
        in_range(self.stop_damping, STOP_DAMPING_RANGE, "stop damping c (N m s/rad)")
        if self.switch not in ("smooth", "exact"):
            raise InvalidParameterError(f"switch must be 'smooth' or 'exact', got {self.switch!r}")
        self.shape_options()


@dataclass
class PassiveRun:
    """A finished passive swing."""

    setup: PassiveSetup
    plant: Leg
    result: SimulationResult
    summary: Summary

    def save(self, out_dir: str | os.PathLike[str]) -> dict[str, Path]:
        """Write ``result.npz``, then ``summary.json`` with the setup, into ``out_dir``."""
        options = leg_options(self.setup)
        setup = asdict(self.setup)  # nested settings (the integrator's) as dicts
        return save_simulated_run(
            out_dir, self.result, self.summary, setup, self.setup.leg, options
        )


def save_passive_run(run: PassiveRun, out_dir: str | os.PathLike[str]) -> dict[str, Path]:
    """Write a passive swing's ``result.npz`` and then its ``summary.json`` (``run.save``)."""
    return run.save(out_dir)


def leg_options(setup: PassiveSetup) -> dict[str, Any]:
    """The :func:`load_leg` options of a setup's leg."""
    return setup.stop_options() | setup.shape_options()


@dataclass
class PassivePlan:
    """A passive swing set up: the leg and its initial joint state."""

    setup: PassiveSetup
    plant: Leg
    q0: np.ndarray
    v0: np.ndarray
    started: float

    def member(self) -> BatchMember:
        """The run as a member of :func:`~swingleg_pin.simulation.simulate_batch`."""
        return BatchMember(
            self.plant, None, self.setup.duration, q0=self.q0, v0=self.v0,
            options=self.setup.integrator,
        )  # fmt: skip


def plan_passive(setup: PassiveSetup) -> PassivePlan:
    """Load the leg and map the initial absolute state to joint coordinates."""
    start = time.perf_counter()
    plant = load_leg(setup.leg, **leg_options(setup))
    if plant.joints.hip_x is not None or plant.joints.hip_z is not None:
        raise InvalidParameterError(
            f"leg {setup.leg!r} has hip-origin joints: a passive swing needs a fixed hip"
        )
    if len(setup.theta0) != plant.nv:
        raise InvalidParameterError(
            f"theta0 has {len(setup.theta0)} angles, leg {plant.name!r} has {plant.nv} "
            f"coordinates {list(plant.joints.names)}"
        )
    amap = plant.absolute_map
    q0 = amap.from_absolute(np.array(setup.theta0))
    rates = np.zeros(plant.nv) if setup.thetadot0 is None else np.array(setup.thetadot0)
    v0 = amap.velocity_from_absolute(rates)
    output_samples(setup.duration, setup.integrator)  # refuse before any work
    return PassivePlan(setup, plant, q0, v0, start)


def finish_passive(plan: PassivePlan, result: SimulationResult) -> PassiveRun:
    """The :class:`PassiveRun` of a planned swing and its result, with its summary."""
    plant, setup = plan.plant, plan.setup
    result.stats["total_wall_time_s"] = time.perf_counter() - plan.started
    summary = passive_summary(setup, plant, result)
    return PassiveRun(setup, plant, result, summary)


def run_passive(setup: PassiveSetup | None = None, **kwargs: Any) -> PassiveRun:
    """One passive swing (keywords are :class:`PassiveSetup` fields).

    Example:
        >>> from swingleg_pin.experiments.passive import run_passive
        >>> run = run_passive(theta0=(0.3, -0.6), duration=0.5)
        >>> run.summary["stop"]["engagements"]
        1
    """
    setup = setup or setup_from(PassiveSetup, kwargs)
    plan = plan_passive(setup)
    result = simulate(
        plan.plant, None, setup.duration, q0=plan.q0, v0=plan.v0, options=setup.integrator
    )
    return finish_passive(plan, result)


def run_passive_batch(
    setups: Sequence[PassiveSetup], threads: int = 1
) -> list[PassiveRun | SwingLegError]:
    """Many passive swings simulated together; each entry as :func:`run_passive`'s, or its error."""
    plans: list[PassivePlan | SwingLegError] = []
    for setup in setups:
        try:
            plans.append(plan_passive(setup))
        except SwingLegError as exc:
            plans.append(exc)
    ready = [p for p in plans if isinstance(p, PassivePlan)]
    results = simulate_by_structure([p.member() for p in ready], threads)
    outcomes = {id(p): r for p, r in zip(ready, results, strict=True)}
    out: list[PassiveRun | SwingLegError] = []
    for p in plans:
        if isinstance(p, SwingLegError):
            out.append(p)
            continue
        sim = outcomes[id(p)]
        out.append(sim if isinstance(sim, SwingLegError) else finish_passive(p, sim))
    return out
