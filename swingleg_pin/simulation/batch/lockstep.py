"""The lockstep stepper: each pass tries one Dormand-Prince 5(4) step of every unfinished
member, every stage one batched right-hand side; and :func:`simulate_batch`."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np

from swingleg_pin.errors import (
    DivergenceError,
    InvalidParameterError,
    SimulationError,
    StepSizeUnderflowError,
    SwingLegError,
    WorkBudgetError,
)
from swingleg_pin.simulation.batch.events import LockstepEvents
from swingleg_pin.simulation.batch.kernels import rms_rows, weighted
from swingleg_pin.simulation.batch.members import BatchMember, BatchResult, prefixed
from swingleg_pin.simulation.batch.state import HELD
from swingleg_pin.simulation.closed_loop import floating_point_traps
from swingleg_pin.simulation.integrator import (
    _A,
    _B,
    _C,
    _E,
    _MAX_FACTOR,
    _MIN_FACTOR,
    _ORDER_EXP,
    _P,
    _SAFETY,
)
from swingleg_pin.simulation.records import IntegratorOptions, SimulationResult
from swingleg_pin.simulation.simulate import located_limit_stops, plan_run, simulate


class Lockstep(LockstepEvents):
    """The batched simulator: one loop steps every unfinished member."""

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
            d0, d1 = rms_rows(yf / scale), rms_rows(ff / scale)
            small = (d0 < 1e-5) | (d1 < 1e-5)
            h0 = np.where(small, 1e-6, 0.01 * d0 / np.where(small, 1.0, d1))
            f1 = self._rhs(r, tf + h0, yf + h0[:, None] * ff)
            self.rhs_count[r] += 1
            d2 = rms_rows((f1 - ff) / scale) / h0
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

    def run(self) -> BatchResult:
        wall0 = time.perf_counter()
        ev = np.flatnonzero(self.has_event)
        if ev.size:
            g0 = self._switching(ev, np.zeros(ev.size), self.y[ev])
            self.engaged[ev[g0 > 0.0]] = True  # engaged since t = 0
        for j in np.flatnonzero(self.mode == HELD).tolist():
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
            self._rhs(rows, t + _C[s] * h, y + hc * weighted(_A[s, :s], K[:s]), K[s])
        y_new = y + hc * weighted(_B[:6], K[:6])
        self._rhs(rows, t + h, y_new, K[6], keep_knee=self.stops is not None)
        knee_end = self.knee_state  # the knee's angle and rate at each step's end
        self.rhs_count[rows] += 6
        err = hc * weighted(_E, K)
        # a non-finite stage reaches y_new or the error estimate (every stage feeds a
        # later one or both with non-zero weights), so two checks see it
        finite = np.all(np.isfinite(y_new), axis=1) & np.all(np.isfinite(err), axis=1)
        scale = self.atol[rows][:, None] + self.rtol[rows][:, None] * np.maximum(
            np.abs(y), np.abs(y_new)
        )
        en = rms_rows(err / scale)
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
    default = options or IntegratorOptions()
    alone = [j for j, m in enumerate(members) if _locates_limit_stops(j, m, default)]
    if not alone:
        return Lockstep(list(members), default, threads, progress).run()
    # members whose joint-limit stops are located as events run as scalar runs (the
    # lockstep locates the knee stop alone): the same result as simulate's, member by member
    rest = [m for j, m in enumerate(members) if j not in alone]
    batch = Lockstep(rest, default, threads, progress).run() if rest else None
    lockstep = iter(batch.outcomes) if batch is not None else iter(())
    scalar: dict[int, SimulationResult | SimulationError] = {}
    for j in alone:
        m = members[j]
        try:
            scalar[j] = simulate(
                m.plant, m.controller, m.duration, m.reference, m.q0, m.v0,
                m.options or default, control_period=m.control_period,
            )  # fmt: skip
        except SimulationError as exc:
            scalar[j] = exc
    outcomes = [scalar[j] if j in scalar else next(lockstep) for j in range(len(members))]
    stats = dict(batch.stats) if batch is not None else {}
    stats["members"], stats["scalar_members"] = len(members), len(alone)
    stats["failed"] = sum(isinstance(o, SimulationError) for o in outcomes)
    return BatchResult(outcomes, stats)


def _locates_limit_stops(j: int, member: BatchMember, default: IntegratorOptions) -> bool:
    """Whether a member's run locates joint-limit stops (checked as the lockstep checks its
    members: an invalid one is refused now, naming it)."""
    if not located_limit_stops(member.plant):
        return False
    try:
        plan = plan_run(
            member.plant, member.controller, member.duration, member.reference,
            member.q0, member.v0, member.options or default, member.control_period,
        )  # fmt: skip
    except SwingLegError as exc:
        raise prefixed(exc, j) from None
    return plan.events


def simulate_by_structure(
    members: Sequence[BatchMember], threads: int = 1
) -> list[SimulationResult | SimulationError]:
    """:func:`simulate_batch` over members of any sizes: one batch per number of coordinates.

    Returns each member's outcome (result or error) in the members' order.
    """
    groups: dict[int, list[int]] = {}
    for j, m in enumerate(members):
        groups.setdefault(m.plant.nv, []).append(j)
    out: dict[int, SimulationResult | SimulationError] = {}
    for rows in groups.values():
        batch = simulate_batch([members[j] for j in rows], threads=threads)
        out.update(zip(rows, batch.outcomes, strict=True))
    return [out[j] for j in range(len(members))]
