"""The batch's outputs: each member's output grid filled from its steps' dense output,
and its :class:`~swingleg_pin.simulation.SimulationResult` assembled at the end."""

from __future__ import annotations

import math

import numpy as np

from swingleg_pin.control.computed_torque import ComputedTorque
from swingleg_pin.errors import SimulationError
from swingleg_pin.reference.gait import JointReference
from swingleg_pin.simulation.batch.kernels import interpolate
from swingleg_pin.simulation.batch.members import (
    BatchResult,
    reference_key,
)
from swingleg_pin.simulation.batch.state import COMPUTED_TORQUE, HELD, OTHER, LockstepState
from swingleg_pin.simulation.records import SimulationResult, cancels_stop


class LockstepOutputs(LockstepState):
    """The lockstep's outputs: each member's grid filled from its dense output, and its result."""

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
            values = interpolate(y0[rep], h[rep], np.take(Q, rep, axis=1), x)
            at_end = gt == t_stop[rep]
            if at_end.any():
                values[at_end] = y_stop[rep[at_end]]
        self.ys[where] = values
        self.filled[rows[sel]] = stop[sel]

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
        stats: dict[str, object] = {
            "members": self.N,
            "failed": sum(isinstance(o, SimulationError) for o in outcomes),
            "passes": self.passes,
            "threads": self.threads,
            "wall_time_s": wall,
        }
        finished = [o for o in outcomes if o is not None]
        assert len(finished) == self.N  # every member ended: a result or an error
        return BatchResult(finished, stats)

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
                key = (reference_key(ref), b - a, float(self.dt[j]), float(t[b - 1]))
                if key in sampled:
                    c, d = sampled[key]
                    qd[a:b], vd[a:b], ad[a:b] = qd[c:d], vd[c:d], ad[c:d]
                else:
                    qd[a:b], vd[a:b], ad[a:b] = ref.sample(t[a:b])
                    sampled[key] = (a, b)
            elif self.mode[j] == COMPUTED_TORQUE:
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
            if self.uniform == COMPUTED_TORQUE:
                tau = self.ct.torque(self.ct_local[rows], q, v, desired, False)
            else:
                sel = np.flatnonzero(mode == COMPUTED_TORQUE)
                part = (desired[0][sel], desired[1][sel], desired[2][sel])
                tau[sel] = self.ct.torque(self.ct_local[rows[sel]], q[sel], v[sel], part, False)
        for i, j in enumerate(done.tolist()):
            a, b = bounds[i], bounds[i + 1]
            if self.mode[j] == HELD and self.samples[j]:
                times = np.array([s for s, _ in self.samples[j]])
                torques = np.array([x for _, x in self.samples[j]])
                k = np.searchsorted(times, t[a:b] + 1e-12, side="right") - 1
                tau[a:b] = torques[np.maximum(k, 0)]
            elif self.mode[j] == OTHER:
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
            for t_cross, rising in self.crossings[j]:
                if rising and not engaged_now:
                    event_log.append((t_cross, "engage"))
                    engaged_now, since = True, t_cross
                elif not rising and engaged_now:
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
                "events_restart_integration": not cancels_stop(m.controller, m.plant.stop),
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
                {m.plant.stop.name: list(activations)} if m.plant.stop is not None else {},
            )
