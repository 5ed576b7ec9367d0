"""Seed 000's experiment end to end: a swing leg tracking gait by computed torque.

:func:`run_tracking` loads the plant, builds the gait reference and the
controller (with its own, possibly mismatched, model), simulates, and returns
the result with a summary of the metrics. Data only: writing is
:func:`save_tracking_run`, drawing :mod:`swingleg_pin.figures`.

Stop placement. The normal-gait cycle never straightens the knee fully (its
least flexion is 2.1 deg, in terminal swing and in mid-stance), so a stop at a
straight knee would never engage on it. By default the stop is put at 3 deg of
knee flexion (``stop_deg=3``), which makes it engage twice per stride, as the
paper's Fig. 6 shows it engaging once; the measured trial, which hyperextends
to +1.06 deg, engages a stop at a straight knee (``stop_deg=0``).
"""

from __future__ import annotations

import math
import os
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from swingleg_pin.control.computed_torque import (
    DEFAULT_DAMPING_RATIO,
    DEFAULT_NATURAL_FREQUENCY,
    ComputedTorque,
    TrackingGains,
    perturbed_leg,
)
from swingleg_pin.errors import GaitDataError, GaitFitWarning, InvalidParameterError, SwingLegError
from swingleg_pin.experiments.legs import (
    KneeStopFields,
    LegShapeFields,
    case_b_options,
    check_ankle,
    setup_from,
)
from swingleg_pin.experiments.summaries import tracking_summary
from swingleg_pin.forces import DEFAULT_STOP
from swingleg_pin.leg import Leg
from swingleg_pin.limits import (
    DAMPING_RATIO_RANGE,
    NATURAL_FREQUENCY_RANGE,
    RESIDUAL_REFUSE_DEG,
    RESIDUAL_WARN_DEG,
    SHARPNESS_RANGE,
    SPEED_RANGE,
    STOP_DAMPING_RANGE,
    STOP_FLEXION_RANGE_DEG,
    STOP_STIFFNESS_RANGE,
    STRIDE_RANGE_S,
)
from swingleg_pin.models.leg_layers import with_knee_stop
from swingleg_pin.models.loader import load_leg
from swingleg_pin.reference.files import GaitColumns
from swingleg_pin.reference.gait import (
    DEFAULT_SPEED,
    DEFAULT_STRIDE_S,
    ClinicalGait,
    FitReport,
    Follow,
    JointReference,
    MeasuredGait,
    gait_reference,
    load_gait,
)
from swingleg_pin.reference.spline import DEFAULT_SMOOTHING_HZ
from swingleg_pin.results import Summary, TrackingSummary, save_simulated_run
from swingleg_pin.simulation.batch import BatchMember, simulate_batch
from swingleg_pin.simulation.records import IntegratorOptions, SimulationResult, output_samples
from swingleg_pin.simulation.simulate import simulate
from swingleg_pin.validation import in_range, positive

Case = Literal["A", "B"]

#: Default knee flexion (deg) at which the stop engages in tracking runs (see module doc).
DEFAULT_STOP_DEG = 3.0


@dataclass(frozen=True)
class TrackingSetup(LegShapeFields, KneeStopFields):
    """Everything that defines a tracking run.

    Attributes:
        case: ``"A"`` (fixed hip) or ``"B"`` (hip origin moves).
        leg: built-in name or URDF path; ``None`` = ``fixed`` for A, ``movable`` for B.
            ``human`` gets hip-origin joints for case B.
        gait: ``"normal"`` or a gait file (``.mot``/``.sto``/``.csv``) or coefficient ``.json``.
        strides: number of strides simulated; ``None`` = 1 (a cycle) or the trial's
            own length (``follow="trial"``, where giving it is refused).
        stride_s: stride duration (s); ``None`` = the file's own (or 1.1 s). With a
            gait data file the trial is refitted with this stride (not re-timed).
        speed: forward speed of the hip origin in case B (m/s); ``None`` = the
            slope of the gait file's pelvis forward column if it has one, else 1.3.
        stop_deg: knee flexion at which the stop engages (deg); ``None`` = the
            leg's own stop (a straight knee).
        impact_compensation: include the stop in the controller's model.
        mismatch: fractional error of the controller model's masses and lengths.
        natural_frequency, damping_ratio: error dynamics of every coordinate (rad/s, 1).
        torque_limit: ``None``, ``"urdf"`` (the URDF effort limits) or N m / N.
        sharpness: the stop's r (1/rad); ``switch``: ``"smooth"`` or ``"exact"``.
        stop_stiffness, stop_damping: the stop's k (N m/rad) and c (N m s/rad);
            default Table 1's 42 and 2.4.
        integrator: integration settings.
        gait_columns: column names, units and signs of a gait data file.
        ankle: keep the ``human`` leg's ankle joint (it follows the gait file's
            ankle column if one is named, else it is held at 0).
        follow: ``"cycle"`` (the mean cycle of a file's strides, periodic) or
            ``"trial"`` (the file's own motion over its own time span, smoothed).
        stride_starts: stride start times (s) of a gait file, instead of detecting them.
        accept_poor_fit: run even when the reference misses the file's samples by
            more than ``RESIDUAL_REFUSE_DEG`` RMS.
        smoothing_hz: cutoff of the smoothing spline for ``follow="trial"`` (Hz).
        gait_format: ``"csv"`` or ``"mot"`` for a gait file of another extension.
        hip_joint, knee_joint: the chain of a URDF file or robot leg (``--hip``, ``--knee``).
        subject_height, subject_mass, subject_sex, subject_table: the subject of
            ``leg="anthropometric"`` (m, kg, ``"male"``/``"female"``,
            ``"de_leva"``/``"winter"``; :mod:`swingleg_pin.experiments.legs`).
    """

    case: Case = "A"
    leg: str | None = None
    gait: str = "normal"
    strides: float | None = None
    stride_s: float | None = None
    speed: float | None = None
    stop_deg: float | None = DEFAULT_STOP_DEG
    impact_compensation: bool = True
    mismatch: float = 0.0
    natural_frequency: float = DEFAULT_NATURAL_FREQUENCY
    damping_ratio: float = DEFAULT_DAMPING_RATIO
    torque_limit: float | str | None = None
    sharpness: float = DEFAULT_STOP.sharpness
    stop_stiffness: float = DEFAULT_STOP.stiffness
    stop_damping: float = DEFAULT_STOP.damping
    switch: Literal["smooth", "exact"] = "smooth"
    integrator: IntegratorOptions = field(default_factory=IntegratorOptions)
    gait_columns: GaitColumns | None = field(default_factory=GaitColumns)
    ankle: bool = False
    follow: Follow = "cycle"
    stride_starts: tuple[float, ...] | None = None
    accept_poor_fit: bool = False
    smoothing_hz: float = DEFAULT_SMOOTHING_HZ
    gait_format: str | None = None
    subject_height: float | None = None
    subject_mass: float | None = None
    subject_sex: str = "male"
    subject_table: str = "de_leva"
    hip_joint: str | None = None
    knee_joint: str | None = None

    def __post_init__(self) -> None:
        if self.case not in ("A", "B"):
            raise InvalidParameterError(f"case must be 'A' or 'B', got {self.case!r}")
        if self.strides is not None:
            positive(self.strides, "number of strides")
        if self.stride_s is not None:
            in_range(self.stride_s, STRIDE_RANGE_S, "stride duration (s)")
        if self.speed is not None:
            in_range(self.speed, SPEED_RANGE, "walking speed (m/s)")
        if self.follow not in ("cycle", "trial"):
            raise InvalidParameterError(f"follow must be 'cycle' or 'trial', got {self.follow!r}")
        if self.follow == "trial" and self.strides is not None:
            raise InvalidParameterError(
                "strides do not apply to follow='trial' (--follow trial): the run lasts the trial"
            )
        positive(self.smoothing_hz, "smoothing cutoff (Hz)")
        if self.stop_deg is not None:
            in_range(self.stop_deg, STOP_FLEXION_RANGE_DEG, "stop angle (deg of knee flexion)")
        in_range(self.natural_frequency, NATURAL_FREQUENCY_RANGE, "natural frequency (rad/s)")
        in_range(self.damping_ratio, DAMPING_RATIO_RANGE, "damping ratio")
        in_range(self.sharpness, SHARPNESS_RANGE, "stop sharpness r (1/rad)")
        in_range(self.stop_stiffness, STOP_STIFFNESS_RANGE, "stop stiffness k (N m/rad)")
        in_range(self.stop_damping, STOP_DAMPING_RANGE, "stop damping c (N m s/rad)")
        if self.switch not in ("smooth", "exact"):
            raise InvalidParameterError(f"switch must be 'smooth' or 'exact', got {self.switch!r}")
        if self.torque_limit is not None and not isinstance(self.torque_limit, str):
            positive(self.torque_limit, "torque limit (N m)")
        if not (math.isfinite(self.mismatch) and -0.9 < self.mismatch < 10.0):
            raise InvalidParameterError(
                f"model mismatch must be a fraction in (-0.9, 10), got {self.mismatch!r}"
            )
        if isinstance(self.torque_limit, str) and self.torque_limit != "urdf":
            raise InvalidParameterError(
                f"torque_limit must be a number, 'urdf' or None, got {self.torque_limit!r}"
            )
        check_ankle(self.ankle, self.leg_name)
        self.shape_options()  # a bad subject or chain is refused with the setup

    @property
    def leg_name(self) -> str:
        """The leg actually loaded."""
        return self.leg or ("fixed" if self.case == "A" else "movable")


@dataclass
class TrackingRun:
    """A finished tracking run."""

    setup: TrackingSetup
    plant: Leg
    reference: JointReference
    gait: ClinicalGait | MeasuredGait
    result: SimulationResult
    summary: TrackingSummary

    def save(self, out_dir: str | os.PathLike[str]) -> dict[str, Path]:
        """Write ``result.npz``, then ``summary.json`` with the setup, into ``out_dir``."""
        leg, options = self.setup.leg_name, leg_options(self.setup)
        setup = asdict(self.setup)  # nested settings (integrator, gait columns) as dicts
        return save_simulated_run(out_dir, self.result, self.summary, setup, leg, options)


def save_tracking_run(run: TrackingRun, out_dir: str | os.PathLike[str]) -> dict[str, Path]:
    """Write a tracking run's ``result.npz`` and then its ``summary.json`` (``run.save``)."""
    return run.save(out_dir)


def leg_options(setup: TrackingSetup) -> dict[str, Any]:
    """The :func:`load_leg` options of a setup's plant (the stop as one SelfImpactParameters)."""
    options = setup.stop_options() | setup.shape_options()
    if setup.case == "B":
        options |= case_b_options(setup.leg_name)
    if setup.ankle:
        options["ankle_joint"] = True
    return options


def load_plant(setup: TrackingSetup, memo: dict[Any, Any] | None = None) -> Leg:
    """The simulated leg of a setup, with its knee stop.

    With ``memo`` (a dict kept over many setups), each leg's URDF is loaded once
    and the cells' stops are set on a copy (:func:`~swingleg_pin.models.leg_layers.with_knee_stop`).
    """
    return _plant(setup.leg_name, leg_options(setup), setup.case, memo)


def _plant(name: str, options: dict[str, Any], case: Case, memo: dict[Any, Any] | None) -> Leg:
    """The leg ``name`` loaded with ``options`` (resolved from a setup), checked for ``case``."""
    if memo is None:
        leg = load_leg(name, **options)
    else:
        shape = {k: v for k, v in options.items() if k not in ("knee_stop", "stop_angle")}
        key = ("leg", name, tuple(sorted(shape.items())))
        if key not in memo:
            memo[key] = load_leg(name, **shape)
        leg = with_knee_stop(memo[key], options["knee_stop"], options.get("stop_angle"))
    has_origin = leg.joints.hip_x is not None and leg.joints.hip_z is not None
    if case == "A" and has_origin:
        raise InvalidParameterError(
            f"case A needs a fixed hip, but leg {name!r} has hip-origin joints (use case B)"
        )
    if case == "B" and not has_origin:
        raise InvalidParameterError(
            f"case B needs hip-origin joints (hip_x, hip_z), leg {name!r} has none (use case A)"
        )
    if leg.stop is None:
        raise InvalidParameterError(f"leg {name!r} has no knee stop")
    return leg


def _torque_limit(limit: float | str | None, leg: Leg) -> np.ndarray | None:
    """The per-coordinate torque limit (N m, N) of a setup's ``torque_limit``, or None."""
    if limit is None:
        return None
    if limit == "urdf":
        return np.array([leg.model.effortLimit[leg.model.joints[j].idx_v] for j in _joint_ids(leg)])
    return np.full(leg.nv, positive(float(limit), "torque limit"))


def _joint_ids(leg: Leg) -> list[int]:
    return [leg.model.getJointId(n) for n in leg.joints.names]


@dataclass
class TrackingPlan:
    """A tracking run set up and ready to simulate (:func:`plan_tracking`).

    Attributes:
        setup: the setup it came from.
        plant, reference, gait, controller: the run's pieces.
        duration: simulated time (s); stride_s, strides: the cycle's (None for a trial).
        speed, speed_source: the hip origin's forward speed (m/s) and its origin.
        started: ``time.perf_counter()`` when planning began (for the total wall time).
    """

    setup: TrackingSetup
    plant: Leg
    reference: JointReference
    gait: ClinicalGait | MeasuredGait
    controller: ComputedTorque
    duration: float
    stride_s: float | None
    strides: float | None
    speed: float
    speed_source: str
    started: float

    def member(self) -> BatchMember:
        """The run as a member of :func:`~swingleg_pin.simulation.simulate_batch`."""
        return BatchMember(
            self.plant,
            self.controller,
            self.duration,
            self.reference,
            options=self.setup.integrator,
        )


def plan_tracking(setup: TrackingSetup, memo: dict[Any, Any] | None = None) -> TrackingPlan:
    """Load, check and build everything a tracking run needs, short of simulating it.

    ``memo``: a dict kept over many setups (a batch, a sweep's chunk), in which
    legs, gaits and references shared by setups are kept (they are immutable, or
    copied per run); the plans are the same as without it.
    """
    start = time.perf_counter()
    # the leg: its name and load_leg options resolved once
    name, options = setup.leg_name, leg_options(setup)
    plant = _plant(name, options, setup.case, memo)
    torque_limit = _torque_limit(setup.torque_limit, plant)
    # the gait, its reference and the controller
    from_file = setup.gait != "normal" and not str(setup.gait).lower().endswith(".json")
    gait_args = (
        setup.gait,
        setup.gait_columns,
        setup.follow,
        setup.stride_s if from_file else None,
        setup.stride_starts,
        setup.smoothing_hz,
        setup.gait_format,
    )
    gait_key = ("gait", gait_args)
    if memo is not None and gait_key in memo:
        gait = memo[gait_key]
    else:
        gait = load_gait(
            setup.gait,
            setup.gait_columns,
            follow=setup.follow,
            stride_s=gait_args[3],
            stride_starts=setup.stride_starts,
            smoothing_hz=setup.smoothing_hz,
            file_format=setup.gait_format,
        )
        if memo is not None:
            memo[gait_key] = gait
    if gait.fit is not None:
        check_fit(gait.fit, setup.accept_poor_fit, gait.name)
    speed, speed_source = _speed(setup.speed, gait)
    if isinstance(gait, MeasuredGait):
        stride_s, strides, duration = None, None, gait.duration
    else:
        stride_s = setup.stride_s or gait.stride_s or DEFAULT_STRIDE_S
        strides = setup.strides if setup.strides is not None else 1.0
        duration = stride_s * strides
    output_samples(duration, setup.integrator)  # refuse before any work
    ref_args = (stride_s or DEFAULT_STRIDE_S, strides or 1.0, speed)
    # the reference maps the gait through the leg's geometry (its absolute map): keyed by
    # everything that shapes the leg
    shape = tuple(
        sorted((k, v) for k, v in options.items() if k not in ("knee_stop", "stop_angle"))
    )
    ref_key = ("reference", name, shape, setup.case, gait_key, ref_args)
    if memo is not None and ref_key in memo:
        reference = memo[ref_key]
    else:
        reference = gait_reference(plant, gait, *ref_args)
        if memo is not None:
            memo[ref_key] = reference
    model = perturbed_leg(plant, setup.mismatch) if setup.mismatch else plant
    gains = TrackingGains.from_frequency(plant.nv, setup.natural_frequency, setup.damping_ratio)
    controller = ComputedTorque(
        model,
        reference,
        gains,
        compensate_impact=setup.impact_compensation,
        torque_limit=torque_limit,
    )
    return TrackingPlan(
        setup,
        plant,
        reference,
        gait,
        controller,
        reference.duration,
        stride_s,
        strides,
        speed,
        speed_source,
        start,
    )


def finish_tracking(plan: TrackingPlan, result: SimulationResult) -> TrackingRun:
    """The :class:`TrackingRun` of a planned run and its simulation result (with its summary)."""
    setup, plant = plan.setup, plan.plant
    result.stats["saturated_evaluations"] = plan.controller.saturations
    result.stats["total_wall_time_s"] = time.perf_counter() - plan.started
    summary = tracking_summary(
        setup,
        plant,
        result,
        plan.stride_s,
        plan.gait.name,
        plan.strides,
        plan.controller.torque_limit,
    )
    summary["speed_m_s"] = plan.speed if plant.joints.hip_x is not None else None
    summary["speed_source"] = plan.speed_source if plant.joints.hip_x is not None else None
    summary["reference"] = reference_section(plan.gait)
    return TrackingRun(setup, plant, plan.reference, plan.gait, result, summary)


def run_tracking(
    setup: TrackingSetup | None = None,
    progress: Callable[[float, float], None] | None = None,
    **kwargs: Any,
) -> TrackingRun:
    """Run one tracking experiment (keyword arguments are :class:`TrackingSetup` fields).

    ``progress(t, duration)`` is called as the simulation advances.

    Example:
        >>> from swingleg_pin import run_tracking
        >>> run = run_tracking(case="A", strides=0.5)
        >>> run.summary["duration_s"], run.summary["reference"]["follow"]
        (0.55, 'cycle')
        >>> bool(run.summary["coordinates"]["knee"]["max_error"] < 1e-9)
        True
    """
    setup = setup or setup_from(TrackingSetup, kwargs)
    plan = plan_tracking(setup)
    duration = plan.duration
    report = None if progress is None else (lambda t: progress(t, duration))
    result = simulate(
        plan.plant,
        plan.controller,
        duration,
        plan.reference,
        options=setup.integrator,
        progress=report,
    )
    return finish_tracking(plan, result)


def run_tracking_batch(
    setups: Sequence[TrackingSetup], threads: int = 1
) -> list[TrackingRun | SwingLegError]:
    """Many tracking runs simulated together (:func:`~swingleg_pin.simulation.simulate_batch`).

    Each entry is what :func:`run_tracking` returns for that setup, or the error
    it raises (a setup that cannot be planned, or a run that fails); the
    others are not affected. All setups' legs must have the same number of
    coordinates.
    """
    plans: list[TrackingPlan | SwingLegError] = []
    memo: dict[Any, Any] = {}
    for setup in setups:
        try:
            plans.append(plan_tracking(setup, memo))
        except SwingLegError as exc:
            plans.append(exc)
    ready = [p for p in plans if isinstance(p, TrackingPlan)]
    out: list[TrackingRun | SwingLegError] = []
    if ready:
        batch = simulate_batch([p.member() for p in ready], threads=threads)
        runs = iter(batch.outcomes)
    for p in plans:
        if isinstance(p, SwingLegError):
            out.append(p)
            continue
        outcome = next(runs)
        out.append(outcome if isinstance(outcome, SwingLegError) else finish_tracking(p, outcome))
    return out


def _speed(speed: float | None, gait: ClinicalGait | MeasuredGait) -> tuple[float, str]:
    """The hip origin's speed (a setup's ``speed``, else the gait's) and where it came from."""
    if speed is not None:
        return speed, "--speed"
    if gait.speed is not None:
        return gait.speed, "pelvis forward column"
    return DEFAULT_SPEED, "default"


def check_fit(report: FitReport, accept_poor_fit: bool = False, name: str = "gait") -> None:
    """Refuse a reference that misses its file by more than ``RESIDUAL_REFUSE_DEG`` RMS
    (unless ``accept_poor_fit``); warn above ``RESIDUAL_WARN_DEG`` and for a stride
    estimate at the edge of its search range (:class:`GaitFitWarning`)."""
    if report.estimate_at_edge:
        warnings.warn(
            f"{name}: the stride estimate ({report.stride_s:.3f} s) lies at the edge of its "
            "search range; check it, or give --stride-s or --stride-starts",
            GaitFitWarning,
            stacklevel=2,
        )
    if not report.angle_residual_deg():
        return
    worst, rms = report.worst_rms_deg()
    if rms > RESIDUAL_REFUSE_DEG and not accept_poor_fit:
        raise GaitDataError(
            f"{name}: the {report.follow} reference misses the file's {worst} by {rms:.3g} deg "
            f"RMS, more than {RESIDUAL_REFUSE_DEG:g} deg (wrong stride, columns or units?); "
            "--accept-poor-fit runs it anyway"
        )
    if rms > RESIDUAL_WARN_DEG:
        warnings.warn(
            f"{name}: the {report.follow} reference misses the file's {worst} by {rms:.3g} deg "
            f"RMS (more than {RESIDUAL_WARN_DEG:g} deg)",
            GaitFitWarning,
            stacklevel=2,
        )


def reference_section(gait: ClinicalGait | MeasuredGait) -> Summary:
    """The summary's ``reference`` section: how the reference follows its source."""
    if gait.fit is None:
        return {"follow": "cycle", "stride_source": "coefficients", "stride_s": gait.stride_s}
    return gait.fit.as_dict()
