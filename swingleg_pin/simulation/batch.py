"""Many runs stepped together: the batched simulator.

:func:`simulate_batch` integrates N runs (:class:`BatchMember`) in lockstep:
each pass of its loop tries one Dormand-Prince 5(4) step of every unfinished
member, and every stage of those steps is one batched right-hand side:
``rneaInParallel`` for the computed-torque controllers, the force layers
vectorized (:meth:`~swingleg_pin.forces.ForceLayer.batch`), the references
vectorized (:class:`~swingleg_pin.reference.batch.ReferenceBatch`), and
``abaInParallel`` for the plants (one ``ModelPool`` per distinct model).

What each member keeps for itself: its step size and error control (its own
rtol, atol, max step), its stop events (engagement and no-adhesion release,
located on its own interpolant and landed on by redoing its step, exactly as
:func:`~swingleg_pin.simulation.simulate` does), its control instants, output
grid, work budget and failure. A member that finishes or fails leaves the
active set; the others go on. The per-member bookkeeping is array arithmetic;
only members with an event in the step, a control instant (a sampled
controller is called member by member: the consensus controller's gains need
``computeABADerivatives``, which has no batched version) or a failure are
handled one by one in Python.

Every operation is either elementwise over members or a per-member call, so a
member's result does not depend on the batch's size or order (bit for bit);
it equals the scalar :func:`~swingleg_pin.simulation.simulate` of that member
to the integrator's rounding (the same algorithm; the batched Pinocchio calls
and the vectorized layers and references round differently in the last bits).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np

from swingleg_pin.control.computed_torque import ComputedTorque, ComputedTorqueBatch
from swingleg_pin.errors import (
    DivergenceError,
    InvalidParameterError,
    SimulationError,
    StepSizeUnderflowError,
    SwingLegError,
    WorkBudgetError,
)
from swingleg_pin.forces import KneeStopBatch, LayerStack
from swingleg_pin.leg import Leg
from swingleg_pin.pools import ModelPools
from swingleg_pin.reference.batch import ReferenceBatch
from swingleg_pin.reference.fourier import FourierSeries
from swingleg_pin.reference.gait import JointReference
from swingleg_pin.simulation.integrator import (
    _A,
    _B,
    _C,
    _E,
    _MAX_FACTOR,
    _MAX_LANDINGS,
    _MIN_FACTOR,
    _ORDER_EXP,
    _P,
    _SAFETY,
)
from swingleg_pin.simulation.simulate import (
    Controller,
    IntegratorOptions,
    RunPlan,
    SimulationResult,
    floating_point_traps,
    plan_run,
    resolve_method,
)

# how each member's motor torque is computed
_PASSIVE, _COMPUTED_TORQUE, _HELD, _OTHER = 0, 1, 2, 3


@dataclass
class BatchMember:
    """One run of a batch: the arguments :func:`~swingleg_pin.simulation.simulate` takes.

    Attributes:
        plant: the simulated leg (with its force layers).
        controller: motor torque; ``None`` = passive. Continuous
            :class:`~swingleg_pin.control.ComputedTorque` controllers are
            vectorized; others are called member by member.
        duration: end time (s).
        reference: desired trajectory (error coordinates, outputs).
        q0, v0: initial state; default the reference at t = 0 (else zero).
        control_period: sampling period of the controller (s), or None.
        options: integrator settings; ``None`` = the batch's.
    """

    plant: Leg
    controller: Controller | None
    duration: float
    reference: JointReference | None = None
    q0: np.ndarray | None = None
    v0: np.ndarray | None = None
    control_period: float | None = None
    options: IntegratorOptions | None = None


@dataclass
class BatchResult:
    """Outcomes of :func:`simulate_batch`, in member order.

    Attributes:
        outcomes: member ``j``'s :class:`SimulationResult`, or the
            :class:`~swingleg_pin.errors.SimulationError` it failed with.
        stats: the batch's counters: ``members``, ``failed``, ``passes`` (lockstep
            iterations), ``wall_time_s``, ``threads``.
    """

    outcomes: list[SimulationResult | SimulationError]
    stats: dict[str, object] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.outcomes)

    def __iter__(self) -> Iterator[SimulationResult | SimulationError]:
        return iter(self.outcomes)

    @property
    def failed(self) -> list[int]:
        """Indices of the members that failed."""
        return [j for j, o in enumerate(self.outcomes) if isinstance(o, SimulationError)]

    def result(self, j: int) -> SimulationResult:
        """Member ``j``'s result, or raise the error it failed with."""
        outcome = self.outcomes[j]
        if isinstance(outcome, SimulationError):
            raise outcome
        return outcome

    def results(self) -> list[SimulationResult]:
        """Every member's result; raises the first member's error if any failed."""
        return [self.result(j) for j in range(len(self.outcomes))]


def simulate_batch(
    members: Sequence[BatchMember],
    options: IntegratorOptions | None = None,
    threads: int = 1,
    progress: Callable[[int, int, int], None] | None = None,
) -> BatchResult:
    """Simulate many runs together; each as :func:`~swingleg_pin.simulation.simulate` would.

    Args:
        members: the runs; all legs must have the same number of coordinates
            (different models of that structure are fine: one ``ModelPool`` each).
        options: integrator settings of members that have none of their own.
        threads: OpenMP threads of Pinocchio's batched calls.
        progress: called as ``progress(finished, failed, total)`` when a member ends.

    Returns:
        a :class:`BatchResult`: one result or error per member, in order.

    Raises:
        InvalidParameterError (or the error :func:`simulate` raises for it),
            before any work, for a member whose arguments are invalid; the
            message starts with ``batch member j``.

    Example:
        Three passive swings of the fixed leg from different states:

        >>> from swingleg_pin import load_leg
        >>> from swingleg_pin.simulation import BatchMember, simulate_batch
        >>> leg = load_leg("fixed")
        >>> runs = [BatchMember(leg, None, 0.5, q0=[a, -0.6], v0=[0.0, 0.0]) for a in (0.1, 0.3)]
        >>> batch = simulate_batch(runs)
        >>> [len(r.activations) for r in batch.results()]
        [1, 1]
    """
    if not members:
        raise InvalidParameterError("simulate_batch needs at least one member")
    return _Lockstep(list(members), options or IntegratorOptions(), threads, progress).run()


def simulate_by_structure(
    members: Sequence[BatchMember], threads: int = 1
) -> list[SimulationResult | SimulationError]:
    """:func:`simulate_batch` over members of any sizes: one batch per number of coordinates.

    Returns each member's outcome (result or error) in the members' order.
    """
    groups: dict[int, list[int]] = {}
    for j, m in enumerate(members):
        groups.setdefault(m.plant.nv, []).append(j)
    out: list[SimulationResult | SimulationError | None] = [None] * len(members)
    for rows in groups.values():
        batch = simulate_batch([members[j] for j in rows], threads=threads)
        for j, outcome in zip(rows, batch.outcomes, strict=True):
            out[j] = outcome
    return out  # type: ignore[return-value]


def _reference_key(ref: JointReference) -> tuple:
    """A key equal for references that sample alike (Fourier: by coefficients)."""
    series = ref.series
    if not isinstance(series, FourierSeries):
        return ("id", id(ref))
    parts = (series.mean, series.cos, series.sin, ref._drift)
    return ("fourier", series.period, *(np.ascontiguousarray(x).tobytes() for x in parts))


def _cancels_stop(member: BatchMember) -> bool:
    cancels = getattr(member.controller, "cancels", None)
    return bool(cancels and cancels(member.plant.stop))


def _prefixed(exc: SwingLegError, j: int) -> SwingLegError:
    exc.args = (f"batch member {j}: {exc.args[0] if exc.args else exc}",)
    return exc


def _rms_rows(x: np.ndarray) -> np.ndarray:
    """Per-row root mean square of (m, n), summed column by column (order fixed)."""
    total = x[:, 0] * x[:, 0]
    for c in range(1, x.shape[1]):
        total = total + x[:, c] * x[:, c]
    return np.sqrt(total / x.shape[1])


#: x-derivative factors of the dense output's coefficients (x, x^2, x^3, x^4)
_DERIVATIVE = np.array([1.0, 2.0, 3.0, 4.0])


def _switching_law(
    s: np.ndarray,
    position: np.ndarray,
    k: np.ndarray,
    c: np.ndarray,
    qi: np.ndarray,
    vi: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The stop's switching function from the knee's angle and rate, elementwise.

    As :meth:`~swingleg_pin.forces.KneeStop.switching_function`:
    ``g = min(k delta, k delta + c delta_dot)`` (``delta`` where ``k = 0``), with
    ``delta = s (q - position)``, ``delta_dot = s v``.

    Returns:
        ``(g, delta, k delta, k delta + c delta_dot)``.
    """
    delta = s * (qi - position)
    spring = k * delta
    both = spring + c * (s * vi)
    return np.where(k == 0.0, delta, np.minimum(spring, both)), delta, spring, both


def _weighted(weights: np.ndarray, K: np.ndarray) -> np.ndarray:
    """``sum_j w_j K_j`` of stacked stages (j, m, n), each element summed in stage order."""
    return np.einsum("j,jmn->mn", weights, K)


def _interpolate(y: np.ndarray, h: np.ndarray, Q: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The dense output ``y + h x (Q_0 + x (Q_1 + x (Q_2 + x Q_3)))`` of rows, (m, n).

    ``Q`` is (4, m, n); ``x`` (m,) the rows' step fractions.
    """
    xc = x[:, None]
    return y + (h * x)[:, None] * (Q[0] + xc * (Q[1] + xc * (Q[2] + xc * Q[3])))


class _Lockstep:
    """The batched simulator's state: arrays over members, one loop for all."""

    def __init__(
        self,
        members: list[BatchMember],
        default: IntegratorOptions,
        threads: int,
        progress: Callable[[int, int, int], None] | None,
    ) -> None:
        self.members = members
        self.progress = progress
        n_members = len(members)
        self.N = n_members
        self.opts = [m.options or default for m in members]
        plans: list[RunPlan] = []
        for j, (m, opts) in enumerate(zip(members, self.opts, strict=True)):
            try:
                plans.append(
                    plan_run(
                        m.plant,
                        m.controller,
                        m.duration,
                        m.reference,
                        m.q0,
                        m.v0,
                        opts,
                        m.control_period,
                    )
                )
            except SwingLegError as exc:
                raise _prefixed(exc, j) from None
        self.plans = plans
        for j, opts in enumerate(self.opts):
            if resolve_method(opts, plans[j]) != "dopri5":
                raise InvalidParameterError(
                    f"batch member {j}: the batched simulator integrates with dopri5; the "
                    f"member's options ask for {opts.method!r} (rtol {opts.rtol:g})"
                )
        self.plant_pools = ModelPools([m.plant.model for m in members], threads)
        nv = self.nv = self.plant_pools.nv
        self.n = 2 * nv
        self.threads = threads
        self.plant_layers = LayerStack([m.plant.layers for m in members])
        self._stop_only = all(
            len(m.plant.layers) == 1 and m.plant.layers[0] is m.plant.stop for m in members
        )
        self.err_refs = ReferenceBatch(
            [
                m.reference if p.error_coordinates else None
                for m, p in zip(members, plans, strict=True)
            ],
            nv,
        )
        # motor torque
        mode = np.full(n_members, _PASSIVE, dtype=np.int8)
        for j, (m, p) in enumerate(zip(members, plans, strict=True)):
            if p.sampled:
                mode[j] = _HELD
            elif isinstance(m.controller, ComputedTorque):
                mode[j] = _COMPUTED_TORQUE
            elif m.controller is not None:
                mode[j] = _OTHER
        self.mode = mode
        self.uniform = int(mode[0]) if np.all(mode == mode[0]) else None
        ct_members = np.flatnonzero(mode == _COMPUTED_TORQUE)
        self.ct_local = np.full(n_members, -1, dtype=np.intp)
        self.ct_local[ct_members] = np.arange(ct_members.size)
        self.ct: ComputedTorqueBatch | None = None
        self.ct_same_as_err = False
        self.ct_refs: ReferenceBatch | None = None
        if ct_members.size:
            ctls = [members[j].controller for j in ct_members.tolist()]
            assert all(isinstance(c, ComputedTorque) for c in ctls)
            self.ct = ComputedTorqueBatch(ctls, threads)
            own = [c.reference for c in ctls]
            # the desired motion a continuous controller sees: the run's reference in
            # error coordinates (as simulate passes it), else the controller's own
            rhs_refs = [
                members[j].reference if plans[j].error_coordinates else own[i]
                for i, j in enumerate(ct_members.tolist())
            ]
            self.ct_same_as_err = all(
                plans[j].error_coordinates for j in ct_members.tolist()
            ) and bool(self.err_refs.any)
            self.ct_refs = ReferenceBatch(rhs_refs, nv)
        self.held = np.zeros((n_members, nv))
        self.samples: list[list[tuple[float, np.ndarray]]] = [[] for _ in members]
        # the knee stops (events and outputs)
        stops = [m.plant.stop for m in members]
        has_stop = np.array([s is not None for s in stops])
        self.stop_local = np.full(n_members, -1, dtype=np.intp)
        self.stop_local[has_stop] = np.arange(int(has_stop.sum()))
        self.stops = KneeStopBatch([s for s in stops if s is not None]) if has_stop.any() else None
        knee = np.array([0 if st is None else st.index for st in stops], dtype=np.intp)
        self._switching_rows: tuple[np.ndarray, ...] | None = None
        self.knee_refs = ReferenceBatch(self.err_refs.references, nv, coordinate=knee)
        self.knee_index = knee
        self.knee_state: tuple[np.ndarray, np.ndarray] = (np.zeros(0), np.zeros(0))
        self.has_event = np.array([p.events for p in plans])
        self.passive = np.array([p.passive_events for p in plans])
        # options, per member
        self.rtol = np.array([o.rtol for o in self.opts])
        self.atol = np.array([o.atol for o in self.opts])
        self.max_step = np.array([o.max_step for o in self.opts])
        self.spacing = np.array([o.event_spacing for o in self.opts])
        self.bound = np.array([o.state_bound for o in self.opts])
        self.after_event = np.array(
            [
                math.nan if o.first_step_after_event is None else o.first_step_after_event
                for o in self.opts
            ]
        )
        self.budget = np.array([p.rhs_budget for p in plans])
        self.duration = np.array([float(m.duration) for m in members])
        self.period = np.array(
            [math.inf if m.control_period is None else float(m.control_period) for m in members]
        )
        # outputs: every member's grid and states, end to end
        self.n_out = np.array([p.samples for p in plans], dtype=np.intp)
        self.offset = np.concatenate(([0], np.cumsum(self.n_out)[:-1])).astype(np.intp)
        self.grid = np.concatenate([p.grid for p in plans])
        self.dt = np.array([o.output_dt for o in self.opts])
        self.ys = np.full((int(self.n_out.sum()), self.n), np.nan)
        self.filled = np.zeros(n_members, dtype=np.intp)
        # integration state
        self.t = np.zeros(n_members)
        self.y = np.zeros((n_members, self.n))
        for j, p in enumerate(plans):
            self.y[j] = self._from_state(j, 0.0, p.q0, p.v0)
        self.h = np.zeros(n_members)
        self.first = np.ones(n_members, dtype=bool)  # no step size yet: estimate one
        self.start = np.ones(n_members, dtype=bool)  # a segment starts: evaluate K0
        self.K0 = np.zeros((n_members, self.n))
        self.g_old = np.zeros(n_members)
        self.t_end = np.minimum(self.duration, self.period)
        self.n_control = np.zeros(n_members, dtype=np.int64)
        self.landings = np.zeros(n_members, dtype=np.int64)
        self.h_free = np.zeros(n_members)
        self.last = np.zeros(n_members)
        self.status = np.zeros(n_members, dtype=np.int8)  # 0 running, 1 done, 2 failed
        self.rhs_count = np.zeros(n_members, dtype=np.int64)
        self.accepted = np.zeros(n_members, dtype=np.int64)
        self.rejected = np.zeros(n_members, dtype=np.int64)
        self.just_rejected = np.zeros(n_members, dtype=bool)
        self.segments = np.zeros(n_members, dtype=np.int64)
        self.engaged = np.zeros(n_members, dtype=bool)
        self.engaged_since = np.zeros(n_members)
        self.event_log: list[list[tuple[float, str]]] = [[] for _ in members]
        self.activations: list[list[tuple[float, float]]] = [[] for _ in members]
        self.crossings: list[list[tuple[float, float]]] = [[] for _ in members]
        self.errors: dict[int, SimulationError] = {}
        self.passes = 0

    # ------------------------------------------------------------ the model
    def _from_state(self, j: int, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        if self.plans[j].error_coordinates:
            qd, vd, _ = self.members[j].reference.evaluate(t)  # type: ignore[union-attr]
            return np.concatenate((q - qd, v - vd))
        return np.concatenate((q, v))

    def _to_state(self, j: int, t: float, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        nv = self.nv
        if self.plans[j].error_coordinates:
            qd, vd, _ = self.members[j].reference.evaluate(t)  # type: ignore[union-attr]
            return qd + y[:nv], vd + y[nv:]
        return y[:nv].copy(), y[nv:].copy()

    def _torque(
        self,
        rows: np.ndarray,
        t: np.ndarray,
        q: np.ndarray,
        v: np.ndarray,
        desired: tuple[np.ndarray, np.ndarray, np.ndarray] | None,
    ) -> np.ndarray:
        """Motor torque of the rows inside a right-hand side, (m, nv)."""
        uniform = self.uniform
        if uniform == _PASSIVE:
            return np.zeros_like(q)
        if uniform == _HELD:
            return self.held[rows]
        if uniform == _COMPUTED_TORQUE:  # every member: its own index
            return self._ct_torque(rows, t, q, v, desired, self.ct_refs)
        tau = np.zeros_like(q)
        mode = self.mode[rows]
        sel = np.flatnonzero(mode == _COMPUTED_TORQUE)
        if sel.size:
            part = None if desired is None else tuple(d[sel] for d in desired)
            tau[sel] = self._ct_torque(
                self.ct_local[rows[sel]], t[sel], q[sel], v[sel], part, self.ct_refs
            )
        sel = np.flatnonzero(mode == _HELD)
        if sel.size:
            tau[sel] = self.held[rows[sel]]
        for r in np.flatnonzero(mode == _OTHER).tolist():
            j = int(rows[r])
            ctl = self.members[j].controller
            assert ctl is not None
            if self.plans[j].error_coordinates:
                assert desired is not None
                tau[r] = ctl(float(t[r]), q[r], v[r], (desired[0][r], desired[1][r], desired[2][r]))
            else:
                tau[r] = ctl(float(t[r]), q[r], v[r])
        return tau

    def _ct_torque(
        self,
        local: np.ndarray,
        t: np.ndarray,
        q: np.ndarray,
        v: np.ndarray,
        desired: tuple[np.ndarray, ...] | None,
        refs: ReferenceBatch | None,
        count: bool = True,
    ) -> np.ndarray:
        assert self.ct is not None and refs is not None
        if desired is None or not self.ct_same_as_err or refs is not self.ct_refs:
            desired = refs.evaluate(local, t)
        return self.ct.torque(local, q, v, desired, count)  # type: ignore[arg-type]

    def _rhs(
        self,
        rows: np.ndarray,
        t: np.ndarray,
        Y: np.ndarray,
        out: np.ndarray | None = None,
        keep_knee: bool = False,
    ) -> np.ndarray:
        """``y'`` of the rows (members ``rows``) at their times ``t``, (m, n) (into ``out``).

        ``keep_knee``: keep the rows' knee angle and rate in :attr:`knee_state`
        (a step's end: its stop's switching function there needs no new reference).
        """
        nv = self.nv
        q, v = Y[:, :nv], Y[:, nv:]
        desired = None
        if self.err_refs.any:
            desired = self.err_refs.evaluate(rows, t)
            q, v = desired[0] + q, desired[1] + v
        if keep_knee:
            r, i = np.arange(rows.size), self.knee_index[rows]
            self.knee_state = (q[r, i], v[r, i])
        tau = self._torque(rows, t, q, v, desired)  # a new array: the layers add to it
        if self.plant_layers:
            self.plant_layers.add_torque(rows, q, v, tau)
        a = self.plant_pools.aba(rows, q, v, tau)
        if out is None:
            out = np.empty_like(Y)
        out[:, :nv] = Y[:, nv:]
        if desired is not None:
            np.subtract(a, desired[2], out=out[:, nv:])
        else:
            out[:, nv:] = a
        return out

    def _switching(self, rows: np.ndarray, t: np.ndarray, Y: np.ndarray) -> np.ndarray:
        """The stop's switching function ``g`` of the rows (all with a stop), (m,).

        As :meth:`~swingleg_pin.forces.KneeStop.switching_function`, on the knee
        coordinate alone (its desired motion added back in error coordinates).
        """
        _, r, i, *_ = self._stop_rows(rows)
        qi, vi = Y[r, i], Y[r, self.nv + i]
        if self.knee_refs.any:
            qk, vk, _ = self.knee_refs.evaluate(rows, t)
            qi, vi = qk[:, 0] + qi, vk[:, 0] + vi
        return self._switching_of(rows, qi, vi)

    def _switching_of(self, rows: np.ndarray, qi: np.ndarray, vi: np.ndarray) -> np.ndarray:
        """``g`` of the rows from their knee's angle and rate ``qi``, ``vi`` (rad, rad/s), (m,)."""
        *_, s, position, k, c = self._stop_rows(rows)
        return _switching_law(s, position, k, c, qi, vi)[0]

    def _stop_rows(self, rows: np.ndarray) -> tuple[np.ndarray, ...]:
        """``(rows, arange, index, direction, position, k, c)`` of the rows' stops.

        Those of the latest ``rows`` array (the same object) are kept: a root
        search evaluates the same rows many times.
        """
        cached = self._switching_rows
        if cached is None or cached[0] is not rows:
            assert self.stops is not None
            stops, local = self.stops, self.stop_local[rows]
            cached = (
                rows,
                np.arange(rows.size),
                stops.index[local],
                stops.direction[local],
                stops.position[local],
                stops.k[local],
                stops.c[local],
            )
            self._switching_rows = cached
        return cached

    # ----------------------------------------------------------- failures
    def _fail(self, j: int, exc: Exception) -> None:
        """End member ``j`` with the error :func:`simulate` would raise."""
        name = self.members[j].plant.name
        if isinstance(exc, WorkBudgetError):
            error: SimulationError = exc.named(name)
        else:
            t_fail = getattr(exc, "t", float(self.t[j]))
            y_fail = getattr(exc, "y", self.y[j])
            q, v = self._to_state(j, t_fail, y_fail)
            error = SimulationError(
                f"{name}: simulation diverged near t = {t_fail:.6g} s (state q = "
                f"{np.array2string(q, precision=4)}, v = {np.array2string(v, precision=4)}): "
                f"{exc}"
            )
        self.errors[j] = error
        self.status[j] = 2
        self._report()

    def _report(self) -> None:
        if self.progress is not None:
            self.progress(int(np.sum(self.status == 1)), int(np.sum(self.status == 2)), self.N)

    # ------------------------------------------------------------ outputs
    def _count_reached(self, rows: np.ndarray, t_stop: np.ndarray) -> np.ndarray:
        """Per row: how many of its member's output times are ``<= t_stop``."""
        n_out, off = self.n_out[rows], self.offset[rows]
        k = np.clip(np.floor(t_stop / self.dt[rows]).astype(np.intp), 0, n_out - 1)
        # the estimate is off by at most one sample (grid[k] = k dt, rounded)
        down = self.grid[off + k] > t_stop
        k = np.where(down & (k > 0), k - 1, k)
        nxt = np.minimum(k + 1, n_out - 1)
        up = (k + 1 < n_out) & (self.grid[off + nxt] <= t_stop)
        k = np.where(up, k + 1, k)
        return np.where(self.grid[off + k] <= t_stop, k + 1, k)

    def _fill(
        self,
        rows: np.ndarray,
        t0: np.ndarray,
        y0: np.ndarray,
        h: np.ndarray,
        Q: np.ndarray | None,
        t_stop: np.ndarray,
        y_stop: np.ndarray,
    ) -> None:
        """Write the outputs of rows' steps ``(t0, t0 + h]`` up to ``t_stop`` (dense output)."""
        stop = self._count_reached(rows, t_stop)
        count = stop - self.filled[rows]
        sel = np.flatnonzero(count > 0)
        if not sel.size:
            return
        c = count[sel]
        rep = np.repeat(sel, c)
        first = np.repeat(np.cumsum(c) - c, c)
        idx = self.filled[rows[rep]] + (np.arange(rep.size) - first)
        where = self.offset[rows[rep]] + idx
        gt = self.grid[where]
        if Q is None:  # the one output is at the step's end
            values = y_stop[rep]
        else:
            x = (gt - t0[rep]) / h[rep]
            values = _interpolate(y0[rep], h[rep], np.take(Q, rep, axis=1), x)
            at_end = gt == t_stop[rep]
            if at_end.any():
                values[at_end] = y_stop[rep[at_end]]
        self.ys[where] = values
        self.filled[rows[sel]] = stop[sel]

    # ----------------------------------------------------------- segments
    def _start_segments(self, rows: np.ndarray) -> None:
        """Evaluate ``K0`` (and a first step size, the first time) where segments start."""
        t, y = self.t[rows], self.y[rows]
        f0 = self._rhs(rows, t, y)
        self.rhs_count[rows] += 1
        self.K0[rows] = f0
        bad = ~np.all(np.isfinite(f0), axis=1)
        first = self.first[rows] & ~bad
        if first.any():
            r = rows[first]
            yf, ff, tf = y[first], f0[first], t[first]
            atol, rtol = self.atol[r], self.rtol[r]
            scale = atol[:, None] + rtol[:, None] * np.abs(yf)
            d0, d1 = _rms_rows(yf / scale), _rms_rows(ff / scale)
            small = (d0 < 1e-5) | (d1 < 1e-5)
            h0 = np.where(small, 1e-6, 0.01 * d0 / np.where(small, 1.0, d1))
            f1 = self._rhs(r, tf + h0, yf + h0[:, None] * ff)
            self.rhs_count[r] += 1
            d2 = _rms_rows((f1 - ff) / scale) / h0
            dmax = np.maximum(d1, d2)
            h1 = np.where(
                dmax <= 1e-15,
                np.maximum(1e-6, h0 * 1e-3),
                (0.01 / np.where(dmax <= 1e-15, 1.0, dmax)) ** 0.2,
            )
            self.h[r] = np.where(
                d0 < 1e-5, np.minimum(self.max_step[r], h1), np.minimum(100 * h0, h1)
            )
            self.first[r] = False
        ev = self.has_event[rows] & ~bad
        if ev.any():
            self.g_old[rows[ev]] = self._switching(rows[ev], t[ev], y[ev])
        self.landings[rows] = 0
        self.just_rejected[rows] = False
        self.h_free[rows] = self.h[rows]
        self.last[rows] = self.h[rows]
        self.segments[rows] += 1
        self.start[rows] = False
        for j in rows[bad].tolist():
            self._fail(j, FloatingPointError("right-hand side is not finite"))

    def _segment_end(self, j: int) -> None:
        """Member ``j`` reached its segment's end: done, or a control instant."""
        if self.t[j] >= self.duration[j]:
            self.status[j] = 1
            self._report()
            return
        self.n_control[j] += 1
        self._sample_controller(j)
        if self.status[j] != 0:
            return
        self.t_end[j] = min(self.duration[j], (self.n_control[j] + 1) * self.period[j])
        self.h[j] = self.last[j]
        self.start[j] = True

    def _sample_controller(self, j: int) -> None:
        """Call member ``j``'s sampled controller and hold its torque (as :class:`ClosedLoop`)."""
        m = self.members[j]
        t = float(self.t[j])
        q, v = self._to_state(j, t, self.y[j])
        name = m.plant.name
        try:
            with floating_point_traps():  # as simulate's
                tau = m.controller(t, q, v) if m.controller is not None else np.zeros(self.nv)
        except (SwingLegError, FloatingPointError) as exc:
            self.errors[j] = SimulationError(
                f"{name}: controller failed at t = {t:.6g} s (q = "
                f"{np.array2string(q, precision=4)}, v = {np.array2string(v, precision=4)}): {exc}"
            )
            self.status[j] = 2
            self._report()
            return
        if not np.all(np.isfinite(tau)):
            self.errors[j] = SimulationError(
                f"{name}: controller torque is not finite at t = {t:.6g} s: {tau}"
            )
            self.status[j] = 2
            self._report()
            return
        self.held[j] = tau
        self.samples[j].append((t, np.array(tau, dtype=float)))

    def _event(self, j: int, t: float, y: np.ndarray, last_step: float) -> None:
        """Member ``j`` stopped on an engagement or release at ``t``: log it, restart there."""
        self.t[j], self.y[j] = t, y
        if not self.engaged[j]:
            self.event_log[j].append((t, "engage"))
            self.engaged_since[j] = t
            self.engaged[j] = True
        else:
            self.event_log[j].append((t, "release"))
            self.activations[j].append((float(self.engaged_since[j]), t))
            self.engaged[j] = False
        after = self.after_event[j]
        self.h[j] = last_step if math.isnan(after) else after
        self.start[j] = True

    # -------------------------------------------------------------- loop
    def run(self) -> BatchResult:
        wall0 = time.perf_counter()
        ev = np.flatnonzero(self.has_event)
        if ev.size:
            g0 = self._switching(ev, np.zeros(ev.size), self.y[ev])
            self.engaged[ev[g0 > 0.0]] = True  # engaged since t = 0
        for j in np.flatnonzero(self.mode == _HELD).tolist():
            self._sample_controller(j)
        with np.errstate(all="ignore"):
            while True:
                running = self.status == 0
                starting = np.flatnonzero(running & self.start)
                if starting.size:
                    self._start_segments(starting)
                rows = np.flatnonzero(self.status == 0)
                if not rows.size:
                    break
                self.passes += 1
                self._pass(rows)
        wall = time.perf_counter() - wall0
        return self._assemble(wall)

    def _pass(self, rows: np.ndarray) -> None:
        """One step attempt of every running member."""
        t, te = self.t[rows], self.t_end[rows]
        near = te - t <= 1e-12 * np.maximum(1.0, np.abs(te))
        if near.any():  # round-off short of the segment's end
            for j in rows[near].tolist():
                stop = self._count_reached(np.array([j]), self.t_end[j : j + 1])[0]
                lo, hi = self.offset[j] + self.filled[j], self.offset[j] + stop
                self.ys[lo:hi] = self.y[j]
                self.filled[j] = max(self.filled[j], stop)
                self.t[j] = self.t_end[j]
                self._segment_end(j)
            rows = rows[~near]
            if not rows.size:
                return
            t, te = self.t[rows], self.t_end[rows]
        over = self.rhs_count[rows] > self.budget[rows]
        if over.any():
            for j in rows[over].tolist():
                self._fail(j, WorkBudgetError(float(self.t[j]), self.y[j], int(self.budget[j])))
            rows = rows[~over]
            if not rows.size:
                return
            t, te = self.t[rows], self.t_end[rows]
        h_wanted = self.h[rows]
        h = np.minimum(np.minimum(h_wanted, self.max_step[rows]), te - t)
        lands = h == te - t
        under = h <= 1e-15 * np.maximum(1.0, np.abs(t))
        if under.any():
            for j in rows[under].tolist():
                self._fail(j, StepSizeUnderflowError(float(self.t[j]), self.y[j]))
            keep = ~under
            rows, t, te, h, h_wanted, lands = (a[keep] for a in (rows, t, te, h, h_wanted, lands))
            if not rows.size:
                return
        y = self.y[rows]
        K = np.empty((7, rows.size, self.n))  # the stages, stacked: one product a sum
        K[0] = self.K0[rows]
        hc = h[:, None]
        for s in range(1, 6):
            self._rhs(rows, t + _C[s] * h, y + hc * _weighted(_A[s, :s], K[:s]), K[s])
        y_new = y + hc * _weighted(_B[:6], K[:6])
        self._rhs(rows, t + h, y_new, K[6], keep_knee=self.stops is not None)
        knee_end = self.knee_state  # the knee's angle and rate at each step's end
        self.rhs_count[rows] += 6
        err = hc * _weighted(_E, K)
        # a non-finite stage reaches y_new or the error estimate (every stage feeds a
        # later one or both with non-zero weights), so two checks see it
        finite = np.all(np.isfinite(y_new), axis=1) & np.all(np.isfinite(err), axis=1)
        scale = self.atol[rows][:, None] + self.rtol[rows][:, None] * np.maximum(
            np.abs(y), np.abs(y_new)
        )
        en = _rms_rows(err / scale)
        if not finite.all():
            for r in np.flatnonzero(~finite).tolist():
                self._fail(int(rows[r]), FloatingPointError("right-hand side is not finite"))
        reject = finite & ~(en <= 1.0)
        if reject.any():
            rr = rows[reject]
            e = en[reject]
            self.rejected[rr] += 1
            self.just_rejected[rr] = True
            self.h[rr] = h[reject] * np.where(
                np.isfinite(e), np.maximum(_MIN_FACTOR, _SAFETY * e**_ORDER_EXP), _MIN_FACTOR
            )
        ok = np.flatnonzero(finite & (en <= 1.0))
        if not ok.size:
            return
        if ok.size < rows.size:  # (most passes accept every step: no gathers)
            rows, t, te, h, h_wanted, lands, y, y_new, en = (
                a[ok] for a in (rows, t, te, h, h_wanted, lands, y, y_new, en)
            )
            K = np.take(K, ok, axis=1)  # (contiguous: K[:, ok] is not)
            if self.stops is not None:
                knee_end = (knee_end[0][ok], knee_end[1][ok])
        t_new = np.where(lands, te, t + h)
        Q = np.einsum("jmn,jp->pmn", K, _P)  # the dense output's coefficients, (4, m, n)
        g_end = np.zeros(rows.size)
        special = np.zeros(rows.size, dtype=bool)  # handled member by member below
        ev = np.flatnonzero(self.has_event[rows])
        if ev.size:
            if ev.size == rows.size:
                g_end, owner, x_root, rising = self._locate_events(rows, t, y, h, Q, knee_end)
            else:
                g_end[ev], owner, x_root, rising = self._locate_events(
                    rows[ev],
                    t[ev],
                    y[ev],
                    h[ev],
                    np.take(Q, ev, axis=1),
                    (knee_end[0][ev], knee_end[1][ev]),
                )
            owner = ev[owner]  # crossings' rows in this pass's arrays (nondecreasing)
            if owner.size:
                self._crossed(rows, t, y, h, Q, t_new, y_new, owner, x_root, rising, special)
        if special.any():
            normal = np.flatnonzero(~special)
            if not normal.size:
                return
            rows, t, h, h_wanted, y, y_new, en, t_new, K6, g_end = (
                a[normal] for a in (rows, t, h, h_wanted, y, y_new, en, t_new, K[6], g_end)
            )
            Q = np.take(Q, normal, axis=1)
        else:
            K6 = K[6]
        self.accepted[rows] += 1
        self._fill(rows, t, y, h, Q, t_new, y_new)
        self.t[rows], self.y[rows] = t_new, y_new
        self.K0[rows] = K6
        self.g_old[rows] = g_end
        self.landings[rows] = 0
        factor = np.where(en == 0.0, _MAX_FACTOR, np.minimum(_MAX_FACTOR, _SAFETY * en**_ORDER_EXP))
        # no growth right after a rejection (as integrate)
        factor = np.where(self.just_rejected[rows], np.minimum(1.0, factor), factor)
        self.just_rejected[rows] = False
        grow = (h < h_wanted) & (factor >= 1.0)
        h_next = np.where(grow, np.maximum(h * factor, h_wanted), h * factor)
        self.h[rows] = h_next
        self.last[rows] = h_next
        big = np.abs(y_new).max(axis=1) > self.bound[rows]
        for r in np.flatnonzero(big).tolist():
            j = int(rows[r])
            self._fail(j, DivergenceError(float(t_new[r]), y_new[r], float(self.bound[j])))
        for r in np.flatnonzero(~big & (t_new >= self.t_end[rows])).tolist():
            self._segment_end(int(rows[r]))

    def _crossed(
        self,
        rows: np.ndarray,
        t: np.ndarray,
        y: np.ndarray,
        h: np.ndarray,
        Q: np.ndarray,
        t_new: np.ndarray,
        y_new: np.ndarray,
        owner: np.ndarray,
        x_root: np.ndarray,
        rising: np.ndarray,
        special: np.ndarray,
    ) -> None:
        """The rows ``owner`` (this pass's indices) crossed the surface in their accepted steps.

        Crossings that are only located are logged; a row whose closed loop switches
        there is ``special`` (not accepted as is): it redoes its step to end on its
        first crossing (the usual case, as arrays), or is handled by
        :meth:`_step_to_event` (crossing at the step's start, landing done).
        """
        uniq, first = np.unique(owner, return_index=True)
        located = self.passive[rows[uniq]]
        for r in uniq[located].tolist():  # the closed loop does not switch there
            j, mine = int(rows[r]), owner == r
            for x, up in zip(x_root[mine].tolist(), rising[mine].tolist(), strict=True):
                self.crossings[j].append((float(t[r] + x * h[r]), 1.0 if up else -1.0))
        R = uniq[~located]
        if not R.size:
            return
        special[R] = True
        J, tR, hR = rows[R], t[R], h[R]
        hit = tR + x_root[first[~located]] * hR
        # as _step_to_event: a crossing after the step's start, the step's end past it by
        # more than the tolerance, landings left: redo the step to end on the crossing
        redo = (
            (hit - tR > 1e-12 * np.maximum(1.0, np.abs(tR)))
            & (t_new[R] - hit > 1e-12 + 1e-9 * hR)
            & (self.landings[J] < _MAX_LANDINGS)
        )
        if redo.any():
            Jr = J[redo]
            fresh = self.landings[Jr] == 0
            self.h_free[Jr[fresh]] = hR[redo][fresh]
            self.landings[Jr] += 1
            self.h[Jr] = (hit - tR)[redo]
        for k in np.flatnonzero(~redo).tolist():
            r = int(R[k])
            self._step_to_event(
                int(J[k]), t[r], y[r], h[r], Q[:, r], t_new[r], y_new[r], float(hit[k])
            )

    def _locate_events(
        self,
        rows: np.ndarray,
        t: np.ndarray,
        y: np.ndarray,
        h: np.ndarray,
        Q: np.ndarray,
        knee_end: tuple[np.ndarray, np.ndarray],
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The stop's switching function on the rows' steps: its crossings, located.

        ``g`` is sampled on each row's interpolant at least ``event_spacing``
        apart (as :func:`~swingleg_pin.simulation.integrator.integrate` does; at
        the step's end from the knee's angle and rate ``knee_end`` that the step's
        last stage computed, on the new state, which the interpolant meets there
        to rounding); a
        sign change that matters (out of the current side; either way for
        crossings only located) is then bracketed and solved on the interpolant.

        Returns:
            ``(g_end, owner, x, rising)``: ``g`` at each row's step end, and per
            crossing its row, step fraction and direction (only the first
            crossing of a row whose events restart the integration).
        """
        m = np.maximum(1, np.ceil(h / self.spacing[rows] - 1e-9)).astype(np.intp)
        g_ends = self._switching_of(rows, *knee_end)
        if m.max() == 1:  # one sample a step, at its end
            rep = first = np.arange(rows.size)
            k = x = np.ones(rows.size)
            g = g_ends
        else:
            rep = np.repeat(np.arange(rows.size), m)
            first = np.cumsum(m) - m
            k = np.arange(rep.size) - first[rep] + 1
            x = k / m[rep]
            g = np.empty(rep.size)
            g[first + m - 1] = g_ends  # each step's end; its inner samples on the interpolant
            inner = np.flatnonzero(k < m[rep])
            ri = rep[inner]
            states = _interpolate(y[ri], h[ri], np.take(Q, ri, axis=1), x[inner])
            g[inner] = self._switching(rows[ri], t[ri] + x[inner] * h[ri], states)
        g_prev = np.empty_like(g)
        g_prev[1:] = g[:-1]
        g_prev[first] = self.g_old[rows]
        x_prev = np.where(k == 1, 0.0, (k - 1) / m[rep])
        passive = self.passive[rows][rep]
        rising = (g_prev <= 0.0) & (g > 0.0)
        falling = np.where(passive, (g_prev > 0.0) & (g <= 0.0), (g_prev >= 0.0) & (g < 0.0))
        wanted = np.where(self.engaged[rows][rep], falling, rising)
        hit = np.where(passive, rising | falling, wanted)
        g_end = g[first + m - 1]
        idx = np.flatnonzero(hit)
        if not idx.size:
            return g_end, idx, np.zeros(0), np.zeros(0, dtype=bool)
        # a row whose events restart the integration stops at its first crossing
        keep = passive[idx] | np.concatenate(([True], rep[idx][1:] != rep[idx][:-1]))
        idx = idx[keep]
        owner = rep[idx]
        roots = self._roots(
            rows[owner],
            t[owner],
            y[owner],
            h[owner],
            np.take(Q, owner, axis=1),
            x_prev[idx],
            x[idx],
        )
        return g_end, owner, roots, rising[idx]

    def _roots(
        self,
        members: np.ndarray,
        t: np.ndarray,
        y: np.ndarray,
        h: np.ndarray,
        Q: np.ndarray,
        lo: np.ndarray,
        hi: np.ndarray,
    ) -> np.ndarray:
        """Step fractions of ``g = 0`` in brackets ``[lo, hi]`` of interpolants, vectorized.

        Newton's method on ``g`` along each interpolant (its slope from the
        interpolant's derivative and the reference's velocity and acceleration),
        kept inside the bracket: a step that leaves it, or a bracket that did not
        halve in two iterations, bisects; converged when a step is below
        ``min(1e-13 s / h, 1e-3)`` (the scalar ``brentq``'s tolerance). Each
        bracket iterates on its own. A bracket whose start, re-evaluated on this
        step, is already past the surface gives ``lo`` (the crossing is at the
        start); one whose end is exactly on it, ``hi``.
        """
        g_slope = self._switching_on_steps(members, t, y, h, Q)
        a, b = lo.copy(), hi.copy()
        fa, _ = g_slope(a)
        fb, _ = g_slope(b)
        root = np.where((fb == 0.0) & (fa != 0.0), b, a)  # as the scalar _root
        open_ = ~((fa == 0.0) | (fb == 0.0) | ((fa > 0.0) == (fb > 0.0)))
        xtol = np.minimum(1e-13 / h, 1e-3)
        # start from the secant through the bracket's ends
        x = np.where(open_, b - fb * (b - a) / np.where(open_, fb - fa, 1.0), a)
        x = np.where((x > a) & (x < b), x, 0.5 * (a + b))
        width = b - a
        stale = np.zeros(lo.size, dtype=np.int8)  # iterations since the bracket last halved
        for _ in range(100):
            if not open_.any():
                break
            # every bracket each time (the converged ones too): the same arrays, so the
            # gathered parameters and references are kept over the iterations
            fx, slope = g_slope(x)
            done = open_ & (fx == 0.0)
            root = np.where(done, x, root)
            open_ = open_ & ~done
            near = (fx > 0.0) == (fa > 0.0)  # x replaces the end whose sign it shares
            a = np.where(open_ & near, x, a)
            fa = np.where(open_ & near, fx, fa)
            b = np.where(open_ & ~near, x, b)
            halved = b - a <= 0.5 * width
            width = np.where(halved, b - a, width)
            stale = np.where(halved, 0, stale + 1).astype(np.int8)
            newton = x - fx / slope
            inside = (newton > a) & (newton < b) & (stale < 2)
            x_next = np.where(inside, newton, 0.5 * (a + b))
            converged = open_ & ((np.abs(x_next - x) <= xtol) | (b - a <= xtol))
            root = np.where(converged, x_next, root)
            open_ = open_ & ~converged
            stale = np.where(inside, stale, 0).astype(np.int8)
            x = x_next
        return np.where(open_, b, root)

    def _switching_on_steps(
        self, rows: np.ndarray, t0: np.ndarray, y: np.ndarray, h: np.ndarray, Q: np.ndarray
    ) -> Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]:
        """``x -> (g, dg/dx)`` at step fractions ``x`` of the rows' interpolants, each (m,).

        ``g`` is :meth:`_switching` on the interpolated state (the same arithmetic,
        on the knee's two columns only); the slope that of the branch of
        ``min(k delta, k delta + c delta_dot)`` that ``g`` takes, from the
        interpolant's derivative in ``x`` and, in error coordinates, the knee's
        desired velocity and acceleration. The rows' constants are gathered once.
        """
        _, r, i, s, position, k, c = self._stop_rows(rows)
        nv = self.nv
        q0, v0 = y[r, i], y[r, nv + i]
        Qq, Qv = Q[:, r, i], Q[:, r, nv + i]  # (4, m) each
        # the derivative's coefficients in x: (Q0, 2 Q1, 3 Q2, 4 Q3)
        dQq, dQv = Qq * _DERIVATIVE[:, None], Qv * _DERIVATIVE[:, None]
        spring_only = k == 0.0
        refs = self.knee_refs.any

        def g_slope(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            hx = h * x
            qi = q0 + hx * (Qq[0] + x * (Qq[1] + x * (Qq[2] + x * Qq[3])))
            vi = v0 + hx * (Qv[0] + x * (Qv[1] + x * (Qv[2] + x * Qv[3])))
            dq = h * (dQq[0] + x * (dQq[1] + x * (dQq[2] + x * dQq[3])))
            dv = h * (dQv[0] + x * (dQv[1] + x * (dQv[2] + x * dQv[3])))
            if refs:
                qk, vk, ak = self.knee_refs.evaluate(rows, t0 + hx)
                qi, vi = qk[:, 0] + qi, vk[:, 0] + vi
                dq, dv = dq + h * vk[:, 0], dv + h * ak[:, 0]
            g, _, spring, both = _switching_law(s, position, k, c, qi, vi)
            slope = np.where(
                spring_only, s * dq, np.where(spring <= both, k * s * dq, s * (k * dq + c * dv))
            )
            return g, slope

        return g_slope

    def _step_to_event(
        self,
        j: int,
        t: float,
        y: np.ndarray,
        h: float,
        Q: np.ndarray,
        t_new: float,
        y_new: np.ndarray,
        hit: float,
    ) -> None:
        """Member ``j``'s accepted step crosses the switching surface at ``hit`` (s), and is
        not to be redone (:meth:`_crossed` redoes the others to end on their crossing).

        As ``integrate``: the event is at the step's start; or the step is taken (it
        landed on the event, or its landings are used up) and the run restarts there.
        """
        if hit - t <= 1e-12 * max(1.0, abs(t)):  # the surface is crossed where the step starts
            self._event(j, t, y.copy(), float(self.last[j]))
            return
        tolerance = 1e-12 + 1e-9 * h
        self.accepted[j] += 1
        one, t1, h1 = np.array([j]), np.array([t]), np.array([h])
        if t_new - hit > tolerance:  # landing did not converge: interpolate
            y_hit = _interpolate(y[None], h1, Q[:, None], np.array([(hit - t) / h]))
            self._fill(one, t1, y[None], h1, Q[:, None], np.array([hit]), y_hit)
            self._event(j, hit, y_hit[0], float(self.h_free[j]))
            return
        self._fill(one, t1, y[None], h1, Q[:, None], np.array([hit]), y_new[None])
        last = float(self.h_free[j]) if self.landings[j] else h
        self._event(j, float(t_new), y_new.copy(), last)

    # ------------------------------------------------------------ results
    def _assemble(self, wall: float) -> BatchResult:
        done = np.flatnonzero(self.status == 1)
        outcomes: list[SimulationResult | SimulationError | None] = [None] * self.N
        for j, exc in self.errors.items():
            outcomes[j] = exc
        for j in done.tolist():
            if self.filled[j] != self.n_out[j]:
                outcomes[j] = SimulationError(
                    f"{self.members[j].plant.name}: produced {self.filled[j]} of "
                    f"{self.n_out[j]} output samples (event handling error)"
                )
        done = np.array([j for j in done.tolist() if outcomes[j] is None], dtype=np.intp)
        if done.size:
            self._outputs(done, outcomes, wall)
        if self.ct is not None:
            for i, ctl in enumerate(self.ct.controllers):
                ctl.saturations += int(self.ct.saturations[i])
        stats = {
            "members": self.N,
            "failed": sum(isinstance(o, SimulationError) for o in outcomes),
            "passes": self.passes,
            "threads": self.threads,
            "wall_time_s": wall,
        }
        return BatchResult(outcomes, stats)  # type: ignore[arg-type]

    def _outputs(self, done: np.ndarray, outcomes: list, wall: float) -> None:
        """Finished members' results: the outputs on their grids, computed together.

        Each result's arrays are views of the batch's shared output arrays (no copies).
        """
        nv = self.nv
        counts = self.n_out[done]
        total = int(counts.sum())
        bounds = np.concatenate(([0], np.cumsum(counts)))
        rows = np.repeat(done, counts)
        if done.size == self.N:  # every member: the output arrays as they are
            t, ys = self.grid, self.ys
        else:
            where = np.repeat(self.offset[done] - bounds[:-1], counts) + np.arange(total)
            t = self.grid[where]
            ys = self.ys[where]
        # the references sampled member by member (one small matrix product each); members
        # without one share a read-only NaN block
        if any(self.members[j].reference is not None for j in done.tolist()):
            qd, vd, ad = (np.full((total, nv), np.nan) for _ in range(3))
        else:
            qd = np.full((total, nv), np.nan)
            qd.flags.writeable = False
            vd = ad = qd
        own: list[tuple[int, int, JointReference]] = []  # controllers' own references
        sampled: dict[tuple, tuple[int, int]] = {}  # equal references on equal grids: once
        for i, j in enumerate(done.tolist()):
            a, b = bounds[i], bounds[i + 1]
            ref = self.members[j].reference
            if ref is not None:
                key = (_reference_key(ref), b - a, float(self.dt[j]), float(t[b - 1]))
                if key in sampled:
                    c, d = sampled[key]
                    qd[a:b], vd[a:b], ad[a:b] = qd[c:d], vd[c:d], ad[c:d]
                else:
                    qd[a:b], vd[a:b], ad[a:b] = ref.sample(t[a:b])
                    sampled[key] = (a, b)
            elif self.mode[j] == _COMPUTED_TORQUE:
                ctl = self.members[j].controller
                assert isinstance(ctl, ComputedTorque)
                own.append((a, b, ctl.reference))
        use_err = np.array([p.error_coordinates for p in self.plans])[done]
        if use_err.all():
            q, v = ys[:, :nv] + qd, ys[:, nv:] + vd
        elif not use_err.any():
            q, v = ys[:, :nv].copy(), ys[:, nv:].copy()
        else:
            err = np.repeat(use_err, counts)[:, None]
            q = ys[:, :nv] + np.where(err, qd, 0.0)
            v = ys[:, nv:] + np.where(err, vd, 0.0)
        tau = np.zeros((total, nv))
        mode = np.repeat(self.mode[done], counts)
        if self.ct is not None:
            desired = (qd, vd, ad)
            if own:  # what simulate's outputs give a controller without a run reference
                desired = (qd.copy(), vd.copy(), ad.copy())
                for a, b, ref in own:
                    for x, y in zip(desired, ref.sample(t[a:b]), strict=True):
                        x[a:b] = y
            if self.uniform == _COMPUTED_TORQUE:
                tau = self.ct.torque(self.ct_local[rows], q, v, desired, False)
            else:
                sel = np.flatnonzero(mode == _COMPUTED_TORQUE)
                part = tuple(x[sel] for x in desired)
                tau[sel] = self.ct.torque(self.ct_local[rows[sel]], q[sel], v[sel], part, False)  # type: ignore[arg-type]
        for i, j in enumerate(done.tolist()):
            a, b = bounds[i], bounds[i + 1]
            if self.mode[j] == _HELD and self.samples[j]:
                times = np.array([s for s, _ in self.samples[j]])
                torques = np.array([x for _, x in self.samples[j]])
                k = np.searchsorted(times, t[a:b] + 1e-12, side="right") - 1
                tau[a:b] = torques[np.maximum(k, 0)]
            elif self.mode[j] == _OTHER:
                other = self.members[j].controller
                assert other is not None
                ref = self.members[j].reference
                for row in range(a, b):
                    wanted = (qd[row], vd[row], ad[row]) if ref is not None else None
                    tau[row] = other(float(t[row]), q[row], v[row], wanted)
        tau_layers = np.zeros((total, nv))
        pen = np.full(total, np.nan)
        engaged = np.zeros(total, dtype=bool)
        stop_torque = np.zeros(total)
        stop_only = False  # every member's layers are its knee stop alone: its law once
        if self.stops is not None:
            sel = np.flatnonzero(self.stop_local[rows] >= 0)
            everyone = sel.size == total
            local = self.stop_local[rows if everyone else rows[sel]]
            qs, vs = (q, v) if everyone else (q[sel], v[sel])
            delta, delta_dot = self.stops.penetration(local, qs, vs)
            pen[sel] = delta
            direction, _, stiffness, damping, *_ = self.stops.parameters(local)
            engaged[sel] = (delta > 0.0) & (stiffness * delta + damping * delta_dot > 0.0)
            stop_torque[sel] = self.stops.force(local, qs, vs, (delta, delta_dot))
            column = self.stops.column
            stop_only = everyone and column is not None and self._stop_only
            if stop_only:  # as KneeStopBatch.add_torque: out[:, knee] -= direction F
                tau_layers[:, column] -= direction * stop_torque
        if not stop_only:
            self.plant_layers.add_torque(rows, q, v, tau_layers)
        share = wall / self.N
        for i, j in enumerate(done.tolist()):
            a, b = bounds[i], bounds[i + 1]
            m, opts = self.members[j], self.opts[j]
            activations = list(self.activations[j])
            event_log = list(self.event_log[j])
            engaged_now = bool(self.engaged[j])
            since = float(self.engaged_since[j])
            for t_cross, sign in self.crossings[j]:
                if sign > 0 and not engaged_now:
                    event_log.append((t_cross, "engage"))
                    engaged_now, since = True, t_cross
                elif sign < 0 and engaged_now:
                    event_log.append((t_cross, "release"))
                    activations.append((since, t_cross))
                    engaged_now = False
            if engaged_now:
                activations.append((since, float(m.duration)))
            stats = {
                "method": "dopri5 (adaptive Dormand-Prince 5(4), stop events; batched)",
                "rtol": opts.rtol,
                "atol": opts.atol,
                "rhs_evaluations": int(self.rhs_count[j]),
                "accepted_steps": int(self.accepted[j]),
                "rejected_steps": int(self.rejected[j]),
                "segments": int(self.segments[j]),
                "events": len(event_log),
                "events_restart_integration": not _cancels_stop(m),
                "error_coordinates": bool(self.plans[j].error_coordinates),
                "wall_time_s": share,
                "real_time_factor": float(m.duration / share) if share > 0 else math.inf,
                "batch_size": self.N,
                "batch_wall_time_s": wall,
            }
            outcomes[j] = SimulationResult(
                m.plant.name,
                m.plant.joints.names,
                t[a:b],
                q[a:b],
                v[a:b],
                qd[a:b],
                vd[a:b],
                ad[a:b],
                tau[a:b],
                tau_layers[a:b],
                engaged[a:b],
                stop_torque[a:b],
                pen[a:b],
                activations,
                event_log,
                stats,
            )


__all__ = ["BatchMember", "BatchResult", "simulate_batch", "simulate_by_structure"]
