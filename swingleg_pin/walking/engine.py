"""A walker's continuous phases on the package's integrator, with their variational equations.

Every stance phase is a :class:`~swingleg_pin.leg.Leg` (its force layers included) with
zero motor torque, integrated by :func:`swingleg_pin.simulation.integrator.integrate`
(DOP853 at rtol 1e-11, atol 1e-12) to the first of its **guards**: scalar functions of the
state that end the phase when one crosses zero in its direction (a heel strike, a knee
strike, a fall). The guards enter the integrator as one event function, the smallest
of ``-direction * g_i``, which crosses zero downward exactly when the first guard fires;
the integrator lands a step on it, so the state there is as accurate as any other.

With ``variational`` the state carries the state transition matrix ``Phi`` (2 nv x 2 nv)
beside it: ``Phi' = [[0, I], [da/dq, da/dv]] Phi`` with the exact derivatives of
:meth:`~swingleg_pin.leg.Leg.forward_dynamics_derivatives` (Pinocchio's ABA derivatives plus
the layers' Jacobians), integrated on the same steps as the state, under its own error
control: ``Phi`` at :data:`PHI_TOLERANCE_FACTOR` (100) times the state's tolerance (rtol
1e-9 beside the state's 1e-11; each group under its own, the ``error_groups`` of
:func:`~swingleg_pin.simulation.integrator.integrate`). Under the state's own tolerance
``Phi`` set the steps where the knee stop's sharp switch (r = 1e6) makes ``da/dx`` a narrow
pulse the state hardly sees: a biped's variational step took 23 000 right-hand sides, 17 000
this way, its transition matrix within 2e-8 of one integrated at rtol 1e-13 (a test: 1e-7);
left with no error control at all, ``Phi`` misses that pulse by 1e-6 whatever the state's
tolerance.

The heel strike of a passive walker is a guard that counts only once the stance leg is
past the slope normal: the swing foot passing through the slope near mid-stance (the
scuffing that McGeer 1990 and Garcia et al. 1998 ignore) switches the phase to one that
waits for the foot to come back out (:func:`run_to_heel_strike`); the dynamics are the
same on both sides, so the switch changes neither the state nor ``Phi``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from swingleg_pin.leg import Leg
from swingleg_pin.simulation.integrator import DOP853_METHOD, ErrorGroups, integrate

#: Integration tolerances of the stance phases.
RTOL, ATOL = 1e-11, 1e-12
#: Guards are checked on each step's interpolant at least this often (s).
GUARD_SPACING_S = 0.01
#: Spacing of the dense samples of a phase (s), for figures and replays.
DENSE_SPACING_S = 0.002
#: Most phase switches (scuffs in and out) in one stance phase before it is refused.
MAX_SWITCHES = 20
#: Right-hand sides one phase may take before it is refused (:class:`WorkBudgetError`: a
#: closed loop too stiff for the explicit integrator, gains far too high); a biped's step with
#: its variational equations takes about 30 000, a passive walker's a few thousand.
MAX_RHS_PER_PHASE = 250_000
#: ``Phi``'s tolerance over the state's (module docstring).
PHI_TOLERANCE_FACTOR = 100.0


@dataclass(frozen=True)
class Guard:
    """A phase's end: ``values(X) -> (m,)`` on states ``X`` (m, n) and ``scalar(x) ->
    float`` on one state (the same function: the integrator samples the first and its root
    search calls the second), crossing zero in ``direction`` (+1 upward, -1 downward);
    ``gradient(x) -> (n,)``, ``dg/dx`` at one state, where the surface's saltation matrix
    or rate is needed."""

    name: str
    values: Callable[[np.ndarray], np.ndarray]
    scalar: Callable[[np.ndarray], float]
    direction: float
    gradient: Callable[[np.ndarray], np.ndarray] | None = None

    def reversed(self, name: str) -> Guard:
        """The same surface crossed the other way."""
        return Guard(name, self.values, self.scalar, -self.direction, self.gradient)

    def at(self, x: np.ndarray) -> float:
        """``g(x)`` at one state."""
        return float(self.scalar(x))


def fall_guards(rate: int) -> list[Guard]:
    """The falls of a state whose stance angle is ``x[0]`` and stance rate ``x[rate]``:
    ``fell_backward`` (the stance rate reaches 0 before the stance leg passes the slope
    normal) and ``hip_below_ground`` (``|theta1| = pi/2``)."""
    return [
        Guard("fell_backward", lambda X: np.where(X[:, 0] < 0.0, X[:, rate], 1.0 + X[:, 0]),
              lambda x: x[rate] if x[0] < 0.0 else 1.0 + x[0], -1.0),
        Guard("hip_below_ground", lambda X: np.cos(X[:, 0]), lambda x: math.cos(x[0]), -1.0),
    ]  # fmt: skip


class StanceFlow:
    """``x' = (v, FD(q, v, 0))`` of a leg (layers included) as the integrator's right-hand
    side, with its in-place form; with ``variational`` on ``y = (x, vec Phi)``; with an
    ``integrand`` (``(q, v) -> (k,)``, e.g. layers' powers in W) of ``integrals`` values,
    their time integrals appended to ``y`` (integrated under the same error control: a
    phase's work and losses to the integrator's tolerance); with a ``clock`` (``t -> None``),
    told the time (s from the step's start) before each evaluation, for layers that depend on
    it (a controller tracking targets in time)."""

    def __init__(
        self,
        leg: Leg,
        variational: bool = False,
        integrand: Callable[[np.ndarray, np.ndarray], Sequence[float]] | None = None,
        integrals: int = 0,
        clock: Callable[[float], None] | None = None,
    ) -> None:
        self.leg = leg
        self.clock = clock
        n = self.n = leg.nv
        self.variational = variational
        self.integrand = integrand
        self.integrals = integrals if integrand is not None else 0
        self.states = 2 * n + (4 * n * n if variational else 0)  # y before the integrals
        self.size = self.states + self.integrals
        #: the components of ``y`` under the phase's tolerance (the state and the
        #: integrals) and ``Phi``'s, under :data:`PHI_TOLERANCE_FACTOR` times it
        self.plain_components = np.r_[0 : 2 * n, self.states : self.size]
        self.phi_components = np.arange(2 * n, self.states)
        self._tau = np.zeros(n)
        self._plain = not leg.layers  # no layer: Pinocchio's calls directly
        self._a = np.zeros((2 * n, 2 * n))  # dx'/dx, its top rows [0, I] fixed
        self._a[:n, n:] = np.eye(n)

    def acceleration(self, x: np.ndarray) -> np.ndarray:
        """``FD(q, v, 0)`` (nv,)."""
        n, leg = self.n, self.leg
        if self._plain:
            return pin.aba(leg.model, leg.data, x[:n], x[n : 2 * n], self._tau)
        return leg.forward_dynamics(x[:n], x[n : 2 * n], self._tau)

    def f(self, x: np.ndarray, t: float = 0.0) -> np.ndarray:
        """``x'`` (2 nv,) at the state ``x`` (and the time ``t``, s, for a clocked flow)."""
        n = self.n
        if self.clock is not None:
            self.clock(t)
        return np.concatenate([x[n : 2 * n], self.acceleration(x)])

    def _derivatives(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n, leg = self.n, self.leg
        q, v = x[:n], x[n : 2 * n]
        if self._plain:
            dq, dv, _ = pin.computeABADerivatives(leg.model, leg.data, q, v, self._tau)
            return dq, dv
        d = leg.forward_dynamics_derivatives(q, v, self._tau)
        return d.da_dq, d.da_dv

    def __call__(self, t: float, y: np.ndarray) -> np.ndarray:
        out = np.empty(self.size)
        self.into(t, y, out)
        return out

    def into(self, t: float, y: np.ndarray, out: np.ndarray) -> None:
        """Write ``y'`` into ``out``."""
        n = self.n
        if self.clock is not None:
            self.clock(t)
        out[:n] = y[n : 2 * n]
        if not self.variational:
            out[n : 2 * n] = self.acceleration(y)
        else:
            a = self._a
            a[n:, :n], a[n:, n:] = self._derivatives(y)
            # computeABADerivatives leaves the acceleration at the total torque in data.ddq
            out[n : 2 * n] = self.leg.data.ddq
            m = 2 * n
            np.matmul(a, y[m : self.states].reshape(m, m),
                      out=out[m : self.states].reshape(m, m))  # fmt: skip
        if self.integrand is not None:
            out[self.states :] = self.integrand(y[:n], y[n : 2 * n])


class _FirstGuard:
    """The integrator's one event function: ``min_i (-direction_i g_i)``, crossing zero
    downward when the first guard fires."""

    def __init__(self, guards: Sequence[Guard], n: int) -> None:
        self.guards = list(guards)
        self.n = n
        self._scalars = [(-g.direction, g.scalar) for g in self.guards]

    def _signed(self, X: np.ndarray) -> np.ndarray:
        return np.vstack([-g.direction * g.values(X) for g in self.guards])

    def __call__(self, t: np.ndarray, Y: np.ndarray) -> np.ndarray:
        X = Y[:, : 2 * self.n]
        first, *rest = self.guards
        out = -first.direction * first.values(X)
        for g in rest:
            np.minimum(out, -g.direction * g.values(X), out=out)
        return out

    def scalar(self, t: float, y: np.ndarray) -> float:
        return float(min(sign * g(y) for sign, g in self._scalars))

    def which(self, y: np.ndarray) -> Guard:
        """The guard that fired at ``y`` (the one nearest its surface on the far side)."""
        return self.guards[int(np.argmin(self._signed(y[None, : 2 * self.n])[:, 0]))]


@dataclass
class PhaseEnd:
    """Where a phase ended.

    Attributes:
        guard: the guard that fired, or None at the time limit.
        t: time (s); x: the state (2 nv,); phi: ``Phi`` (2 nv, 2 nv) when variational.
        t_samples, x_samples: dense samples (m,), (m, 2 nv) (empty unless asked for).
        last_step: the step size the integrator proposes next (s).
        integrals: the flow's integrals at the end, from the phase's start values, (k,).
    """

    guard: Guard | None
    t: float
    x: np.ndarray
    phi: np.ndarray | None
    t_samples: np.ndarray = field(default_factory=lambda: np.zeros(0))
    x_samples: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    last_step: float | None = None
    integrals: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def augmented(self) -> np.ndarray:
        """The integrator's ``y`` at the end (state, ``Phi``, integrals): a next phase's
        start."""
        parts = [self.x] + ([self.phi.ravel()] if self.phi is not None else [])
        return np.concatenate([*parts, self.integrals])


def initial_augmented(flow: StanceFlow, x0: np.ndarray) -> np.ndarray:
    """``y0 = (x0, vec I)`` for a variational flow, else ``x0``; the integrals at 0."""
    x0 = np.asarray(x0, dtype=float)
    parts = [x0] + ([np.eye(x0.size).ravel()] if flow.variational else [])
    return np.concatenate([*parts, np.zeros(flow.integrals)])


def _error_groups(flow: StanceFlow, tolerance: tuple[float, float]) -> ErrorGroups | None:
    """The integrator's error groups of a variational flow (the state and the integrals at
    ``tolerance``, ``Phi`` at :data:`PHI_TOLERANCE_FACTOR` times it); None otherwise."""
    if not flow.variational or PHI_TOLERANCE_FACTOR == 1.0:
        return None
    rtol, atol = tolerance
    k = PHI_TOLERANCE_FACTOR
    return ((flow.plain_components, rtol, atol), (flow.phi_components, k * rtol, k * atol))


def run_phase(
    flow: StanceFlow,
    y0: np.ndarray,
    t0: float,
    t_end: float,
    guards: Sequence[Guard],
    dense: bool = False,
    first_step: float | None = None,
    tolerance: tuple[float, float] = (RTOL, ATOL),
) -> PhaseEnd:
    """Integrate ``flow`` from ``(t0, y0)`` to the first guard or ``t_end`` (``tolerance``:
    the integrator's ``(rtol, atol)``; at most :data:`MAX_RHS_PER_PHASE` right-hand sides,
    else :class:`~swingleg_pin.errors.WorkBudgetError`)."""
    m = 2 * flow.n
    event = _FirstGuard(guards, flow.n)
    if dense:
        t_out = t0 + DENSE_SPACING_S * np.arange(math.floor((t_end - t0) / DENSE_SPACING_S) + 1)
    else:
        t_out = np.zeros(0)
    out = np.zeros((t_out.size, y0.size))
    end = integrate(flow, t0, y0, t_end, t_out, out, rtol=tolerance[0], atol=tolerance[1],
                    first_step=first_step, event=event, event_direction=-1.0,
                    event_spacing=GUARD_SPACING_S, method=DOP853_METHOD,
                    max_rhs=MAX_RHS_PER_PHASE,
                    error_groups=_error_groups(flow, tolerance))  # fmt: skip
    phi = end.y[m : flow.states].reshape(m, m).copy() if flow.variational else None
    ts, xs = np.zeros(0), np.zeros((0, m))
    if dense:
        ts = np.append(t_out[: end.filled], end.t)
        xs = np.vstack([out[: end.filled, :m], end.y[None, :m]])
    guard = event.which(end.y) if end.event else None
    return PhaseEnd(guard, end.t, end.y[:m].copy(), phi, ts, xs, end.last_step,
                    end.y[flow.states :].copy())  # fmt: skip


#: A start this close to the heel-strike surface (rad, or m for a foot's height) is on it.
ON_SURFACE = 1e-12


def starts_scuffing(heel: Guard, x: np.ndarray, rate: float) -> bool:
    """Whether a stance phase from ``x`` starts with the swing foot through the slope: on
    the surface (just after heel strike), if it moves through at once; off it, if it is
    already on the far side."""
    g = heel.at(x)
    if abs(g) <= ON_SURFACE:
        return rate * heel.direction > 0.0
    return g * heel.direction > 0.0


def _rate_of(guard: Guard, flow: StanceFlow, x: np.ndarray, t: float) -> float:
    """``dg/dt = g_x f`` at ``(t, x)``."""
    assert guard.gradient is not None, f"guard {guard.name!r} needs its gradient"
    return float(guard.gradient(x) @ flow.f(x, t))


@dataclass
class StanceEnd:
    """The end of a stance phase: the final :class:`PhaseEnd` and the samples of all its
    sub-phases."""

    end: PhaseEnd
    t_samples: np.ndarray
    x_samples: np.ndarray


def run_to_heel_strike(
    flow: StanceFlow,
    y0: np.ndarray,
    t0: float,
    t_end: float,
    heel: Guard,
    armed: Callable[[np.ndarray], bool],
    others: Sequence[Guard],
    dense: bool = False,
    tolerance: tuple[float, float] = (RTOL, ATOL),
) -> StanceEnd:
    """A stance phase to its heel strike (``heel`` firing where ``armed(x)``) or another
    guard: a crossing of ``heel`` where it is not armed is a scuff, and the phase goes on
    until the foot is back out (module docstring). The phase starts as a scuff if the foot
    starts through the slope (:func:`starts_scuffing`)."""
    m = 2 * flow.n
    out_of_ground = heel.reversed("scuff_end")
    y = np.array(y0, dtype=float)
    t = t0
    scuffing = starts_scuffing(heel, y[:m], _rate_of(heel, flow, y[:m], t))
    ts: list[np.ndarray] = []
    xs: list[np.ndarray] = []
    step = None
    for _ in range(MAX_SWITCHES):
        current = out_of_ground if scuffing else heel
        end = run_phase(flow, y, t, t_end, [current, *others], dense, step, tolerance)
        ts.append(end.t_samples)
        xs.append(end.x_samples)
        y = end.augmented()
        t, step = end.t, end.last_step
        if end.guard is current and (scuffing or not armed(end.x)):
            scuffing = not scuffing
            continue
        return StanceEnd(end, np.concatenate(ts), np.vstack(xs))
    end = PhaseEnd(None, t, y[:m].copy(), None,  # no heel strike after so many scuffs
                   integrals=y[flow.states :].copy())  # fmt: skip
    return StanceEnd(end, np.concatenate(ts), np.vstack(xs))


def event_time_gradient(f: np.ndarray, h_x: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """``dt_e/dx0 = -h_x Phi / (h_x f)``: how the time of the event on the surface with
    gradient ``h_x`` (hit with the flow ``f``) moves with the phase's start, (2 nv,)."""
    return -(h_x @ phi) / (h_x @ f)


def saltation_matrix(f: np.ndarray, h_x: np.ndarray) -> np.ndarray:
    """``I - f h_x / (h_x f)``: the saltation matrix of the surface with gradient ``h_x``
    hit with the flow ``f`` (the reset applied after it)."""
    return np.eye(f.size) - np.outer(f, h_x) / (h_x @ f)
