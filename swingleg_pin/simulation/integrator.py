"""A lean adaptive Runge-Kutta integrator with dense output and event location.

Dormand-Prince 5(4) (Dormand & Prince 1980; the tableau, error weights and
the 4th-order continuous extension are taken from scipy's ``RK45`` class at
import time). Written here rather than calling ``solve_ivp`` because the
right-hand sides of a leg are only a few microseconds of Pinocchio: the
general-purpose driver's overhead per step would dominate.

Features: RMS error control with ``atol + rtol |y|``; FSAL; dense output on
a requested time grid; one scalar event function, checked at each step's end
and at interior points of the step's interpolant (so a short excursion
inside one long step is not missed), located by Brent's method on the
interpolant, then landed on by redoing the step, under error control, with
the step ending at the root (repeated until the root is the step's end), so
the state at the event is as accurate as any other.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.integrate import RK45
from scipy.optimize import brentq

from swingleg_pin.errors import DivergenceError, StepSizeUnderflowError, WorkBudgetError

_A = np.array(RK45.A, dtype=float)
_B = np.array(RK45.B, dtype=float)
_C = np.array(RK45.C, dtype=float)
_E = np.array(RK45.E, dtype=float)
_P = np.array(RK45.P, dtype=float)
_ORDER_EXP = -1.0 / 5.0  # step-size exponent: 1 / (error estimator order + 1)
_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 10.0
_MAX_LANDINGS = 12
_EXPONENTS = np.arange(1.0, 5.0)


@dataclass
class IntegrationStats:
    """Counters of one or more :func:`integrate` calls."""

    rhs_evaluations: int = 0
    accepted_steps: int = 0
    rejected_steps: int = 0


@dataclass
class Outcome:
    """How an :func:`integrate` call ended.

    Attributes:
        t, y: final time and state (the event point if ``event`` is True).
        event: True if it stopped on the event.
        filled: number of output rows written.
        last_step: the step size the error control proposes next (s), to continue with.
    """

    t: float
    y: np.ndarray
    event: bool
    filled: int
    last_step: float


def _rms(x: np.ndarray) -> float:
    return math.sqrt(float(x.dot(x)) / x.size)


def integrate(
    rhs: Callable[[float, np.ndarray], np.ndarray],
    t0: float,
    y0: np.ndarray,
    t_end: float,
    t_out: np.ndarray,
    out: np.ndarray,
    *,
    rtol: float,
    atol: float,
    max_step: float = math.inf,
    first_step: float | None = None,
    event: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
    event_direction: float = 0.0,
    event_spacing: float = math.inf,
    stats: IntegrationStats | None = None,
    on_step: Callable[[float], None] | None = None,
    bound: float = math.inf,
    passive_events: list[tuple[float, float]] | None = None,
    max_rhs: int | None = None,
) -> Outcome:
    """Integrate ``y' = rhs(t, y)`` from ``t0`` to ``t_end`` or the first event.

    Args:
        t_out: increasing output times, all ``>= t0``; row ``i`` of ``out`` gets
            ``y(t_out[i])`` for each ``t_out[i]`` reached.
        out: array of shape (len(t_out), n) to fill.
        event: ``g(t, y)``, vectorized: times (m,) and states (m, n) give (m,)
            values (it may carry ``g.scalar(t, y) -> float``, the same function
            for one state, used in root finding). The run stops where ``g``
            crosses zero in ``event_direction`` (+1 upward, -1 downward, 0 either).
        event_spacing: ``g`` is checked on the interpolant at least this often (s),
            besides each step's end.
        on_step: called with the time after each accepted step (progress display).
        bound: largest allowed ``max |y|``; beyond it :class:`DivergenceError`.
        passive_events: if given, ``event`` does not stop the run: every zero
            crossing is located on the interpolant and appended as ``(time,
            +1 or -1)`` (only valid when the right-hand side does not switch there).
        max_rhs: budget of right-hand-side evaluations, counted in ``stats``
            (so shared by the calls that share it); past it :class:`WorkBudgetError`.
    Returns:
        an :class:`Outcome`. Raises :class:`StepSizeUnderflowError` if the step
        collapses (divergence or a singular right-hand side).
    """
    st = stats if stats is not None else IntegrationStats()
    n = y0.size
    K = np.empty((7, n))
    t, y = float(t0), np.array(y0, dtype=float)
    K[0] = rhs(t, y)
    st.rhs_evaluations += 1
    if first_step is None:
        h = _initial_step(rhs, t, y, K[0], rtol, atol, st, max_step)
    else:
        h = first_step
    filled = int(np.searchsorted(t_out, t, side="left"))  # earlier outputs are not ours
    g_old = float(event(np.array([t]), y[None, :])[0]) if event is not None else 0.0
    last = h
    landings = 0
    h_free = h  # the step size the error control wanted before landing on an event
    while t < t_end:
        if t_end - t <= 1e-12 * max(1.0, abs(t_end)):  # round-off short of the end
            stop = int(np.searchsorted(t_out, t_end, side="right"))
            out[filled:stop] = y
            filled, t = stop, t_end
            break
        if max_rhs is not None and st.rhs_evaluations > max_rhs:
            raise WorkBudgetError(t, y, max_rhs)
        h_wanted = h
        h = min(h, max_step, t_end - t)
        lands_on_end = h == t_end - t
        if h <= 1e-15 * max(1.0, abs(t)):
            raise StepSizeUnderflowError(t, y)
        y_new, err = _step(rhs, t, y, h, K, st)
        scale = atol + rtol * np.maximum(np.abs(y), np.abs(y_new))
        en = _rms(err / scale)
        if not math.isfinite(en):
            st.rejected_steps += 1
            h *= _MIN_FACTOR
            continue
        if en > 1.0:
            st.rejected_steps += 1
            h *= max(_MIN_FACTOR, _SAFETY * en**_ORDER_EXP)
            continue
        t_new = t_end if lands_on_end else t + h
        Q = None  # dense output, y(t + x h) = y + h Q [x, x^2, x^3, x^4], built when needed
        hit, g_end = None, 0.0
        if event is not None and passive_events is not None:
            Q = K.T @ _P
            g_end = _record_crossings(event, event_spacing, t, y, h, Q, g_old, passive_events)
        elif event is not None:
            Q = K.T @ _P
            hit, g_end = _find_event(event, event_direction, event_spacing, t, y, h, Q, g_old)
        if hit is not None and hit - t <= 1e-12 * max(1.0, abs(t)):
            # the surface is crossed right where the step starts: the event is here
            return Outcome(t, y, True, filled, last)
        if hit is not None and t_new - hit > 1e-12 + 1e-9 * h and landings < _MAX_LANDINGS:
            # an event inside the step: redo the step, error-controlled, to end on it
            if landings == 0:
                h_free = h
            landings += 1
            h = hit - t
            continue
        st.accepted_steps += 1
        t_stop = t_new if hit is None else hit
        stop = int(np.searchsorted(t_out, t_stop, side="right"))
        if stop > filled:
            if hit is None and stop == filled + 1 and t_out[filled] == t_new:
                out[filled] = y_new  # the one output is the step's end
            else:
                if Q is None:
                    Q = K.T @ _P
                x = (t_out[filled:stop] - t) / h
                out[filled:stop] = y + h * (_powers(x) @ Q.T)
            filled = stop
        if hit is not None:
            if t_new - hit > 1e-12 + 1e-9 * h:  # landing did not converge: interpolate
                assert Q is not None  # built by the event search that found ``hit``
                x = np.array([(hit - t) / h])
                return Outcome(hit, (y + h * (_powers(x) @ Q.T))[0], True, filled, h_free)
            return Outcome(t_new, y_new, True, filled, h_free if landings else h)
        landings = 0
        factor = _MAX_FACTOR if en == 0.0 else min(_MAX_FACTOR, _SAFETY * en**_ORDER_EXP)
        t, y = t_new, y_new
        if np.abs(y).max() > bound:
            raise DivergenceError(t, y, bound)
        K[0] = K[6]
        g_old = g_end
        if on_step is not None:
            on_step(t)
        # a step shortened to end on t_end does not shrink the error control's proposal
        h = max(h * factor, h_wanted) if h < h_wanted and factor >= 1.0 else h * factor
        last = h
    return Outcome(t, y, False, filled, last)


def _powers(x: np.ndarray) -> np.ndarray:
    """Rows ``[x, x^2, x^3, x^4]``, shape (m, 4)."""
    return x[:, None] ** _EXPONENTS


def _step(
    rhs: Callable[[float, np.ndarray], np.ndarray],
    t: float,
    y: np.ndarray,
    h: float,
    K: np.ndarray,
    st: IntegrationStats,
) -> tuple[np.ndarray, np.ndarray]:
    """One Dormand-Prince step from ``(t, y)`` with ``K[0] = rhs(t, y)`` already set."""
    for s in range(1, 6):
        K[s] = rhs(t + _C[s] * h, y + h * (_A[s, :s] @ K[:s]))
    y_new = y + h * (_B @ K[:6])
    K[6] = rhs(t + h, y_new)
    st.rhs_evaluations += 6
    return y_new, h * (_E @ K)


def _on_interpolant(
    event: Callable[[np.ndarray, np.ndarray], np.ndarray],
    t: float,
    y: np.ndarray,
    h: float,
    Q: np.ndarray,
) -> Callable[[float], float]:
    """``x -> g(t + x h, y(t + x h))`` on the step's interpolant (for root finding)."""
    scalar = getattr(event, "scalar", None)

    def g_at(x: float) -> float:
        x2 = x * x
        ys = y + h * (Q @ np.array((x, x2, x2 * x, x2 * x2)))
        if scalar is not None:  # an optional scalar fast path of the same function
            return scalar(t + x * h, ys)
        return float(event(np.array([t + x * h]), ys[None, :])[0])

    return g_at


def _sample_event(
    event: Callable[[np.ndarray, np.ndarray], np.ndarray],
    spacing: float,
    t: float,
    y: np.ndarray,
    h: float,
    Q: np.ndarray,
    g_old: float,
) -> tuple[np.ndarray, np.ndarray]:
    """``(x, g)``: step fractions ``0, ..., 1`` at most ``spacing`` apart and ``g`` there."""
    m = max(1, math.ceil(h / spacing - 1e-9))
    x = np.arange(1, m + 1) / m
    g = event(t + x * h, y + h * (_powers(x) @ Q.T))
    return np.concatenate(([0.0], x)), np.concatenate(([g_old], g))


def _root(g_at: Callable[[float], float], lo: float, hi: float, h: float) -> float:
    """Step fraction of the crossing in ``[lo, hi]`` (``lo`` if, re-evaluated, it is already past).

    ``g`` at the bracket's start came from the previous step's interpolant; re-evaluated on
    this one it may already lie on the far side: the crossing is then at the start.
    """
    g_lo, g_hi = g_at(lo), g_at(hi)
    if g_lo == 0.0 or (g_lo > 0.0) == (g_hi > 0.0):
        return lo
    # 1e-13 s in time is far below any event time accuracy that matters here
    return brentq(g_at, lo, hi, xtol=min(1e-13 / h, 1e-3), rtol=1e-15)


def _find_event(
    event: Callable[[np.ndarray, np.ndarray], np.ndarray],
    direction: float,
    spacing: float,
    t: float,
    y: np.ndarray,
    h: float,
    Q: np.ndarray,
    g_old: float,
) -> tuple[float | None, float]:
    """``(time of the first wanted crossing in (t, t + h] or None, g at t + h)``."""
    xs, g = _sample_event(event, spacing, t, y, h, Q, g_old)
    a, b = g[:-1], g[1:]
    if direction > 0:
        hits = np.flatnonzero((a <= 0.0) & (b > 0.0))
    elif direction < 0:
        hits = np.flatnonzero((a >= 0.0) & (b < 0.0))
    else:
        hits = np.flatnonzero(((a < 0.0) & (b >= 0.0)) | ((a > 0.0) & (b <= 0.0)))
    if hits.size == 0:
        return None, float(g[-1])
    j = int(hits[0])
    x_root = _root(_on_interpolant(event, t, y, h, Q), float(xs[j]), float(xs[j + 1]), h)
    return t + x_root * h, float(g[-1])


def _record_crossings(
    event: Callable[[np.ndarray, np.ndarray], np.ndarray],
    spacing: float,
    t: float,
    y: np.ndarray,
    h: float,
    Q: np.ndarray,
    g_old: float,
    log: list[tuple[float, float]],
) -> float:
    """Append every crossing of ``event`` in ``(t, t + h]`` to ``log``; return g at the end."""
    xs, g = _sample_event(event, spacing, t, y, h, Q, g_old)
    a, b = g[:-1], g[1:]
    up = (a <= 0.0) & (b > 0.0)
    down = (a > 0.0) & (b <= 0.0)
    crossings = np.flatnonzero(up | down)
    if crossings.size:
        g_at = _on_interpolant(event, t, y, h, Q)
        for j in crossings:
            x_root = _root(g_at, float(xs[j]), float(xs[j + 1]), h)
            log.append((t + x_root * h, 1.0 if up[j] else -1.0))
    return float(g[-1])


def _initial_step(
    rhs: Callable[[float, np.ndarray], np.ndarray],
    t: float,
    y: np.ndarray,
    f0: np.ndarray,
    rtol: float,
    atol: float,
    st: IntegrationStats,
    max_step: float = math.inf,
) -> float:
    """Hairer, Norsett & Wanner's starting step heuristic (Solving ODEs I, II.4).

    From a state that is zero at the tolerance's scale (an error state on its
    reference), the usual cap ``100 h0`` with ``h0 = 1e-6`` would force a slow
    ramp-up: there the curvature estimate alone decides, up to ``max_step``.
    """
    scale = atol + rtol * np.abs(y)
    d0, d1 = _rms(y / scale), _rms(f0 / scale)
    h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
    f1 = rhs(t + h0, y + h0 * f0)
    st.rhs_evaluations += 1
    d2 = _rms((f1 - f0) / scale) / h0
    h1 = max(1e-6, h0 * 1e-3) if max(d1, d2) <= 1e-15 else (0.01 / max(d1, d2)) ** 0.2
    if d0 < 1e-5:
        return min(max_step, h1)
    return min(100 * h0, h1)
