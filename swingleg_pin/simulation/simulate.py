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

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import cast

import numpy as np

from swingleg_pin.control.computed_torque import ComputedTorque, ComputedTorqueBatch
from swingleg_pin.errors import (
    IntegrationError,
    InvalidParameterError,
    ResourceLimitError,
    SimulationError,
    SwingLegError,
    WorkBudgetError,
)
from swingleg_pin.forces import KneeStop, KneeStopBatch, LayerStack, LimitStop
from swingleg_pin.leg import Leg
from swingleg_pin.limits import MAX_CONTROL_UPDATES, RHS_BUDGET_BASE, RHS_BUDGET_PER_S
from swingleg_pin.reference.gait import JointReference
from swingleg_pin.simulation.closed_loop import ClosedLoop, floating_point_traps, stop_event
from swingleg_pin.simulation.integrator import METHODS, EventFunction, IntegrationStats, integrate
from swingleg_pin.simulation.records import (
    Controller,
    Desired,
    IntegratorOptions,
    SimulationResult,
    cancels_stop,
    output_samples,
)
from swingleg_pin.validation import positive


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
    if control_period is not None:
        positive(control_period, "control period (s)")
        updates = duration / control_period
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
    passive = events and not sampled and cancels_stop(controller, stop)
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
        stop_event(stop, reference if use_err else None, nv)
        if plan.events and stop is not None
        else None
    )
    # joint-limit stops are located too, beside the knee stop; with them every stop's switch
    # is an event the run restarts at, even for a controller that cancels the stops (whose
    # closed loop does not switch there: restarting is then only a cost, not a need)
    limits = located_limit_stops(plant) if plan.events else []
    contacts = _Contacts(stop, limits, reference if use_err else None, nv)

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
    contacts.start(y)
    segments = 0
    stats = IntegrationStats()
    start_wall = time.perf_counter()
    n_control = 0
    passive: list[tuple[float, float]] | None = [] if plan.passive_events and not limits else None
    method = METHODS[resolve_method(opts, plan)]
    work = method.work(y.size)  # one work space for every segment

    # one errstate for the whole run, not one a control period
    with floating_point_traps():
        if sampled:
            loop.sample_controller(0.0, y)
        while True:
            segments += 1
            t_end = duration
            if control_period is not None:
                t_end = min(duration, (n_control + 1) * control_period)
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
                    event=event
                    if not contacts.limits
                    else contacts.event(engaged_since is not None),
                    # the only crossing possible is out of the current side
                    event_direction=(
                        1.0 if contacts.limits else -1.0 if engaged_since is not None else 1.0
                    ),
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
            # a stop engaged or released: log it and restart exactly there
            which = contacts.switched(t, y, engaged_since is not None)
            if which is not None:  # a limit stop's
                event_log.append((t, contacts.toggle(which, t)))
            elif engaged_since is None:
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
    stop_contacts = contacts.finish(activations, float(duration))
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
        stop_contacts,
    )


def located_limit_stops(plant: Leg) -> list[LimitStop]:
    """The plant's joint-limit stops, whose engagements a run locates as events."""
    return [layer for layer in plant.layers if isinstance(layer, LimitStop)]


class _Contacts:
    """The contacts of a run's limit stops, located beside the knee stop's.

    With limit stops, the run's event function is ``H = max_i s_i g_i`` over every
    stop ``i`` (the knee stop's and each limit stop's switching function, ``s_i =
    -1`` while the stop pushes, +1 otherwise): every term is <= 0 on the current
    side, so ``H`` crosses zero upward exactly when the first stop engages or
    releases; the stop whose term is largest there is the one that switched.
    """

    def __init__(
        self,
        knee: KneeStop | None,
        limits: list[LimitStop],
        reference: JointReference | None,
        nv: int,
    ) -> None:
        self.limits = limits
        self.stops: list[KneeStop] = ([knee] if knee is not None else []) + list(limits)
        self.knee = knee
        self.g = [stop_event(s, reference, nv) for s in self.stops] if limits else []
        self.since: list[float | None] = [None] * len(self.stops)
        self.done: dict[str, list[tuple[float, float]]] = {s.name: [] for s in self.limits}

    def start(self, y: np.ndarray) -> None:
        """Which limit stops push at ``t = 0`` (the knee stop's state is the run's own)."""
        for i, g in enumerate(self.g):
            if self.stops[i] is not self.knee and g.scalar(0.0, y) > 0.0:
                self.since[i] = 0.0

    def _signs(self, knee_engaged: bool) -> np.ndarray:
        """``s_i``: -1 for every stop that pushes now, +1 for the others."""
        pushing = [knee_engaged if stop is self.knee else since is not None
                   for stop, since in zip(self.stops, self.since, strict=True)]  # fmt: skip
        return np.where(pushing, -1.0, 1.0)

    def event(self, knee_engaged: bool) -> EventFunction:
        """``H`` for the current side of every stop."""
        signs = self._signs(knee_engaged)
        gs = self.g

        def h(t: np.ndarray, y: np.ndarray) -> np.ndarray:
            return np.max(np.array([sign * g(t, y) for sign, g in zip(signs, gs, strict=True)]),
                          axis=0)  # fmt: skip

        def scalar(t: float, y: np.ndarray) -> float:
            return max(sign * g.scalar(t, y) for sign, g in zip(signs, gs, strict=True))

        event = cast(EventFunction, h)
        event.scalar = scalar
        return event

    def switched(self, t: float, y: np.ndarray, knee_engaged: bool) -> int | None:
        """The limit stop that switched at the event ``(t, y)`` (None: the knee stop)."""
        if not self.limits:
            return None
        signs = self._signs(knee_engaged)
        values = [sign * g.scalar(t, y) for sign, g in zip(signs, self.g, strict=True)]
        i = int(np.argmax(values))
        return None if self.stops[i] is self.knee else i

    def toggle(self, i: int, t: float) -> str:
        """Engage or release limit stop ``i`` at ``t``; the event's kind."""
        name = self.stops[i].name
        start = self.since[i]
        if start is None:
            self.since[i] = t
            return f"engage {name}"
        self.done[name].append((start, t))
        self.since[i] = None
        return f"release {name}"

    def finish(
        self, knee: list[tuple[float, float]], duration: float
    ) -> dict[str, list[tuple[float, float]]]:
        """Every located stop's contacts (open ones closed at ``duration``)."""
        for i, stop in enumerate(self.stops):
            start = self.since[i]
            if stop is not self.knee and start is not None:
                self.done[stop.name].append((start, duration))
        out = {self.knee.name: list(knee)} if self.knee is not None else {}
        return out | self.done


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
    if saturations_before is not None:  # replaying the outputs counts no saturations
        setattr(controller, "saturations", saturations_before)  # noqa: B010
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
    stop_contacts: dict[str, list[tuple[float, float]]] | None = None,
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
        "events_restart_integration": bool(located_limit_stops(plant))
        or not cancels_stop(controller, plant.stop),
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
        stop_contacts if stop_contacts is not None else {},
    )
