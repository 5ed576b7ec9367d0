"""What defines an optimal swing, as plain data: the setup, the costs' weights and the
solver's options (no Crocoddyl here: a sweep spec of another kind, or a ``--help``, reads
these without loading the solver; :mod:`swingleg_pin.optimal.swing` runs them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

from swingleg_pin.conventions import stop_angle_from_flexion_deg
from swingleg_pin.errors import InvalidParameterError
from swingleg_pin.forces import DEFAULT_STOP, SelfImpactParameters
from swingleg_pin.limits import STOP_DAMPING_RANGE, STOP_STIFFNESS_RANGE
from swingleg_pin.reference.gait import DEFAULT_SPEED, TOE_OFF_FRACTION
from swingleg_pin.validation import finite, in_range, positive

Case = Literal["A", "B"]

ProblemKind = Literal["effort", "track"]


@dataclass(frozen=True)
class CostWeights:
    """Weights of the swing problems' costs (see the module docstring).

    Attributes:
        terminal: of ``1/2 |x_N - x_target|^2`` (effort problem; large: a soft equality).
        tracking: ``w_q`` of ``1/2 |q - q_ref(t)|^2`` (track problem), per s of the swing.
        tracking_velocity: ``w_v`` of ``1/2 |v - v_ref(t)|^2`` (track problem): light, since
            at the stop's impact the velocity cannot follow a reference that passes into it.
        effort: ``w_tau`` of ``sum tau^2`` in the track problem (the effort problem's is 1).

    Measured on Case A (44 knots): ``w_q = w_v = 1e3`` with the heavy terminal cost stalls
    at r >= 1e5; ``w_q = 1e4, w_v = 1`` without it converges (97 iterations).
    """

    terminal: float = 1e6
    tracking: float = 1e4
    tracking_velocity: float = 1.0
    effort: float = 1e-2

    def __post_init__(self) -> None:
        positive(self.terminal, "terminal weight")
        positive(self.tracking, "tracking weight")
        positive(self.tracking_velocity, "tracking velocity weight")
        positive(self.effort, "effort weight")


@dataclass(frozen=True)
class SolverOptions:
    """How to solve (every default here).

    Attributes:
        max_iterations: per attempt.
        threshold: Crocoddyl's stopping criterion (``th_stop``, on the squared norm of the
            control gradient). 1e-7: where the optimum presses on the stop (the track
            problem of Case B) the criterion oscillates between 1e-6 and 1e-8 at full steps
            with the cost settled to 7 digits, and never meets 1e-9.
        r_start: the stop's sharpness of the first stage (1/rad); ``None`` = no
            continuation (one stage at the leg's own r).
        factor: sharpening per stage (> 1).
        regularization: initial regularization of the backward pass.
    """

    max_iterations: int = 200
    threshold: float = 1e-7
    r_start: float | None = 1e4
    factor: float = 10.0
    regularization: float = 1e-9

    def __post_init__(self) -> None:
        if int(self.max_iterations) != self.max_iterations or self.max_iterations < 1:
            raise InvalidParameterError(
                f"max_iterations must be a whole number >= 1, got {self.max_iterations!r}"
            )
        positive(self.threshold, "solver threshold")
        if self.r_start is not None:
            positive(self.r_start, "first stage's stop sharpness r_start (1/rad)")
        if not (math.isfinite(self.factor) and self.factor > 1.0):
            raise InvalidParameterError(f"continuation factor must be > 1, got {self.factor!r}")
        positive(self.regularization, "regularization")


#: Default knot spacing (s).
KNOT_SPACING_S = 0.01
#: The knee stop's default engagement, deg of knee flexion (the tracking runs').
DEFAULT_STOP_DEG = 3.0


@dataclass(frozen=True)
class OptimalSetup:
    """Everything that defines an optimal swing (every default here).

    Attributes:
        case: ``"A"`` (fixed hip, leg ``fixed``) or ``"B"`` (moving hip origin, ``movable``).
        problem: ``"effort"`` (least effort) or ``"track"`` (follow the reference).
        gait: ``"normal"``, a gait file or a coefficient ``.json`` (its mean cycle).
        knots: knot intervals over the swing; ``None`` = one per ``KNOT_SPACING_S``.
        torque_limit: symmetric limit on every coordinate (N m, N); ``None`` = none.
        stride_s: the stride (s); ``None`` = the gait's own, else 1.1 s.
        speed: the hip origin's speed in case B (m/s).
        toe_off_fraction: where in the cycle the swing starts (heel strike = 0, 1).
        stop_deg: knee flexion at which the stop engages (deg).
        stop_stiffness, stop_damping, sharpness: the stop's k (N m/rad), c (N m s/rad), r (1/rad).
        weights, solver: the costs' weights and the solver's options.
        duration: the swing time (s); ``None`` = the reference's (the frequency sweep sets it).
        rest_to_rest: start and end at rest at the toe-off and heel-strike postures
            (the frequency sweep's swings); else the reference's states.
    """

    case: Case = "A"
    problem: ProblemKind = "effort"
    gait: str = "normal"
    knots: int | None = None
    torque_limit: float | None = None
    stride_s: float | None = None
    speed: float = DEFAULT_SPEED
    toe_off_fraction: float = TOE_OFF_FRACTION
    stop_deg: float = DEFAULT_STOP_DEG
    stop_stiffness: float = DEFAULT_STOP.stiffness
    stop_damping: float = DEFAULT_STOP.damping
    sharpness: float = DEFAULT_STOP.sharpness
    weights: CostWeights = field(default_factory=CostWeights)
    solver: SolverOptions = field(default_factory=SolverOptions)
    duration: float | None = None
    rest_to_rest: bool = False

    def __post_init__(self) -> None:
        if self.case not in ("A", "B"):
            raise InvalidParameterError(f"case must be 'A' or 'B', got {self.case!r}")
        if self.problem not in ("effort", "track"):
            raise InvalidParameterError(
                f"problem must be 'effort' or 'track', got {self.problem!r}"
            )
        if self.knots is not None and (int(self.knots) != self.knots or self.knots < 1):
            raise InvalidParameterError(f"knots must be a whole number >= 1, got {self.knots!r}")
        if self.torque_limit is not None:
            positive(self.torque_limit, "torque limit (N m)")
        if self.stride_s is not None:
            positive(self.stride_s, "stride duration (s)")
        finite(self.speed, "walking speed (m/s)")
        if not (0.0 < self.toe_off_fraction < 1.0):
            raise InvalidParameterError(
                f"toe-off fraction must be in (0, 1), got {self.toe_off_fraction!r}"
            )
        finite(self.stop_deg, "stop angle (deg of knee flexion)")
        in_range(self.stop_stiffness, STOP_STIFFNESS_RANGE, "stop stiffness k (N m/rad)")
        in_range(self.stop_damping, STOP_DAMPING_RANGE, "stop damping c (N m s/rad)")
        positive(self.sharpness, "stop sharpness r (1/rad)")
        if self.duration is not None:
            positive(self.duration, "swing duration (s)")

    @property
    def leg_name(self) -> str:
        """The leg of the case."""
        return "fixed" if self.case == "A" else "movable"

    def leg_options(self) -> dict[str, Any]:
        """The ``load_leg`` options of the case's leg."""
        stop = SelfImpactParameters(
            stiffness=self.stop_stiffness, damping=self.stop_damping, sharpness=self.sharpness
        )
        return {"knee_stop": stop, "stop_angle": stop_angle_from_flexion_deg(self.stop_deg)}


