"""What a run is given and what it returns: the controller's interface, the integrator's
options and the result on its output grid."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal, Protocol

import numpy as np

from swingleg_pin.errors import InvalidParameterError, ResourceLimitError
from swingleg_pin.limits import ATOL_RANGE, MAX_SAMPLES, RTOL_RANGE
from swingleg_pin.reference.gait import Desired
from swingleg_pin.validation import in_range, positive


class Controller(Protocol):
    """Motor torque as a function of time and state: ``tau = controller(t, q, v, desired)``."""

    def __call__(
        self, t: float, q: np.ndarray, v: np.ndarray, desired: Desired | None = None
    ) -> np.ndarray: ...


@dataclass(frozen=True)
class IntegratorOptions:
    """How to integrate.

    Attributes:
        rtol, atol: error tolerances of the integrated state (rad, rad/s, m, m/s).
        max_step: largest step (s).
        event_spacing: the stop's switching function is checked at least this
            often (s) on the dense output; an engagement shorter than this
            may go unseen.
        output_dt: spacing of the output grid (s).
        stop_events: stop and restart at the knee stop's switching surface.
        error_coordinates: integrate the tracking error (needs a reference).
        first_step_after_event: first step after a restart (s); ``None`` continues
            with the step size the error control used before the event.
        state_bound: a run whose (error) state exceeds this anywhere (rad, rad/s,
            m, m/s) has diverged and stops with :class:`SimulationError`.
        max_samples: largest output grid (``duration / output_dt + 1`` samples);
            a longer run is refused before it starts (:class:`ResourceLimitError`).
        method: ``"dopri5"`` (Dormand-Prince 5(4)), ``"dop853"`` (Dormand-Prince
            8(5,3): fewer steps where the tolerance is tight) or ``"auto"``
            (see :func:`resolve_method`).
        max_rhs_evaluations: work budget, right-hand sides; ``None`` =
            ``RHS_BUDGET_BASE + RHS_BUDGET_PER_S * duration`` (see
            :mod:`swingleg_pin.limits`). A run that uses it up ends with
            :class:`WorkBudgetError`.
    """

    rtol: float = 1e-9
    atol: float = 1e-11
    max_step: float = 0.1
    event_spacing: float = 2e-3
    output_dt: float = 1e-3
    stop_events: bool = True
    error_coordinates: bool = True
    first_step_after_event: float | None = None
    state_bound: float = 1e4
    max_samples: int = MAX_SAMPLES
    max_rhs_evaluations: int | None = None
    method: Literal["dopri5", "dop853", "auto"] = "dopri5"

    def __post_init__(self) -> None:
        if self.method not in ("dopri5", "dop853", "auto"):
            raise InvalidParameterError(
                f"integration method must be 'dopri5', 'dop853' or 'auto', got {self.method!r}"
            )
        positive(self.max_samples, "max_samples")
        if self.max_rhs_evaluations is not None:
            positive(self.max_rhs_evaluations, "max_rhs_evaluations")
        in_range(self.rtol, RTOL_RANGE, "rtol")
        in_range(self.atol, ATOL_RANGE, "atol")
        positive(self.max_step, "max_step (s)")
        positive(self.event_spacing, "event_spacing (s)")
        positive(self.output_dt, "output_dt (s)")
        if self.first_step_after_event is not None:
            positive(self.first_step_after_event, "first_step_after_event (s)")


@dataclass
class SimulationResult:
    """A run on a uniform time grid (arrays have one row per sample).

    Attributes:
        leg: name of the plant leg.
        names: coordinate names.
        t: times (s), (m,).
        q, v: plant state, (m, nv).
        q_des, v_des, a_des: reference (NaN when none), (m, nv).
        tau: motor torque applied, (m, nv); tau_layers: force layers' torque, (m, nv).
        stop_engaged: whether the knee stop pushes, (m,); stop_torque (N m), (m,);
            penetration past the stop (rad), (m,).
        activations: ``(start, end)`` of each interval with the stop engaged (s),
            from the events (to the integrator's accuracy).
        events: ``(time, kind)`` of every switching event: ``"engage"``/``"release"`` for
            the knee stop, ``"engage <stop>"``/``"release <stop>"`` for a joint-limit stop.
        stats: solver statistics and wall time.
        stop_contacts: per located stop (by name: the knee stop's and each limit
            stop's, ``"<joint>:lower"``/``":upper"``), the ``(start, end)`` of every
            contact (s); the knee stop's are ``activations``. With limit stops every
            stop's switch is an event the run restarts at (also for a controller that
            cancels the stops, whose crossings are otherwise only logged).
    """

    leg: str
    names: tuple[str, ...]
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    q_des: np.ndarray
    v_des: np.ndarray
    a_des: np.ndarray
    tau: np.ndarray
    tau_layers: np.ndarray
    stop_engaged: np.ndarray
    stop_torque: np.ndarray
    penetration: np.ndarray
    activations: list[tuple[float, float]] = field(default_factory=list)
    events: list[tuple[float, str]] = field(default_factory=list)
    stats: dict[str, object] = field(default_factory=dict)
    stop_contacts: dict[str, list[tuple[float, float]]] = field(default_factory=dict)


def output_samples(duration: float, options: IntegratorOptions) -> int:
    """Samples of the output grid of a run of ``duration`` s, or :class:`ResourceLimitError`."""
    n = math.floor(duration / options.output_dt + 1e-9) + 1
    if n > options.max_samples:
        raise ResourceLimitError(
            f"duration {duration:g} s at output spacing {options.output_dt:g} s gives {n:.3g} "
            f"output samples, more than the limit of {options.max_samples} (raise the spacing, "
            "--dt, shorten the run, --strides or --duration, or raise the limit, --max-samples)"
        )
    if n < 2:
        raise InvalidParameterError(
            f"output spacing {options.output_dt:g} s (--dt) is longer than the run "
            f"({duration:g} s): a result needs at least 2 samples"
        )
    return int(n)


def cancels_stop(controller: Controller | None, stop: object) -> bool:
    """Whether ``controller`` cancels the force layer ``stop`` exactly (computed torque with
    impact compensation): then the closed loop does not switch at the stop's surface."""
    cancels = getattr(controller, "cancels", None)
    return cancels is not None and bool(cancels(stop))
