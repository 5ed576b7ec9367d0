"""A lean adaptive Runge-Kutta integrator with dense output and event location.

Two embedded pairs (:class:`Method`), their coefficients taken from scipy's
classes at import time:

* ``dopri5``: Dormand-Prince 5(4) (Dormand & Prince 1980; ``RK45``), 6 new
  stages per step, a 4th-order continuous extension from the stages;
* ``dop853``: Dormand-Prince 8(5,3) (Hairer, Norsett & Wanner, Solving ODEs I,
  II.10; ``DOP853``), 12 new stages per step, scipy's error estimate mixing
  the 5th- and 3rd-order estimators, and a 7th-order continuous extension
  that costs 3 more stages in steps that need it (outputs or events inside).

Written here rather than calling ``solve_ivp`` because the right-hand sides
of a leg are only a few microseconds of Pinocchio: the general-purpose
driver's overhead per step would dominate.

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
from typing import Protocol

import numpy as np
from scipy.integrate import DOP853, RK45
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


def _dop853_monomials() -> np.ndarray:
    """Rows: the monomial coefficients (x^1 .. x^7) of DOP853's dense-output basis.

    scipy evaluates ``y(x) = y0 + x (F0 + (1 - x) (F1 + x (F2 + (1 - x) (F3 + ...))))``;
    expanded, ``F_i`` multiplies ``x^ceil((i+1)/2) ... (1 - x)^floor((i+1)/2)``.
    """
    rows = np.zeros((7, 7))
    for i in range(7):
        poly = np.polynomial.Polynomial([1.0])
        for k in range(i + 1):
            poly = poly * (
                np.polynomial.Polynomial([0.0, 1.0])
                if k % 2 == 0
                else np.polynomial.Polynomial([1.0, -1.0])
            )
        coef = np.zeros(8)
        coef[: poly.coef.size] = poly.coef
        rows[i] = coef[1:]
    return rows


#: Groups of a state's components, each under its own tolerance: ``(indices, rtol, atol)``.
ErrorGroups = tuple[tuple[np.ndarray, float, float], ...]


class InPlaceRHS(Protocol):
    """A right-hand side with an in-place form: ``rhs(t, y)`` returns ``y'``, and
    ``rhs.into(t, y, out)`` writes it into ``out`` (the integrator uses it when present)."""

    into: Callable[[float, np.ndarray, np.ndarray], None]

    def __call__(self, t: float, y: np.ndarray) -> np.ndarray: ...


class EventFunction(Protocol):
    """An event function over many states, ``g(t, y) -> (m,)``, with its one-state form
    ``g.scalar(t, y) -> float`` (the same function, for the root search)."""

    scalar: Callable[[float, np.ndarray], float]

    def __call__(self, t: np.ndarray, y: np.ndarray) -> np.ndarray: ...


class Method:
    """An embedded Runge-Kutta pair with its error norm and continuous extension.

    Attributes:
        name: ``"dopri5"`` or ``"dop853"``; description: for results' statistics.
        stages: new right-hand sides per step (FSAL: the last one is the next step's first).
        beta: weight of the previous error in the step-size control (0: none).
        order: the order the step size follows (its exponent ``-1 / (order + 1)``).
        powers: exponents ``1 .. p`` of the dense output ``y + h Q [x, ..., x^p]``.
    """

    def __init__(self, name: str) -> None:
        self.name = name
        if name == "dopri5":
            self.A, self.B, self.C = _A, _B, _C
            self.stages, self.order = 6, 4
            self.description = "dopri5 (adaptive Dormand-Prince 5(4), stop events)"
            self.powers = np.arange(1.0, 5.0)
        elif name == "dop853":
            self.A = np.array(DOP853.A, dtype=float)
            self.B = np.array(DOP853.B, dtype=float)
            self.C = np.array(DOP853.C, dtype=float)
            self.E3 = np.array(DOP853.E3, dtype=float)
            self.E5 = np.array(DOP853.E5, dtype=float)
            self._E53 = np.vstack((self.E5, self.E3))
            self.D = np.array(DOP853.D, dtype=float)
            self.A_extra = np.array(DOP853.A_EXTRA, dtype=float)
            self.C_extra = np.array(DOP853.C_EXTRA, dtype=float)
            self.stages, self.order = 12, 7
            self.description = "dop853 (adaptive Dormand-Prince 8(5,3), stop events)"
            self.powers = np.arange(1.0, 8.0)
            mono = _dop853_monomials()
            # Q = (F^T M) / h with F = [dy, h K0 - dy, 2 dy - h (Kf + K0), h D K]:
            # Q = K^T DM + dy/h (M0 - M1 + 2 M2), the K0, Kf terms folded into DM
            dm = self.D.T @ mono[3:]
            dm[0] += mono[1] - mono[2]
            dm[self.stages] -= mono[2]
            self._dense_k = dm
            self._dense_dy = mono[0] - mono[1] + 2.0 * mono[2]
        else:
            raise ValueError(f"unknown method {name!r}")
        self.order_exp = -1.0 / (self.order + 1)
        # step-size control: I for dopri5; PI (Hairer's "Lund stabilization", Solving
        # ODEs I, IV.2, with his suggested beta = 0.04) for dop853, whose error estimate
        # swings from step to step on small systems (a quarter of its steps were rejected)
        self.beta = 0.04 if name == "dop853" else 0.0
        self.rows = self.stages + 1 + (3 if name == "dop853" else 0)  # K's rows
        # rows [1, a_i] of every combination (stages, y_new, dense-output stages), by stage
        extra = 3 if name == "dop853" else 0
        comb = np.zeros((self.stages + 1 + extra, self.rows + 1))
        for i in range(1, self.stages):
            comb[i, 1 : i + 1] = self.A[i, :i]
        comb[self.stages, 1 : self.stages + 1] = self.B
        self._stage_times = [(i, float(self.C[i])) for i in range(1, self.stages)]
        self._extra_times: list[tuple[int, float]] = []
        if extra:
            for k in range(3):
                i = self.stages + 1 + k
                comb[i, 1 : i + 1] = self.A_extra[k, :i]
                self._extra_times.append((i, float(self.C_extra[k])))
        self._combination = comb

    def work(self, n: int) -> StageWork:
        """A work space for this pair's steps of an n-dimensional system."""
        return StageWork(self.rows, n, self._combination.shape[0])

    def step(
        self,
        rhs: Callable[[float, np.ndarray], np.ndarray],
        t: float,
        y: np.ndarray,
        h: float,
        work: StageWork,
        st: IntegrationStats,
    ) -> tuple[np.ndarray, np.ndarray]:
        """One step from ``(t, y)`` with ``work.K[0] = rhs(t, y)``: ``(y_new, the K rows)``.

        Each stage's state ``y + h sum_j a_ij K_j`` is one product of the row
        ``[1, h a_i]`` with ``[y; K]`` (the hot loop: one numpy call a stage).
        """
        s = self.stages
        W, views, rows = work.W, work.views, work.rows
        W[0] = y
        np.multiply(self._combination, h, out=work.coef)
        work.coef[:, 0] = 1.0
        into = getattr(rhs, "into", None)  # rhs.into(t, y, out) writes in place
        if into is not None:
            for i, c in self._stage_times:
                into(t + c * h, rows[i] @ views[i], W[i + 1])
            y_new = rows[s] @ views[s]
            into(t + h, y_new, W[s + 1])
        else:
            for i, c in self._stage_times:
                W[i + 1] = rhs(t + c * h, rows[i] @ views[i])
            y_new = rows[s] @ views[s]
            W[s + 1] = rhs(t + h, y_new)
        st.rhs_evaluations += s
        return y_new, work.K[: s + 1]

    def error_norm(self, K: np.ndarray, h: float, scale: np.ndarray) -> float:
        """The scaled error estimate of a step (accept at <= 1; inf or NaN, which the caller
        rejects, when a stage went non-finite: quietly, no numpy warning)."""
        with np.errstate(invalid="ignore", over="ignore"):
            if self.name == "dopri5":
                return _rms(h * (_E @ K) / scale)
            err = (self._E53 @ K) / scale  # both estimators in one product
            e5, e3 = (err * err).sum(axis=1).tolist()
        if e5 == 0.0 and e3 == 0.0:
            return 0.0
        return abs(h) * e5 / math.sqrt((e5 + 0.01 * e3) * scale.size)

    def dense(
        self,
        rhs: Callable[[float, np.ndarray], np.ndarray],
        t: float,
        y: np.ndarray,
        y_new: np.ndarray,
        h: float,
        work: StageWork,
        st: IntegrationStats,
    ) -> np.ndarray:
        """``Q`` (n, p) of the step's dense output ``y(t + x h) = y + h Q [x, ..., x^p]``."""
        K = work.K
        if self.name == "dopri5":
            return K.T @ _P
        W, views, rows = work.W, work.views, work.rows  # as the step left them
        for i, c in self._extra_times:
            W[i + 1] = rhs(t + c * h, rows[i] @ views[i])
        st.rhs_evaluations += 3
        return work.K.T @ self._dense_k + np.multiply.outer((y_new - y) / h, self._dense_dy)


class StageWork:
    """A step's work space: ``W = [y; K_0; K_1; ...]`` and its leading views.

    Attributes:
        W: (rows + 1, n); K: its rows from 1 (the stages' derivatives).
        views: ``W[: i + 1]`` for every stage ``i`` (made once: the loop does not slice).
        coef: the step's combination rows ``[1, h a_i]`` (set by :meth:`Method.step`);
        rows: ``coef[i, : i + 1]``, made once.
    """

    def __init__(self, rows: int, n: int, combinations: int) -> None:
        self.W = np.zeros((rows + 1, n))
        self.K = self.W[1:]
        self.views = [self.W[: i + 1] for i in range(rows + 1)]
        self.coef = np.zeros((combinations, rows + 1))
        self.rows = [self.coef[i, : i + 1] for i in range(combinations)]


DOPRI5 = Method("dopri5")
DOP853_METHOD = Method("dop853")
METHODS = {"dopri5": DOPRI5, "dop853": DOP853_METHOD}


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
    method: Method = DOPRI5,
    work: StageWork | None = None,
    error_groups: ErrorGroups | None = None,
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
        method: the Runge-Kutta pair (:data:`DOPRI5` or :data:`DOP853_METHOD`).
        work: ``method.work(n)``, to reuse over many calls (a run of many control
            periods); made here if not given.
        error_groups: ``(indices, rtol, atol)`` of groups of components, each under its
            own tolerance (these replace ``rtol``, ``atol``; a step's error is the largest
            group's): e.g. a state's variational equations under a looser tolerance than
            the state. Default: every component under ``rtol``, ``atol``.
    Returns:
        an :class:`Outcome`. Raises :class:`StepSizeUnderflowError` if the step
        collapses (divergence or a singular right-hand side).
    """
    st = stats if stats is not None else IntegrationStats()
    n = y0.size
    if work is None:
        work = method.work(n)
    K = work.K
    last_stage, order_exp, powers = method.stages, method.order_exp, method.powers
    beta = method.beta
    t, y = float(t0), np.array(y0, dtype=float)
    into = getattr(rhs, "into", None)  # rhs.into(t, y, out) writes in place
    if into is not None:
        into(t, y, K[0])
    else:
        K[0] = rhs(t, y)
    st.rhs_evaluations += 1
    if first_step is None:
        h = _initial_step(rhs, t, y, K[0], rtol, atol, st, max_step, method.order)
    else:
        h = first_step
    filled = int(t_out.searchsorted(t, side="left"))  # earlier outputs are not ours
    g_old = float(event(np.array([t]), y[None, :])[0]) if event is not None else 0.0
    last = h
    landings = 0
    rejected = False  # a step was rejected since the last accepted one
    en_old = 1.0
    h_free = h  # the step size the error control wanted before landing on an event
    while t < t_end:
        if t_end - t <= 1e-12 * max(1.0, abs(t_end)):  # round-off short of the end
            stop = int(t_out.searchsorted(t_end, side="right"))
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
        y_new, stages = method.step(rhs, t, y, h, work, st)
        size_new = np.abs(y_new)
        if error_groups is None:
            scale = atol + rtol * np.maximum(np.abs(y), size_new)
            en = method.error_norm(stages, h, scale)
        else:
            en = max(method.error_norm(stages[:, idx], h,
                                       a_tol + r_tol * np.maximum(np.abs(y[idx]), size_new[idx]))
                     for idx, r_tol, a_tol in error_groups)  # fmt: skip
        if not math.isfinite(en):
            st.rejected_steps += 1
            rejected = True
            h *= _MIN_FACTOR
            continue
        if en > 1.0:
            st.rejected_steps += 1
            rejected = True
            h *= max(_MIN_FACTOR, _SAFETY * en**order_exp)
            continue
        t_new = t_end if lands_on_end else t + h
        Q = None  # dense output, y(t + x h) = y + h Q [x, x^2, x^3, x^4], built when needed
        hit, g_end = None, 0.0
        if event is not None:
            Q = method.dense(rhs, t, y, y_new, h, work, st)
        if event is not None and passive_events is not None:
            assert Q is not None
            g_end = _record_crossings(
                event, event_spacing, t, y, h, Q, g_old, passive_events, powers
            )
        elif event is not None:
            assert Q is not None
            hit, g_end = _find_event(
                event, event_direction, event_spacing, t, y, h, Q, g_old, powers
            )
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
        stop = int(t_out.searchsorted(t_stop, side="right"))
        if stop > filled:
            if hit is None and stop == filled + 1 and t_out[filled] == t_new:
                out[filled] = y_new  # the one output is the step's end
            else:
                if Q is None:
                    Q = method.dense(rhs, t, y, y_new, h, work, st)
                x = (t_out[filled:stop] - t) / h
                out[filled:stop] = y + h * (_powers(x, powers) @ Q.T)
            filled = stop
        if hit is not None:
            if t_new - hit > 1e-12 + 1e-9 * h:  # landing did not converge: interpolate
                assert Q is not None  # built by the event search that found ``hit``
                x = np.array([(hit - t) / h])
                return Outcome(hit, (y + h * (_powers(x, powers) @ Q.T))[0], True, filled, h_free)
            return Outcome(t_new, y_new, True, filled, h_free if landings else h)
        landings = 0
        if en == 0.0:
            factor = _MAX_FACTOR
        elif beta:  # Lund stabilization (PI control): fewer rejected steps
            factor = min(_MAX_FACTOR, _SAFETY * en ** (order_exp + 0.2 * beta) * en_old**beta)
        else:
            factor = min(_MAX_FACTOR, _SAFETY * en**order_exp)
        en_old = max(en, 1e-4)
        if rejected:  # no growth right after a rejection (as scipy's RK): no see-saw
            factor = min(1.0, factor)
            rejected = False
        t, y = t_new, y_new
        if size_new.max() > bound:
            raise DivergenceError(t, y, bound)
        K[0] = K[last_stage]
        g_old = g_end
        if on_step is not None:
            on_step(t)
        # a step shortened to end on t_end does not shrink the error control's proposal
        h = max(h * factor, h_wanted) if h < h_wanted and factor >= 1.0 else h * factor
        last = h
    return Outcome(t, y, False, filled, last)


def _powers(x: np.ndarray, powers: np.ndarray) -> np.ndarray:
    """Rows ``[x, x^2, ..., x^p]``, shape (m, p)."""
    return x[:, None] ** powers


def _on_interpolant(
    event: Callable[[np.ndarray, np.ndarray], np.ndarray],
    t: float,
    y: np.ndarray,
    h: float,
    Q: np.ndarray,
    powers: np.ndarray,
) -> Callable[[float], float]:
    """``x -> g(t + x h, y(t + x h))`` on the step's interpolant (for root finding)."""
    scalar = getattr(event, "scalar", None)

    def g_at(x: float) -> float:
        ys = y + h * (Q @ (x**powers))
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
    powers: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """``(x, g)``: step fractions ``0, ..., 1`` at most ``spacing`` apart and ``g`` there."""
    x, g = _sample_points(event, spacing, t, y, h, Q, powers)
    return np.concatenate(([0.0], x)), np.concatenate(([g_old], g))


#: sample fractions and their powers by (m, p): constants, memoized
_SAMPLES: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}


def _sample_points(
    event: Callable[[np.ndarray, np.ndarray], np.ndarray],
    spacing: float,
    t: float,
    y: np.ndarray,
    h: float,
    Q: np.ndarray,
    powers: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """``(x, g)`` at the step fractions ``1/m, ..., 1`` (``m`` from ``spacing``)."""
    m = max(1, math.ceil(h / spacing - 1e-9))
    key = (m, powers.size)
    cached = _SAMPLES.get(key)
    if cached is None:  # the fractions and their powers of a given m (small m kept)
        x = np.arange(1, m + 1) / m
        cached = (x, (x[:, None] ** powers).T.copy())
        if m <= 64:
            _SAMPLES[key] = cached
    x, xp = cached
    return x, event(t + x * h, y + h * (Q @ xp).T)


def _root(g_at: Callable[[float], float], lo: float, hi: float, h: float) -> float:
    """Step fraction of the crossing in ``[lo, hi]`` (``lo`` if, re-evaluated, it is already past).

    ``g`` at the bracket's start came from the previous step's interpolant; re-evaluated on
    this one it may already lie on the far side: the crossing is then at the start. A
    bracket's end that, re-evaluated, is exactly on the surface is the crossing (a step
    landed on its event: the sampled and the re-evaluated ``g`` may round apart there).
    """
    g_lo, g_hi = g_at(lo), g_at(hi)
    if g_hi == 0.0 and g_lo != 0.0:  # re-evaluated, the bracket's end is on the surface
        return hi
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
    powers: np.ndarray,
) -> tuple[float | None, float]:
    """``(time of the first wanted crossing in (t, t + h] or None, g at t + h)``."""
    x, g_new = _sample_points(event, spacing, t, y, h, Q, powers)
    # most steps stay on their side: one reduction tells
    if (direction > 0 and g_new.max() <= 0.0) or (direction < 0 and g_new.min() >= 0.0):
        return None, float(g_new[-1])
    xs, g = np.concatenate(([0.0], x)), np.concatenate(([g_old], g_new))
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
    g_at = _on_interpolant(event, t, y, h, Q, powers)
    x_root = _root(g_at, float(xs[j]), float(xs[j + 1]), h)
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
    powers: np.ndarray,
) -> float:
    """Append every crossing of ``event`` in ``(t, t + h]`` to ``log``; return g at the end."""
    xs, g = _sample_event(event, spacing, t, y, h, Q, g_old, powers)
    a, b = g[:-1], g[1:]
    up = (a <= 0.0) & (b > 0.0)
    down = (a > 0.0) & (b <= 0.0)
    crossings = np.flatnonzero(up | down)
    if crossings.size:
        g_at = _on_interpolant(event, t, y, h, Q, powers)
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
    order: int = 4,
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
    h1 = max(1e-6, h0 * 1e-3) if max(d1, d2) <= 1e-15 else (0.01 / max(d1, d2)) ** (1 / (order + 1))
    if d0 < 1e-5:
        return min(max_step, h1)
    return min(100 * h0, h1)
