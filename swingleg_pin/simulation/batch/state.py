"""The lockstep's member bookkeeping: every member's options, plan, step and event
state as arrays over members; and the batched right-hand side (motor torques, layers, ABA)."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from swingleg_pin.control.computed_torque import ComputedTorque, ComputedTorqueBatch
from swingleg_pin.errors import (
    InvalidParameterError,
    SimulationError,
    SwingLegError,
    WorkBudgetError,
)
from swingleg_pin.forces import KneeStopBatch, LayerStack
from swingleg_pin.pools import ModelPools
from swingleg_pin.reference.batch import ReferenceBatch
from swingleg_pin.simulation.batch.members import BatchMember, prefixed
from swingleg_pin.simulation.records import Desired, IntegratorOptions
from swingleg_pin.simulation.simulate import RunPlan, plan_run, resolve_method

# how each member's motor torque is computed
PASSIVE, COMPUTED_TORQUE, HELD, OTHER = 0, 1, 2, 3


class LockstepState:
    """The batched simulator's state: arrays over members, and its right-hand side."""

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
                raise prefixed(exc, j) from None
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
        mode = np.full(n_members, PASSIVE, dtype=np.int8)
        for j, (m, p) in enumerate(zip(members, plans, strict=True)):
            if p.sampled:
                mode[j] = HELD
            elif isinstance(m.controller, ComputedTorque):
                mode[j] = COMPUTED_TORQUE
            elif m.controller is not None:
                mode[j] = OTHER
        self.mode = mode
        self.uniform = int(mode[0]) if np.all(mode == mode[0]) else None
        ct_members = np.flatnonzero(mode == COMPUTED_TORQUE)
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
        self.crossings: list[list[tuple[float, bool]]] = [[] for _ in members]  # (t, rising)
        self.errors: dict[int, SimulationError] = {}
        self.passes = 0

    def _from_state(self, j: int, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        if self.plans[j].error_coordinates:
            reference = self.members[j].reference
            assert reference is not None  # error coordinates need a reference
            qd, vd, _ = reference.evaluate(t)
            return np.concatenate((q - qd, v - vd))
        return np.concatenate((q, v))

    def _to_state(self, j: int, t: float, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        nv = self.nv
        if self.plans[j].error_coordinates:
            reference = self.members[j].reference
            assert reference is not None  # error coordinates need a reference
            qd, vd, _ = reference.evaluate(t)
            return qd + y[:nv], vd + y[nv:]
        return y[:nv].copy(), y[nv:].copy()

    def _torque(
        self,
        rows: np.ndarray,
        t: np.ndarray,
        q: np.ndarray,
        v: np.ndarray,
        desired: Desired | None,
    ) -> np.ndarray:
        """Motor torque of the rows inside a right-hand side, (m, nv)."""
        uniform = self.uniform
        if uniform == PASSIVE:
            return np.zeros_like(q)
        if uniform == HELD:
            return self.held[rows]
        if uniform == COMPUTED_TORQUE:  # every member: its own index
            return self._ct_torque(rows, t, q, v, desired, self.ct_refs)
        tau = np.zeros_like(q)
        mode = self.mode[rows]
        sel = np.flatnonzero(mode == COMPUTED_TORQUE)
        if sel.size:
            part = None if desired is None else (desired[0][sel], desired[1][sel], desired[2][sel])
            tau[sel] = self._ct_torque(
                self.ct_local[rows[sel]], t[sel], q[sel], v[sel], part, self.ct_refs
            )
        sel = np.flatnonzero(mode == HELD)
        if sel.size:
            tau[sel] = self.held[rows[sel]]
        for r in np.flatnonzero(mode == OTHER).tolist():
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
        desired: Desired | None,
        refs: ReferenceBatch | None,
        count: bool = True,
    ) -> np.ndarray:
        assert self.ct is not None and refs is not None
        if desired is None or not self.ct_same_as_err or refs is not self.ct_refs:
            desired = refs.evaluate(local, t)
        return self.ct.torque(local, q, v, desired, count)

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
