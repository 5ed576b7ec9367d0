"""Leader-follower consensus control of a leg's joints (seed 001, sections 2-3).

Each coordinate of the leg is an agent with position ``x_i`` and velocity
``v_i`` in *agent coordinates* ``x = T q + c`` (seed 001: absolute link
angles, :meth:`AgentMap.absolute`; or joint coordinates, :meth:`AgentMap.joint`).
A virtual leader and a graph give the grounded Laplacian ``F`` (scaled by
``beta``); the target closed loop is seed 001's eq. (18):

    d/dt [x; v] = H [x; v] + Q [delta; gamma],
    H = [[0, I], [-F, -alpha F]],   Q = [[0, 0], [F, alpha F]].

Linearizing the leg (Pinocchio's ABA derivatives plus the force layers'
Jacobians, :meth:`Leg.forward_dynamics_derivatives`) at ``(q0, v0, tau0)``
gives, in agent coordinates, ``A = [[0, I], [A_q, A_v]]`` and ``B = [[0], [B_v]]``
with ``A_q = T (da/dq) T^-1``, ``A_v = T (da/dv) T^-1``, ``B_v = T M^-1``. The
gains solve ``A - B K = H`` and ``B W = Q`` (eqs. 33-34 for any number of joints):

    K = B_v^-1 [A_q + F, A_v + alpha F],   W = B_v^-1 [F, alpha F].

Deviation variables and operating torque (the paper leaves them implicit;
this is our definition): a *default point* ``(q_ref, 0)`` with torque
``tau_ref`` that holds it in equilibrium (``tau_ref = G(q_ref) - tau_layers``;
0 for the upright inverted pendulum, seed 001's ``T1 = Tbar2 = 0``). Then
``dy = y - y_ref``, ``d eta = eta - y_ref`` and ``tau = tau_ref - K dy + W d eta``.

Modes on the nonlinear leg:

``relinearize`` (section 3.2)
    K and W are recomputed at the current state every control step (with
    the operating torque ``tau_ref``), the deviations stay measured from the
    default point. This is section 3.1's controller with scheduled gains; the
    affine term of the linearization at the current state is dropped, so the
    closed loop matches eq. (18) only up to second- and higher-order terms in
    the distance from the default point.
``exact``
    Linearize at the current state and keep the affine term: ``dy = 0`` and
    ``tau = h(q, v) - tau_layers + W (eta - y)``, where ``h`` is the torque
    that gives zero acceleration. The nonlinear closed loop then *is* eq.
    (18); this coincides with feedback linearization into ``H``.

``linear`` (section 3.1) is not a controller on the nonlinear leg but the
linear model at the default point; see :func:`linear_response`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import pinocchio as pin
from scipy.linalg import expm

from swingleg_pin.errors import InvalidParameterError
from swingleg_pin.leg import Leg
from swingleg_pin.validation import positive

Mode = Literal["linear", "relinearize", "exact"]
Target = Callable[[float], tuple[np.ndarray, np.ndarray]]


class UnderactuatedError(InvalidParameterError):
    """The input cannot move every agent independently (``B_v`` not invertible)."""


@dataclass(frozen=True)
class AgentMap:
    """Agent coordinates ``x = T q + c`` (positions), ``T v`` (velocities).

    Attributes:
        T: constant invertible matrix, (n, n).
        c: offset, (n,).
        names: agent names.
    """

    T: np.ndarray
    c: np.ndarray
    names: tuple[str, ...]

    @classmethod
    def absolute(cls, leg: Leg) -> AgentMap:
        """Seed coordinates: absolute link angles (prismatic coordinates unchanged)."""
        m = leg.absolute_map
        names = tuple(
            f"theta_{n}" if i in leg.joints.revolute else n for i, n in enumerate(leg.joints.names)
        )
        return cls(m.matrix.copy(), m.offset.copy(), names)

    @classmethod
    def joint(cls, leg: Leg) -> AgentMap:
        """The joint coordinates themselves."""
        return cls(np.eye(leg.nv), np.zeros(leg.nv), leg.joints.names)

    def positions(self, q: np.ndarray) -> np.ndarray:
        """Agent positions of ``q``."""
        return self.T @ q + self.c

    def configuration(self, x: np.ndarray) -> np.ndarray:
        """``q`` of agent positions ``x``."""
        return np.linalg.solve(self.T, x - self.c)


def consensus_matrices(F: np.ndarray, alpha: float) -> tuple[np.ndarray, np.ndarray]:
    """``(H, Q)`` of eq. (18), each (2n, 2n)."""
    positive(alpha, "alpha")
    n = F.shape[0]
    Z, In = np.zeros((n, n)), np.eye(n)
    H = np.block([[Z, In], [-F, -alpha * F]])
    Q = np.block([[Z, Z], [F, alpha * F]])
    return H, Q


def solve_gains(
    A: np.ndarray, B: np.ndarray, F: np.ndarray, alpha: float, names: tuple[str, ...] = ()
) -> tuple[np.ndarray, np.ndarray]:
    """``(K, W)`` with ``A - B K = H`` and ``B W = Q`` (seed 001 eqs. 33-34, any n).

    ``A`` (2n, 2n) must be ``[[0, I], [A_q, A_v]]`` and ``B`` (2n, m) ``[[0], [B_v]]``;
    ``B_v`` must be square and invertible, else :class:`UnderactuatedError`.
    """
    n = F.shape[0]
    Bv = B[n:]
    if Bv.shape[1] < n:
        raise UnderactuatedError(
            f"{Bv.shape[1]} inputs cannot place {n} agents ({', '.join(names) or n}): "
            "the leg is underactuated for this consensus design"
        )
    if Bv.shape[1] > n:
        raise UnderactuatedError(f"{Bv.shape[1]} inputs for {n} agents: B_v is not square")
    cond = np.linalg.cond(Bv)
    if not np.isfinite(cond) or cond > 1e12:
        raise UnderactuatedError(
            f"B_v is singular (condition number {cond:.3g}): some agent cannot be actuated"
        )
    rhs = np.hstack((A[n:, :n] + F, A[n:, n:] + alpha * F, F, alpha * F))
    sol = np.linalg.solve(Bv, rhs)
    return sol[:, : 2 * n], sol[:, 2 * n :]


@dataclass
class Linearization:
    """The leg linearized in agent coordinates at one point.

    Attributes:
        A: (2n, 2n) state matrix; B: (2n, n) input matrix (joint torques);
        M: joint-space inertia at the point, (n, n).
    """

    A: np.ndarray
    B: np.ndarray
    M: np.ndarray


def linearize(
    leg: Leg, q: np.ndarray, v: np.ndarray, tau: np.ndarray, agents: AgentMap
) -> Linearization:
    """``A``, ``B`` of the leg (force layers included) in agent coordinates."""
    d = leg.forward_dynamics_derivatives(q, v, tau)
    T = agents.T
    Ti = np.linalg.inv(T)
    n = leg.nv
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = T @ d.da_dq @ Ti
    A[n:, n:] = T @ d.da_dv @ Ti
    B = np.zeros((2 * n, n))
    B[n:] = T @ d.da_dtau
    return Linearization(A, B, np.linalg.inv(d.da_dtau))


@dataclass
class ConsensusController:
    """Leader-follower consensus torque for a leg (see the module docstring).

    Attributes:
        leg: the controller's model of the leg.
        F: grounded Laplacian times beta, (n, n).
        alpha: velocity coupling (> 0).
        target: ``t -> (delta, gamma)``, agent-coordinate formation and its rate.
        mode: ``"relinearize"`` or ``"exact"``.
        agents: agent coordinates (default: absolute angles).
        q_ref: default point (default: the leg's neutral configuration).
        torque_limit: symmetric limits (N m), or None; saturations are counted.
    """

    leg: Leg
    F: np.ndarray
    alpha: float
    target: Target
    mode: Mode = "relinearize"
    agents: AgentMap | None = None
    q_ref: np.ndarray | None = None
    torque_limit: np.ndarray | None = None
    saturations: int = field(default=0, init=False)
    gain_updates: int = field(default=0, init=False)

    def __post_init__(self) -> None:
        if self.mode not in ("relinearize", "exact"):
            raise InvalidParameterError(
                f"controller mode must be 'relinearize' or 'exact' (use linear_response for "
                f"'linear'), got {self.mode!r}"
            )
        positive(self.alpha, "alpha")
        n = self.leg.nv
        self.F = np.asarray(self.F, dtype=float)
        if self.F.shape != (n, n):
            raise InvalidParameterError(f"F has shape {self.F.shape}, the leg has {n} agents")
        self.agents = self.agents or AgentMap.absolute(self.leg)
        q_ref = np.zeros(n) if self.q_ref is None else np.asarray(self.q_ref, dtype=float)
        self.q_ref = q_ref
        self.tau_ref = self.leg.inverse_dynamics(q_ref, np.zeros(n), np.zeros(n))
        self._tau_applied = self.tau_ref.copy()  # operating torque of the next linearization
        self.y_ref = np.concatenate((self.agents.positions(q_ref), np.zeros(n)))
        T = self.agents.T
        self._Ti = np.linalg.inv(T)
        # constant parts of the gains: B_v^-1 = M T^-1, so W = M T^-1 [F, alpha F]
        self._TiF = self._Ti @ np.hstack((self.F, self.alpha * self.F))
        self._m, self._d = self.leg.model, self.leg.model.createData()
        self._identity = bool(np.array_equal(T, np.eye(n)))
        self._Ti2 = np.kron(np.eye(2), self._Ti)  # blockdiag(T^-1, T^-1)
        probe = pin.computeRNEADerivatives(self._m, self._d, q_ref + 0.1, np.ones(n), np.ones(n))[2]
        self._rnea_m_full = bool(np.array_equal(probe, probe.T))
        if self.torque_limit is not None:
            self.torque_limit = np.broadcast_to(
                np.asarray(self.torque_limit, dtype=float), (n,)
            ).copy()
        # refuse an underactuated or singular design up front
        lin = linearize(self.leg, q_ref, np.zeros(n), self.tau_ref, self.agents)
        solve_gains(lin.A, lin.B, self.F, self.alpha, self.agents.names)

    def gains(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(K, W)`` at ``(q, v, tau)``, each (n, 2n): the per-step gain computation.

        Uses ``M da/dq = -d RNEA/dq`` (at the acceleration ``a = FD(q, v, tau)``):
        ``K = [-(d RNEA/dq + d tau_layers/dq) T^-1 + M T^-1 F,
        -(d RNEA/dv + d tau_layers/dv) T^-1 + alpha M T^-1 F]``, ``W = M T^-1 [F, alpha F]``,
        one ABA, one RNEA-derivative call and the layers' Jacobians.
        """
        m, d = self._m, self._d
        layers = self.leg.layers
        if layers:
            total = tau.copy()
            for layer in layers:
                layer.add_torque(q, v, total)
        else:
            total = tau
        a = pin.aba(m, d, q, v, total)
        dq, dv, M = pin.computeRNEADerivatives(m, d, q, v, a)
        if not self._rnea_m_full:
            M = np.triu(M) + np.triu(M, 1).T
        W = M @ self._TiF
        both = np.concatenate((dq, dv), axis=1)  # a new array: Pinocchio's stay untouched
        if layers:
            n = q.shape[0]
            bq, bv = both[:, :n], both[:, n:]
            for layer in layers:
                layer.subtract_jacobians(q, v, bq, bv)
        K = W - (both if self._identity else both @ self._Ti2)
        self.gain_updates += 1
        return K, W

    def agent_state(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``y = [x; x_dot]`` in agent coordinates, (2n,)."""
        return np.concatenate((self.agents.positions(q), self.agents.T @ v))  # type: ignore[union-attr]

    def __call__(
        self, t: float, q: np.ndarray, v: np.ndarray, desired: object = None
    ) -> np.ndarray:
        """Joint torque at time ``t`` (s) and state ``(q, v)``, (n,)."""
        delta, gamma = self.target(t)
        eta = np.concatenate((delta, gamma))
        y = self.agent_state(q, v)
        if self.mode == "relinearize":
            K, W = self.gains(q, v, self._tau_applied)
            tau = self.tau_ref - K @ (y - self.y_ref) + W @ (eta - self.y_ref)
        else:
            K, W = self.gains(q, v, self.tau_ref)  # K unused: dy = 0 at the current state
            h = pin.rnea(self._m, self._d, q, v, np.zeros_like(v))
            tau = h - self.leg.layer_torque(q, v) + W @ (eta - y)
        lim = self.torque_limit
        if lim is not None and np.any(np.abs(tau) > lim):
            self.saturations += 1
            tau = np.clip(tau, -lim, lim)
        self._tau_applied = tau
        return tau


@dataclass
class LinearResponse:
    """Seed 001 section 3.1: the linear closed loop at the default point.

    Attributes:
        t: times (s), (m,); y: agent states ``[x; v]``, (m, 2n); tau: joint torques, (m, n);
        H: closed-loop matrix ``A - B K``; K, W: gains; A, B: linearization.
    """

    t: np.ndarray
    y: np.ndarray
    tau: np.ndarray
    H: np.ndarray
    K: np.ndarray
    W: np.ndarray
    A: np.ndarray
    B: np.ndarray


def linear_response(
    leg: Leg,
    F: np.ndarray,
    alpha: float,
    target: Target,
    y0: np.ndarray,
    duration: float,
    dt: float = 1e-3,
    agents: AgentMap | None = None,
    q_ref: np.ndarray | None = None,
) -> LinearResponse:
    """Simulate ``dy' = (A - B K) dy + B W d eta`` at the default point.

    The target is sampled every ``dt`` and held (exact zero-order-hold
    discretization with the matrix exponential), so the result is exact for
    piecewise-constant targets (the step) and O(dt) for smooth ones.
    """
    agents = agents or AgentMap.absolute(leg)
    n = leg.nv
    q_ref = np.zeros(n) if q_ref is None else np.asarray(q_ref, dtype=float)
    tau_ref = leg.inverse_dynamics(q_ref, np.zeros(n), np.zeros(n))
    lin = linearize(leg, q_ref, np.zeros(n), tau_ref, agents)
    K, W = solve_gains(lin.A, lin.B, F, alpha, agents.names)
    H = lin.A - lin.B @ K
    BW = lin.B @ W
    y_ref = np.concatenate((agents.positions(q_ref), np.zeros(n)))
    steps = int(round(duration / dt))
    # [dy; eta] augmented exponential gives the ZOH map in one matrix
    aug = np.zeros((4 * n, 4 * n))
    aug[: 2 * n, : 2 * n] = H
    aug[: 2 * n, 2 * n :] = BW
    E = expm(aug * dt)
    Phi, Gam = E[: 2 * n, : 2 * n], E[: 2 * n, 2 * n :]
    t = np.arange(steps + 1) * dt
    y = np.empty((steps + 1, 2 * n))
    tau = np.empty((steps + 1, n))
    dy = np.asarray(y0, dtype=float) - y_ref
    for k in range(steps + 1):
        delta, gamma = target(t[k])
        deta = np.concatenate((delta, gamma)) - y_ref
        y[k] = y_ref + dy
        tau[k] = tau_ref - K @ dy + W @ deta
        dy = Phi @ dy + Gam @ deta
    return LinearResponse(t, y, tau, H, K, W, lin.A, lin.B)
