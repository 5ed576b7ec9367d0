"""The batch's event search: each member's stop engagement and release, found on its own
interpolant (Newton along it, bisection as the fallback) and landed on by redoing its step."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from swingleg_pin.simulation.batch.kernels import DENSE_DERIVATIVE, interpolate, switching_law
from swingleg_pin.simulation.batch.outputs import LockstepOutputs
from swingleg_pin.simulation.integrator import _MAX_LANDINGS


class LockstepEvents(LockstepOutputs):
    """The lockstep's event search: the stop's switching function along every member's steps."""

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
        return switching_law(s, position, k, c, qi, vi)[0]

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
                self.crossings[j].append((float(t[r] + x * h[r]), up))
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
            states = interpolate(y[ri], h[ri], np.take(Q, ri, axis=1), x[inner])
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
        return bracketed_roots(g_slope, lo, hi, np.minimum(1e-13 / h, 1e-3))[0]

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
        dQq, dQv = Qq * DENSE_DERIVATIVE[:, None], Qv * DENSE_DERIVATIVE[:, None]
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
            g, _, spring, both = switching_law(s, position, k, c, qi, vi)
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
            y_hit = interpolate(y[None], h1, Q[:, None], np.array([(hit - t) / h]))
            self._fill(one, t1, y[None], h1, Q[:, None], np.array([hit]), y_hit)
            self._event(j, hit, y_hit[0], float(self.h_free[j]))
            return
        self._fill(one, t1, y[None], h1, Q[:, None], np.array([hit]), y_new[None])
        last = float(self.h_free[j]) if self.landings[j] else h
        self._event(j, float(t_new), y_new.copy(), last)


#: Iterations of :func:`bracketed_roots` at most.
ROOT_ITERATIONS = 100


def bracketed_roots(
    g_slope: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
    lo: np.ndarray,
    hi: np.ndarray,
    xtol: np.ndarray,
) -> tuple[np.ndarray, int]:
    """Roots of ``g`` in the brackets ``[lo, hi]``, vectorized: ``(roots, iterations)``.

    ``g_slope(x) -> (g(x), g'(x))`` on arrays. From the secant through each bracket's ends,
    Newton's method kept inside the bracket (``rtsafe``, Press et al., Numerical Recipes
    9.4): a Newton step that leaves the bracket, or is more than half the step before the
    last (not converging fast enough), bisects instead, so the bracket shrinks to the root
    whatever ``g``; converged when a step, or the bracket, is below ``xtol``. Each bracket
    iterates on its own. As the scalar ``_root``: a bracket with ``g(hi) = 0`` (and
    ``g(lo) != 0``) gives ``hi``, one with no sign change (its start already past the
    surface) ``lo``.
    """
    a, b = lo.copy(), hi.copy()
    fa, _ = g_slope(a)
    fb, _ = g_slope(b)
    root = np.where((fb == 0.0) & (fa != 0.0), b, a)  # as the scalar _root
    open_ = ~((fa == 0.0) | (fb == 0.0) | ((fa > 0.0) == (fb > 0.0)))
    # start from the secant through the bracket's ends
    x = np.where(open_, b - fb * (b - a) / np.where(open_, fb - fa, 1.0), a)
    x = np.where((x > a) & (x < b), x, 0.5 * (a + b))
    step = step_before = b - a  # the last two steps' sizes (the bracket's width at first)
    iterations = 0
    while open_.any() and iterations < ROOT_ITERATIONS:
        iterations += 1
        # every bracket each time (the converged ones too): the same arrays, so the
        # gathered parameters and references are kept over the iterations
        fx, slope = g_slope(x)
        done = open_ & (fx == 0.0)
        root = np.where(done, x, root)
        open_ = open_ & ~done
        # x replaces the end whose sign it shares (g keeps its sign at a: fa's is enough)
        near = (fx > 0.0) == (fa > 0.0)
        a = np.where(open_ & near, x, a)
        b = np.where(open_ & ~near, x, b)
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = x - fx / slope
        inside = (newton > a) & (newton < b) & (np.abs(newton - x) <= 0.5 * np.abs(step_before))
        x_next = np.where(inside, newton, 0.5 * (a + b))
        step_before, step = step, x_next - x
        converged = open_ & ((np.abs(step) <= xtol) | (b - a <= xtol))
        root = np.where(converged, x_next, root)
        open_ = open_ & ~converged
        x = x_next
    return np.where(open_, b, root), iterations
