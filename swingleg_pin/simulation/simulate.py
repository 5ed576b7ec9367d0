"""Closed-loop simulation of a leg with its force layers, knee-stop events included.

Integrator, chosen deliberately (:mod:`swingleg_pin.simulation.integrator`):

* An explicit adaptive Dormand-Prince 5(4) pair with error control. With
  Table 1's stop the closed loop is only mildly stiff (the stop's damper on
  the light seed legs gives an eigenvalue near -1.1e3 1/s, inside the explicit
  method's stability region at the steps accuracy asks for anyway), but it is
  *nearly discontinuous*: with r = 1e6 the stop torque switches on within
  about 1e-6 rad, i.e. microseconds.
* So the stop's switching surface is an event: ``g = min(k delta, k delta +
  c delta_dot)`` is positive exactly while the stop pushes; its zeros are the
  engagement (``delta = 0``) and the no-adhesion release (``k delta + c
  delta_dot = 0``). Integration stops on each, records it, and restarts there
  with a small first step, so no step straddles a switch.
* When a :class:`~swingleg_pin.reference.JointReference` is given, the
  integrated state is the tracking error ``(q - q_d(t), v - v_d(t))``. The
  plant is still evaluated in full at ``q = q_d + e`` (Pinocchio's forward
  dynamics plus every layer); only the step size now follows the error
  rather than the reference motion, which is known analytically.

Outputs are sampled on a uniform grid from the integrator's dense output.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, Protocol

import numpy as np
import pinocchio as pin

from swingleg_pin.control.computed_torque import ComputedTorque, ComputedTorqueBatch
from swingleg_pin.errors import (
    IntegrationError,
    InvalidParameterError,
    ResourceLimitError,
    SimulationError,
    SwingLegError,
    WorkBudgetError,
)
from swingleg_pin.forces import KneeStop, KneeStopBatch, LayerStack
from swingleg_pin.leg import Leg
from swingleg_pin.limits import (
    ATOL_RANGE,
    MAX_CONTROL_UPDATES,
    MAX_SAMPLES,
    RHS_BUDGET_BASE,
    RHS_BUDGET_PER_S,
    RTOL_RANGE,
)
from swingleg_pin.reference.fourier import FourierSeries
from swingleg_pin.reference.gait import JointReference
from swingleg_pin.results import save_npz
from swingleg_pin.simulation.integrator import METHODS, IntegrationStats, integrate
from swingleg_pin.validation import in_range, positive

Desired = tuple[np.ndarray, np.ndarray, np.ndarray]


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
        events: ``(time, kind)`` of every switching event.
        stats: solver statistics and wall time.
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

    def save(self, path: str | Path, leg_spec: dict[str, object] | None = None) -> None:
        """Write all arrays and the activation intervals to an ``.npz`` file (atomically).

        ``leg_spec`` (``{"leg": name_or_path, "options": {...}}``) tells viewers how
        to rebuild the leg.
        """
        save_npz(
            path,
            kind=np.array("tracking"),
            leg_spec=np.array(json.dumps(leg_spec or {"leg": self.leg, "options": {}})),
            leg=np.array(self.leg),
            names=np.array(self.names),
            t=self.t,
            q=self.q,
            v=self.v,
            q_des=self.q_des,
            v_des=self.v_des,
            a_des=self.a_des,
            tau=self.tau,
            tau_layers=self.tau_layers,
            stop_engaged=self.stop_engaged,
            stop_torque=self.stop_torque,
            penetration=self.penetration,
            activations=np.array(self.activations, dtype=float).reshape(-1, 2),
        )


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


def _stop_event(
    stop: KneeStop, reference: JointReference | None, nv: int
) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """The stop's switching function (:meth:`KneeStop.switching_function`) along a run's state.

    Vectorized over times (m,) and states (m, 2 nv); in error coordinates the
    knee's desired position and rate (:meth:`JointReference.coordinate`) are
    added back first. Carries ``g.scalar(t, y)`` for one state (root finding).
    """
    i, s, q0 = stop.index, stop.direction, stop.stop_position
    switching = stop.switching_function
    knee = reference.coordinate(i) if reference is not None else None
    # sampled as the root search evaluates it (a Fourier series summed directly): the
    # signs of the samples and of the bracket's re-evaluated ends agree to the last bit
    direct = knee is not None and isinstance(knee.series, FourierSeries)
    drift = float(np.asarray(knee.drift)[0]) if knee is not None else 0.0

    def knee_at(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        assert knee is not None
        if direct:
            qk, vk, _ = knee.series.sample_all(t, polynomial=False)  # type: ignore[call-arg]
            return qk[0] + drift * t, vk[0] + drift
        qk, vk, _ = knee.sample(t)
        return qk[:, 0], vk[:, 0]

    def g(t: np.ndarray, y: np.ndarray) -> np.ndarray:
        qi, vi = y[:, i], y[:, nv + i]
        if knee is not None:
            qk, vk = knee_at(t)
            qi, vi = qi + qk, vi + vk
        return np.asarray(switching(s * (qi - q0), s * vi))

    def scalar(t: float, y: np.ndarray) -> float:
        qi, vi = y.item(i), y.item(nv + i)
        if knee is not None:
            qk, vk, _ = knee.evaluate(t)
            qi, vi = qi + qk.item(0), vi + vk.item(0)
        return float(switching(s * (qi - q0), s * vi))

    g.scalar = scalar  # type: ignore[attr-defined]
    return g


class ClosedLoop:
    """The state equation of a leg under a controller: ``y' = rhs(t, y)``.

    The state is ``y = (q, v)``, or with a reference the tracking error
    ``y = (q - q_d(t), v - v_d(t))`` (error coordinates: the integrator's error
    control then sees the error, not the motion). A sampled controller is called
    only by :meth:`sample_controller`, its torque held in between (zero-order
    hold); otherwise it is evaluated in every right-hand side.

    Attributes:
        rhs: the right-hand side (a closure over the leg's hot paths).
        samples: ``(time, torque)`` of every sample of a sampled controller.
        last_t, last_y: the latest evaluation (for error messages).
    """

    def __init__(
        self,
        plant: Leg,
        controller: Controller | None,
        reference: JointReference | None,
        sampled: bool,
    ) -> None:
        self.plant = plant
        self.controller = controller
        self.reference = reference
        self.sampled = sampled
        self.samples: list[tuple[float, np.ndarray]] = []
        self.last_t: float = 0.0
        self.last_y: np.ndarray | None = None
        self._zero = np.zeros(plant.nv)
        self._held = [self._zero]  # the torque a sampled controller holds
        self.rhs = self._make_rhs()

    def _make_rhs(self) -> Callable[[float, np.ndarray], np.ndarray]:
        plant, controller, reference = self.plant, self.controller, self.reference
        nv, zero, held, sampled = plant.nv, self._zero, self._held, self.sampled
        fd = plant.forward_dynamics
        if not plant.layers:  # no layer: straight to Pinocchio (a NaN makes the step fail)
            model, data = plant.model, plant.data

            def accel(q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
                return pin.aba(model, data, q, v, tau)
        else:
            accel = fd
        loop = self

        if reference is None and (sampled or controller is None):
            # a held torque (zero in a passive swing, a sampled controller's between its
            # samples): straight to Pinocchio, the layers added inline (a NaN state makes
            # the step fail and the run end with a SimulationError)
            model, data, aba = plant.model, plant.data, pin.aba
            layers = tuple(plant.layers)
            if not layers:

                def free(t: float, y: np.ndarray) -> np.ndarray:
                    loop.last_t, loop.last_y = t, y
                    return np.concatenate((y[nv:], aba(model, data, y[:nv], y[nv:], held[0])))

                def free_into(t: float, y: np.ndarray, out: np.ndarray) -> None:
                    loop.last_t, loop.last_y = t, y
                    out[:nv] = y[nv:]
                    out[nv:] = aba(model, data, y[:nv], y[nv:], held[0])

                free.into = free_into  # type: ignore[attr-defined]
                return free

            if len(layers) == 1 and isinstance(layers[0], KneeStop):
                # the knee stop alone, its scalar law inlined (KneeStop.add_torque)
                stop_layer = layers[0]
                i, sign, q_stop = stop_layer.index, stop_layer.direction, stop_layer.stop_position
                force = stop_layer._force

                def stopped_into(t: float, y: np.ndarray, out: np.ndarray) -> None:
                    loop.last_t, loop.last_y = t, y
                    tau = held[0].copy()
                    f = force(sign * (y.item(i) - q_stop), sign * y.item(nv + i))
                    if f != 0.0:
                        tau[i] -= sign * f
                    out[:nv] = y[nv:]
                    out[nv:] = aba(model, data, y[:nv], y[nv:], tau)

                def stopped(t: float, y: np.ndarray) -> np.ndarray:
                    out = np.empty(2 * nv)
                    stopped_into(t, y, out)
                    return out

                stopped.into = stopped_into  # type: ignore[attr-defined]
                return stopped

            def passive(t: float, y: np.ndarray) -> np.ndarray:
                loop.last_t, loop.last_y = t, y
                q, v = y[:nv], y[nv:]
                tau = held[0].copy()
                for layer in layers:
                    layer.add_torque(q, v, tau)
                return np.concatenate((v, aba(model, data, q, v, tau)))

            return passive

        def rhs(t: float, y: np.ndarray) -> np.ndarray:
            loop.last_t, loop.last_y = t, y
            if sampled and reference is not None:  # (without a reference: above)
                qd, vd, ad = reference.evaluate(t)
                a = accel(qd + y[:nv], vd + y[nv:], held[0])
                return np.concatenate((y[nv:], a - ad))
            if reference is not None:
                desired = reference.evaluate(t)
                q = desired[0] + y[:nv]
                v = desired[1] + y[nv:]
                tau = controller(t, q, v, desired) if controller is not None else zero
                return np.concatenate((y[nv:], fd(q, v, tau) - desired[2]))
            q, v = y[:nv], y[nv:]
            tau = controller(t, q, v) if controller is not None else zero
            return np.concatenate((v, fd(q, v, tau)))

        return rhs

    def to_state(self, t: float, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(q, v)`` of the integrated state ``y`` at time ``t``."""
        nv = self.plant.nv
        if self.reference is not None:
            qd, vd, _ = self.reference.evaluate(t)
            return qd + y[:nv], vd + y[nv:]
        return y[:nv], y[nv:]

    def from_state(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The integrated state ``y`` of ``(q, v)`` at time ``t``."""
        if self.reference is not None:
            qd, vd, _ = self.reference.evaluate(t)
            return np.concatenate((q - qd, v - vd))
        return np.concatenate((q, v))

    def sample_controller(self, t: float, y: np.ndarray) -> None:
        """Call the sampled controller at ``(t, y)`` and hold its torque (checked finite)."""
        q, v = self.to_state(t, y)
        name = self.plant.name
        try:
            tau = self.controller(t, q, v) if self.controller is not None else self._zero
        except (SwingLegError, FloatingPointError) as exc:  # (floating-point faults raise)
            raise SimulationError(
                f"{name}: controller failed at t = {t:.6g} s (q = "
                f"{np.array2string(q, precision=4)}, v = {np.array2string(v, precision=4)}): {exc}"
            ) from None
        if not np.isfinite(tau).all():
            raise SimulationError(
                f"{name}: controller torque is not finite at t = {t:.6g} s: {tau}"
            )
        self._held[0] = np.array(tau, dtype=float)
        self.samples.append((t, self._held[0]))


def floating_point_traps() -> np.errstate:
    """numpy's traps during a run: a fault raises ``FloatingPointError`` (reported as a
    divergence, or as a sampled controller's failure), never a warning."""
    return np.errstate(over="raise", divide="raise", invalid="raise")


@dataclass(frozen=True)
class RunPlan:
    """A run's setup, checked (:func:`plan_run`): what :func:`simulate` and the batch share.

    Attributes:
        q0, v0: initial state (copies), (nv,).
        error_coordinates: the integrated state is the tracking error.
        sampled: the controller is sampled (zero-order hold).
        samples: size of the output grid; grid: its times (s), (samples,).
        rhs_budget: right-hand sides allowed.
        events: the stop's switching surface is an event.
        passive_events: its crossings are only located (the controller cancels the
            stop exactly, so the closed loop does not switch there).
    """

    q0: np.ndarray
    v0: np.ndarray
    error_coordinates: bool
    sampled: bool
    samples: int
    grid: np.ndarray
    rhs_budget: int
    events: bool
    passive_events: bool


def resolve_method(options: IntegratorOptions, plan: RunPlan | None) -> str:
    """The Runge-Kutta pair a run uses: ``options.method``, or for ``"auto"``
    ``dop853`` when ``rtol <= 1e-7`` and ``dopri5`` otherwise."""
    if options.method != "auto":
        return options.method
    return "dop853" if options.rtol <= 1e-7 else "dopri5"


def plan_run(
    plant: Leg,
    controller: Controller | None,
    duration: float,
    reference: JointReference | None,
    q0: np.ndarray | None,
    v0: np.ndarray | None,
    opts: IntegratorOptions,
    control_period: float | None,
) -> RunPlan:
    """Check a run's arguments (as :func:`simulate` takes them) and refuse oversized runs."""
    positive(duration, "simulation duration (s)")
    nv = plant.nv
    use_err = opts.error_coordinates and reference is not None
    if reference is not None and reference.nv != nv:
        raise InvalidParameterError(
            f"reference has {reference.nv} coordinates, leg {plant.name!r} has {nv}"
        )
    if q0 is None or v0 is None:
        qr, vr, _ = reference.evaluate(0.0) if reference is not None else (np.zeros(nv),) * 3
        q0 = qr if q0 is None else q0
        v0 = vr if v0 is None else v0
    q0 = plant.check_configuration(q0).copy()
    v0 = plant.check_velocity(v0, "initial velocity v0").copy()
    for what, x in (("q0", q0), ("v0", v0)):
        if not np.all(np.isfinite(x)):
            raise InvalidParameterError(f"initial state {what} is not finite: {x}")
    sampled = control_period is not None
    if sampled:
        positive(control_period, "control period (s)")
        updates = duration / control_period  # type: ignore[operator]
        if updates > MAX_CONTROL_UPDATES:
            raise ResourceLimitError(
                f"duration {duration:g} s / control period {control_period:g} s = "
                f"{updates:.3g} controller updates, more than the limit of "
                f"{MAX_CONTROL_UPDATES}: lengthen the control period or shorten the run"
            )
    n_out = output_samples(duration, opts)  # refuse an oversized run before any work
    rhs_budget = opts.max_rhs_evaluations or int(RHS_BUDGET_BASE + RHS_BUDGET_PER_S * duration)
    grid = np.arange(n_out) * opts.output_dt
    grid[-1] = min(grid[-1], duration)  # no sample past the end by round-off
    stop = plant.stop
    events = stop is not None and opts.stop_events
    # A controller that cancels the stop exactly (computed torque with impact
    # compensation) leaves no switch in the closed loop: the stop's crossings
    # are then only located, without stopping and restarting the integration.
    cancels = getattr(controller, "cancels", None)
    passive = events and not sampled and cancels is not None and bool(cancels(stop))
    return RunPlan(q0, v0, use_err, sampled, n_out, grid, rhs_budget, events, passive)


def simulate(
    plant: Leg,
    controller: Controller | None,
    duration: float,
    reference: JointReference | None = None,
    q0: np.ndarray | None = None,
    v0: np.ndarray | None = None,
    options: IntegratorOptions | None = None,
    progress: Callable[[float], None] | None = None,
    control_period: float | None = None,
) -> SimulationResult:
    """Integrate ``M a + C v + G = tau + tau_layers`` in closed loop.

    With ``control_period`` the controller is sampled: it is called at
    ``t = 0, T, 2T, ...`` and its torque held until the next sample (zero-order
    hold), as a digital controller runs; otherwise it is evaluated continuously.

    Args:
        plant: the simulated leg (with its force layers).
        controller: motor torque ``controller(t, q, v, desired)``; ``None`` = passive.
        duration: end time (s), starting at 0.
        reference: desired trajectory, used for error coordinates and outputs.
        q0, v0: initial state; default the reference at t = 0 (else zero).
        options: integrator settings.
        progress: called with the simulated time after each step.
        control_period: sampling period of the controller (s), or None.

    Raises:
        SimulationError: if the run diverges (non-finite state or the solver
            fails), naming the time and the state.

    Example:
        A passive swing of the fixed leg onto its knee stop:

        >>> from swingleg_pin import load_leg, simulate
        >>> result = simulate(load_leg("fixed"), None, 0.5, q0=[0.3, -0.6], v0=[0.0, 0.0])
        >>> result.q.shape, len(result.activations)
        ((501, 2), 1)
    """
    opts = options or IntegratorOptions()
    plan = plan_run(plant, controller, duration, reference, q0, v0, opts, control_period)
    nv, use_err, sampled = plant.nv, plan.error_coordinates, plan.sampled
    q0, v0, n_out, rhs_budget = plan.q0, plan.v0, plan.samples, plan.rhs_budget
    loop = ClosedLoop(plant, controller, reference if use_err else None, sampled)
    rhs, to_state = loop.rhs, loop.to_state
    y = loop.from_state(0.0, q0, v0)

    stop = plant.stop
    event = (
        _stop_event(stop, reference if use_err else None, nv)
        if plan.events and stop is not None
        else None
    )

    grid = plan.grid
    ys = np.empty((n_out, 2 * nv))
    filled = 0
    t = 0.0
    first_step: float | None = None
    event_log: list[tuple[float, str]] = []
    activations: list[tuple[float, float]] = []
    engaged_since: float | None = None
    if event is not None and event(np.zeros(1), y[None, :])[0] > 0.0:
        engaged_since = 0.0
    segments = 0
    stats = IntegrationStats()
    start_wall = time.perf_counter()
    n_control = 0
    passive: list[tuple[float, float]] | None = [] if plan.passive_events else None
    method = METHODS[resolve_method(opts, plan)]
    work = method.work(y.size)  # one work space for every segment

    # one errstate for the whole run, not one a control period
    with floating_point_traps():
        if sampled:
            loop.sample_controller(0.0, y)
        while True:
            segments += 1
            t_end = duration
            if sampled:
                t_end = min(duration, (n_control + 1) * control_period)  # type: ignore[operator]
            try:
                result = integrate(
                    rhs,
                    t,
                    y,
                    t_end,
                    grid[filled:],
                    ys[filled:],
                    rtol=opts.rtol,
                    atol=opts.atol,
                    max_step=opts.max_step,
                    first_step=first_step,
                    event=event,
                    # the only crossing possible is out of the current side
                    event_direction=-1.0 if engaged_since is not None else 1.0,
                    event_spacing=opts.event_spacing,
                    stats=stats,
                    on_step=progress,
                    bound=opts.state_bound,
                    passive_events=passive,
                    max_rhs=rhs_budget,
                    method=method,
                    work=work,
                )
            except WorkBudgetError as exc:
                raise exc.named(plant.name) from None
            except (SwingLegError, FloatingPointError) as exc:
                if isinstance(exc, IntegrationError):
                    t_fail, y_fail = exc.t, exc.y
                else:
                    t_fail, y_fail = loop.last_t, loop.last_y if loop.last_y is not None else y
                q, v = to_state(t_fail, y_fail)
                raise SimulationError(
                    f"{plant.name}: simulation diverged near t = {t_fail:.6g} s (state q = "
                    f"{np.array2string(q, precision=4)}, v = {np.array2string(v, precision=4)}): "
                    f"{exc}"
                ) from None
            filled += result.filled
            t, y = result.t, result.y
            if not result.event:
                if t >= duration:
                    break
                # a control instant: sample the controller, keep the step size
                n_control += 1
                loop.sample_controller(t, y)
                first_step = result.last_step
                continue
            # the stop engaged or released: log it and restart exactly there
            if engaged_since is None:
                event_log.append((t, "engage"))
                engaged_since = t
            else:
                event_log.append((t, "release"))
                activations.append((engaged_since, t))
                engaged_since = None
            first_step = (
                result.last_step
                if opts.first_step_after_event is None
                else opts.first_step_after_event
            )
    if passive:
        for t_cross, sign in passive:
            if sign > 0 and engaged_since is None:
                event_log.append((t_cross, "engage"))
                engaged_since = t_cross
            elif sign < 0 and engaged_since is not None:
                event_log.append((t_cross, "release"))
                activations.append((engaged_since, t_cross))
                engaged_since = None
    if engaged_since is not None:
        activations.append((engaged_since, float(duration)))
    wall = time.perf_counter() - start_wall

    if filled != n_out:
        raise SimulationError(
            f"{plant.name}: produced {filled} of {n_out} output samples (event handling error)"
        )
    if not np.all(np.isfinite(ys)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(ys), axis=1))[0])
        raise SimulationError(f"{plant.name}: state is not finite at t = {grid[bad]:.6g} s")

    return _assemble(
        plant,
        controller if not sampled else _Held(loop.samples),
        reference,
        grid,
        ys,
        use_err,
        event_log,
        activations,
        opts,
        stats,
        segments,
        wall,
    )


class _Held:
    """The torques a sampled controller held, as a function of time (for outputs)."""

    def __init__(self, samples: list[tuple[float, np.ndarray]]) -> None:
        self.times = np.array([t for t, _ in samples])
        self.torques = [tau for _, tau in samples]

    def __call__(
        self, t: float, q: np.ndarray, v: np.ndarray, desired: object = None
    ) -> np.ndarray:
        k = int(np.searchsorted(self.times, t + 1e-12, side="right")) - 1
        return self.torques[max(k, 0)]

    def sample(self, t: np.ndarray) -> np.ndarray:
        """The held torque at every time of ``t`` (m,), (m, nv): as ``__call__``, at once."""
        k = np.searchsorted(self.times, t + 1e-12, side="right") - 1
        return np.asarray(self.torques, dtype=float)[np.maximum(k, 0)]


def _output_torques(
    controller: Controller | None,
    reference: JointReference | None,
    grid: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
    desired: Desired,
) -> np.ndarray:
    """The motor torque at every output sample, (m, nv).

    A computed-torque controller is evaluated on all samples at once (its
    batched law, without counting saturations); others sample by sample.
    """
    tau = np.zeros_like(q)
    if controller is None:
        return tau
    if isinstance(controller, _Held):
        return controller.sample(grid)
    if isinstance(controller, ComputedTorque):
        if reference is None:
            desired = controller.reference.sample(grid)
        batch = ComputedTorqueBatch([controller])
        return batch.torque(np.zeros(grid.size, dtype=np.intp), q, v, desired, count=False)
    saturations_before = getattr(controller, "saturations", None)
    for n in range(grid.size):
        d = (desired[0][n], desired[1][n], desired[2][n]) if reference is not None else None
        tau[n] = controller(grid[n], q[n], v[n], d)
    if saturations_before is not None:
        controller.saturations = saturations_before  # type: ignore[attr-defined]
    return tau


def _assemble(
    plant: Leg,
    controller: Controller | None,
    reference: JointReference | None,
    grid: np.ndarray,
    ys: np.ndarray,
    use_err: bool,
    event_log: list[tuple[float, str]],
    activations: list[tuple[float, float]],
    opts: IntegratorOptions,
    counters: IntegrationStats,
    segments: int,
    wall: float,
) -> SimulationResult:
    nv = plant.nv
    if reference is not None:
        q_des, v_des, a_des = reference.sample(grid)
    else:
        q_des = v_des = a_des = np.full((grid.size, nv), np.nan)
    q = ys[:, :nv] + (q_des if use_err else 0.0)
    v = ys[:, nv:] + (v_des if use_err else 0.0)
    tau = _output_torques(controller, reference, grid, q, v, (q_des, v_des, a_des))
    # the layers and the stop on every sample at once (their batched laws, one member)
    member = np.zeros(grid.size, dtype=np.intp)
    tau_layers = np.zeros((grid.size, nv))
    LayerStack([plant.layers]).add_torque(member, q, v, tau_layers)
    stop = plant.stop
    if stop is not None:
        stops = KneeStopBatch([stop])
        pen, delta_dot = stops.penetration(member, q, v)
        engaged = stop.engaged_mask(q, v)
        stop_torque = stops.force(member, q, v, (pen, delta_dot))
    else:
        pen = np.full(grid.size, np.nan)
        engaged = np.zeros(grid.size, dtype=bool)
        stop_torque = np.zeros(grid.size)
    stats = {
        "method": METHODS[resolve_method(opts, None)].description,
        "rtol": opts.rtol,
        "atol": opts.atol,
        "rhs_evaluations": counters.rhs_evaluations,
        "accepted_steps": counters.accepted_steps,
        "rejected_steps": counters.rejected_steps,
        "segments": segments,
        "events": len(event_log),
        "events_restart_integration": not bool(
            getattr(controller, "cancels", None) and controller.cancels(plant.stop)  # type: ignore[union-attr]
        ),
        "error_coordinates": use_err,
        "wall_time_s": wall,
        "real_time_factor": float(grid[-1] / wall) if wall > 0 else math.inf,
    }
    return SimulationResult(
        plant.name,
        plant.joints.names,
        grid,
        q,
        v,
        q_des,
        v_des,
        a_des,
        tau,
        tau_layers,
        engaged,
        stop_torque,
        pen,
        activations,
        event_log,
        stats,
    )
