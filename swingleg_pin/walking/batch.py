"""Many walkers' stance phases in lockstep: one Dormand-Prince 5(4) step of every unfinished
member per pass, every stage one batched right-hand side (Pinocchio's ``abaInParallel``
through :class:`~swingleg_pin.pools.ModelPools`, the force layers through
:class:`~swingleg_pin.forces.LayerStack`).

Each member keeps its own step size and error control, its own guards' mode (a
straight-legged walker's heel strike, or the scuff it waits out: as
:func:`swingleg_pin.walking.engine.run_to_heel_strike` does one by one) and its own end.
A guard's crossing is found at the step's end and located on the step's interpolant by
the Illinois method (the members that crossed, together); the member goes on from there in its
new mode, or stops. Every operation is elementwise over the members, so a member's
result does not depend on which others share the batch.

Used by the basins of attraction (:mod:`swingleg_pin.walking.basin`): thousands of
walkers from a grid of states, one step at a time.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from swingleg_pin.forces import LayerStack
from swingleg_pin.leg import Leg
from swingleg_pin.pools import ModelPools
from swingleg_pin.simulation.integrator import (
    _A,
    _B,
    _E,
    _MAX_FACTOR,
    _MIN_FACTOR,
    _ORDER_EXP,
    _P,
    _SAFETY,
)
from swingleg_pin.walking.engine import Guard, starts_scuffing

#: The crossing's search on a step's interpolant: bisections, then at most this many
#: Illinois iterations.
BISECTIONS_FIRST, ILLINOIS_ITERATIONS = 10, 60


class BatchFlow:
    """``x' = (v, FD(q, v, 0))`` of one leg (layers included) for rows of states, (m, 2 nv)."""

    def __init__(self, leg: Leg, members: int, threads: int = 1) -> None:
        self.n = leg.nv
        self.pools = ModelPools([leg.model] * members, threads)
        self.layers = LayerStack([leg.layers] * members) if leg.layers else None

    def __call__(self, members: np.ndarray, X: np.ndarray) -> np.ndarray:
        n = self.n
        q, v = X[:, :n], X[:, n:]
        tau = np.zeros_like(q)
        if self.layers is not None:
            self.layers.add_torque(members, q, v, tau)
        out = np.empty_like(X)
        out[:, :n] = v
        out[:, n:] = self.pools.aba(members, np.ascontiguousarray(q), np.ascontiguousarray(v), tau)
        return out


def _signed(guards: Sequence[Guard], X: np.ndarray) -> np.ndarray:
    out = -guards[0].direction * guards[0].values(X)
    for g in guards[1:]:
        np.minimum(out, -g.direction * g.values(X), out=out)
    return out


def _which(modes: Sequence[Sequence[Guard]], mode: np.ndarray, X: np.ndarray) -> np.ndarray:
    """Each row's guard that fired (its index in its mode's guards): the one nearest its
    surface on the far side."""
    out = np.zeros(X.shape[0], dtype=np.intp)
    for k, guards in enumerate(modes):
        rows = mode == k
        if rows.any():
            signed = np.vstack([-g.direction * g.values(X[rows]) for g in guards])
            out[rows] = np.argmin(signed, axis=0)
    return out


@dataclass
class BatchPhaseEnd:
    """Where each member's phase ended: the guard's name (None: the time limit), the
    time (s), (m,), and the state there (m, 2 nv)."""

    guard: list[str | None]
    t: np.ndarray
    x: np.ndarray


def _signed_by_mode(modes: Sequence[Sequence[Guard]], mode: np.ndarray,
                    X: np.ndarray) -> np.ndarray:  # fmt: skip
    out = np.empty(X.shape[0])
    for k, guards in enumerate(modes):
        rows = mode == k
        if rows.all():
            return _signed(guards, X)
        if rows.any():
            out[rows] = _signed(guards, X[rows])
    return out


def run_phase_batch(
    flow: BatchFlow,
    X0: np.ndarray,
    t0: float | np.ndarray,
    t_end: float,
    modes: Sequence[Sequence[Guard]],
    start_mode: np.ndarray,
    on_guard: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] | None,
    rtol: float,
    atol: float,
    max_switches: int = 20,
) -> BatchPhaseEnd:
    """Integrate every row of ``X0`` to its end: member ``j`` watches the guards of
    ``modes[mode_j]`` (starting at ``start_mode[j]``); when one fires,
    ``on_guard(modes, guard indices, states)`` gives each member's next mode, or -1: its
    phase ends (None: every guard ends it).

    The unfinished members' work arrays are kept compact (the finished ones leave them)."""
    X_all = np.array(X0, dtype=float)
    m = X_all.shape[0]
    t_all = np.broadcast_to(np.asarray(t0, dtype=float), (m,)).copy()
    ended: list[str | None] = [None] * m
    # the unfinished members, compact: their indices and work arrays
    idx = np.arange(m)
    X, t = X_all.copy(), t_all.copy()
    mode = np.asarray(start_mode, dtype=np.intp).copy()
    switches = np.zeros(m, dtype=np.intp)
    K0 = flow(idx, X)
    # first step (Hairer's heuristic, vectorized)
    scale = atol + rtol * np.abs(X)
    d0 = np.sqrt(np.mean((X / scale) ** 2, axis=1))
    d1 = np.sqrt(np.mean((K0 / scale) ** 2, axis=1))
    h0 = np.where((d0 < 1e-5) | (d1 < 1e-5), 1e-6, 0.01 * d0 / np.maximum(d1, 1e-300))
    f1 = flow(idx, X + h0[:, None] * K0)
    d2 = np.sqrt(np.mean(((f1 - K0) / scale) ** 2, axis=1)) / h0
    dmax = np.maximum(d1, d2)
    h1 = np.where(dmax <= 1e-15, np.maximum(1e-6, h0 * 1e-3),
                  (0.01 / np.maximum(dmax, 1e-300)) ** 0.2)  # fmt: skip
    h = np.minimum(100 * h0, h1)
    g_old = _signed_by_mode(modes, mode, X)
    while idx.size:
        ha = np.minimum(h, t_end - t)
        K = [K0]
        for i in range(1, 6):
            inc = _A[i, 0] * K[0]
            for j in range(1, i):
                inc += _A[i, j] * K[j]
            K.append(flow(idx, X + ha[:, None] * inc))
        inc = _B[0] * K[0]
        for j in range(1, 6):
            inc += _B[j] * K[j]
        y_new = X + ha[:, None] * inc
        K.append(flow(idx, y_new))
        e = _E[0] * K[0]
        for j in range(1, 7):
            e += _E[j] * K[j]
        scale = atol + rtol * np.maximum(np.abs(X), np.abs(y_new))
        err = np.sqrt(np.mean((ha[:, None] * e / scale) ** 2, axis=1))
        ok = err <= 1.0
        factor = np.where(err == 0.0, _MAX_FACTOR,
                          np.clip(_SAFETY * np.maximum(err, 1e-300) ** _ORDER_EXP, _MIN_FACTOR,
                                  _MAX_FACTOR))  # fmt: skip
        h = np.where(ok, ha * factor, ha * np.maximum(_MIN_FACTOR, np.minimum(1.0, factor)))
        if not ok.any():
            continue
        g_new = np.full(idx.size, np.inf)
        g_new[ok] = _signed_by_mode(modes, mode[ok], y_new[ok])
        crossed = ok & (g_old >= 0.0) & (g_new < 0.0)
        moved = ok & ~crossed
        X[moved], t[moved] = y_new[moved], t[moved] + ha[moved]
        K0 = np.where(moved[:, None], K[6], K0)
        g_old = np.where(moved, g_new, g_old)
        done = moved & (t >= t_end * (1 - 1e-12))
        if crossed.any():
            hit = np.flatnonzero(crossed)
            Ks = np.stack([k[hit] for k in K])
            x_hit, frac = _locate(modes, mode[hit], X[hit], ha[hit], Ks)
            fired = _which(modes, mode[hit], x_hit)
            X[hit], t[hit] = x_hit, t[hit] + frac * ha[hit]
            nxt = (np.full(hit.size, -1) if on_guard is None
                   else on_guard(mode[hit], fired, x_hit))  # fmt: skip
            switches[hit] += 1
            stop = (nxt < 0) | (switches[hit] > max_switches)
            for r in np.flatnonzero(stop).tolist():
                j = int(hit[r])
                guard = modes[mode[j]][fired[r]]
                ended[idx[j]] = guard.name if nxt[r] < 0 else None
            done[hit[stop]] = True
            rows = hit[~stop]
            if rows.size:
                mode[rows] = nxt[~stop]
                K0[rows] = flow(idx[rows], X[rows])
                g_old[rows] = _signed_by_mode(modes, mode[rows], X[rows])
        if done.any():
            X_all[idx[done]], t_all[idx[done]] = X[done], t[done]
            keep = ~done
            idx, X, t, h, K0, g_old = idx[keep], X[keep], t[keep], h[keep], K0[keep], g_old[keep]
            mode, switches = mode[keep], switches[keep]
    return BatchPhaseEnd(ended, t_all, X_all)


def _locate(modes, mode: np.ndarray, y: np.ndarray, h: np.ndarray,
            K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """The crossing on each row's step interpolant ``y + h Q [x, x^2, x^3, x^4]``: its
    state (m, n) and step fraction (m,): ten bisections, then the Illinois method (regula
    falsi that halves a stale end's value; superlinear), vectorized over the rows, to
    1e-15 of the step."""
    Q = np.einsum("smn,sp->mnp", K, _P)  # (m, n, 4): K is (7, m, n)

    def at(x: np.ndarray) -> np.ndarray:
        powers = x[:, None] ** np.arange(1, 5)
        return y + h[:, None] * np.einsum("mnp,mp->mn", Q, powers)

    def g(x: np.ndarray) -> np.ndarray:
        return _signed_by_mode(modes, mode, at(x))

    m = y.shape[0]
    a, b = np.zeros(m), np.ones(m)
    fa, fb = np.zeros(m), g(b)  # fa >= 0 > fb (fb re-evaluated on the interpolant)
    # bisection first: a member that starts on its surface (g(0) = 0, just switched) has
    # its crossing inside the step, not at 0, where regula falsi would go
    for _ in range(BISECTIONS_FIRST):
        mid = 0.5 * (a + b)
        f_mid = g(mid)
        below = f_mid < 0.0
        b, fb = np.where(below, mid, b), np.where(below, f_mid, fb)
        a, fa = np.where(below, a, mid), np.where(below, fa, f_mid)
    side = np.zeros(m, dtype=np.intp)
    c = b.copy()
    for _ in range(ILLINOIS_ITERATIONS):
        width = fa - fb
        # the secant through (a, fa >= 0) and (b, fb < 0) crosses zero at b + fb (b - a) / width
        c_new = np.where(width > 0.0, b + fb * (b - a) / np.where(width > 0.0, width, 1.0),
                         0.5 * (a + b))  # fmt: skip
        c_new = np.clip(c_new, a, b)
        converged = np.abs(c_new - c) <= 1e-15
        c = c_new
        if converged.all():
            break
        fc = g(c)
        below = fc < 0.0  # the crossing is in [a, c]: c is the new b
        fa = np.where(below & (side == -1), 0.5 * fa, fa)  # b moved twice: halve the stale fa
        fb = np.where(~below & (side == 1), 0.5 * fb, fb)
        b, fb = np.where(below, c, b), np.where(below, fc, fb)
        a, fa = np.where(below, a, c), np.where(below, fa, fc)
        side = np.where(below, -1, 1)
    return at(c), c


def heel_strike_modes(heel: Guard, others: Sequence[Guard]) -> list[list[Guard]]:
    """The two modes of a stance phase to its heel strike: 0, the heel strike armed;
    1, a scuff waited out (the foot back out of the slope)."""
    return [[heel, *others], [heel.reversed("scuff_end"), *others]]


def heel_strike_switch(
    armed: Callable[[np.ndarray], np.ndarray],
) -> Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
    """The mode switch of :func:`heel_strike_modes` (guard 0 of each mode is the heel's):
    a heel strike where not ``armed`` (rows of states -> booleans) is a scuff (mode 1),
    its end back to mode 0; any other guard ends the phase (-1)."""

    def switch(mode: np.ndarray, guard: np.ndarray, X: np.ndarray) -> np.ndarray:
        heel = guard == 0
        scuff = (mode == 0) & heel & ~armed(X)
        back = (mode == 1) & heel
        return np.where(scuff, 1, np.where(back, 0, -1))

    return switch


def starting_modes(heel: Guard, flow: BatchFlow, X: np.ndarray) -> np.ndarray:
    """Mode 1 (a scuff) for the rows that start with the foot through the slope
    (:func:`~swingleg_pin.walking.engine.starts_scuffing`, row by row)."""
    F = flow(np.arange(X.shape[0]), X)
    assert heel.gradient is not None
    rates = [float(heel.gradient(x) @ f) for x, f in zip(X, F, strict=True)]
    return np.array([starts_scuffing(heel, x, r) for x, r in zip(X, rates, strict=True)],
                    dtype=np.intp)  # fmt: skip

