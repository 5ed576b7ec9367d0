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

from swingleg_pin.errors import InvalidParameterError, UnderactuatedError
from swingleg_pin.leg import Leg, WorkSpacePickling
from swingleg_pin.validation import positive

Mode = Literal["linear", "relinearize", "exact"]
_aba = pin.aba
_aba_derivatives = pin.computeABADerivatives
_crba = pin.crba
_rnea_derivatives = pin.computeRNEADerivatives


def _rnea_derivatives_left_by_aba(
    model: pin.Model, data: pin.Data, trials: int = 3
) -> tuple[np.ndarray, np.ndarray] | None:
    """Views of ``data.dtau_dq``, ``data.dtau_dv`` if ``computeABADerivatives`` fills them.

    Pinocchio computes the ABA derivatives through the RNEA derivatives at the
    acceleration it found, ``a = FD(q, v, tau)``, and (in the versions we
    tested) leaves them in ``data``. Not part of its documented API, so this
    is checked at random states against ``computeRNEADerivatives``; None if it
    does not hold. The views stay valid as long as ``data`` lives.
    """
    rng = np.random.default_rng(12345)
    check = model.createData()
    for _ in range(trials):
        q = pin.integrate(model, pin.neutral(model), rng.uniform(-0.5, 0.5, model.nv))
        v, tau = rng.standard_normal(model.nv), rng.standard_normal(model.nv)
        pin.computeABADerivatives(model, data, q, v, tau)
        ref_q, ref_v, _ = pin.computeRNEADerivatives(model, check, q, v, data.ddq.copy())
        for got, ref in ((data.dtau_dq, ref_q), (data.dtau_dv, ref_v)):
            if not np.allclose(got, ref, rtol=1e-9, atol=1e-9 * (1.0 + np.abs(ref).max())):
                return None
    return data.dtau_dq, data.dtau_dv


Target = Callable[[float], tuple[np.ndarray, np.ndarray]]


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
class ConsensusController(WorkSpacePickling):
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
    torque_limit: float | np.ndarray | None = None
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
        Ti = np.linalg.inv(T)
        self._m, self._d = self.leg.model, self.leg.model.createData()
        # [K | W] = [M | dRNEA/dq - J_q | dRNEA/dv - J_v] @ G (see gain_matrix)
        TiF = Ti @ self.F
        Z = np.zeros((n, n))
        self._G = np.block(
            [
                [TiF, self.alpha * TiF, TiF, self.alpha * TiF],
                [-Ti, Z, Z, Z],
                [Z, -Ti, Z, Z],
            ]
        )
        self._W_of_M = np.hstack((TiF, self.alpha * TiF))  # W = M T^-1 [F, alpha F]
        probe = pin.computeRNEADerivatives(self._m, self._d, q_ref + 0.1, np.ones(n), np.ones(n))[2]
        crba = pin.crba(self._m, self._d, q_ref + 0.1)
        self._m_full = bool(np.array_equal(probe, probe.T) and np.array_equal(crba, crba.T))
        self._bind_work_space()
        if self.torque_limit is not None:
            self.torque_limit = np.broadcast_to(
                np.asarray(self.torque_limit, dtype=float), (n,)
            ).copy()
        # refuse an underactuated or singular design up front
        lin = linearize(self.leg, q_ref, np.zeros(n), self.tau_ref, self.agents)
        solve_gains(lin.A, lin.B, self.F, self.alpha, self.agents.names)

    def _bind_work_space(self) -> None:
        """The per-step work space, bundled (one attribute lookup on the hot path).

        ``X = [M | dRNEA/dq | dRNEA/dv]`` with its blocks and a flat memoryview
        (scalar writes through it cost half of numpy's item assignment), and the
        views of Pinocchio's RNEA-derivative buffers if the probe accepted them.
        """
        n = self.leg.nv
        X = np.zeros((n, 3 * n))
        dtau_views = _rnea_derivatives_left_by_aba(self._m, self._d)
        self._work = (
            self._m,
            self._d,
            X,
            X[:, :n],
            X[:, n : 2 * n],
            X[:, 2 * n :],
            X.data.cast("B").cast("d"),
            n,
            self._G,
            dtau_views if self._m_full else None,
        )

    def gain_matrix(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """``[K | W]`` at ``(q, v, tau)``, (n, 4n): the per-step gain computation.

        With ``M da/dq = -d RNEA/dq + d tau_layers/dq`` (RNEA derivatives at the
        acceleration ``a = FD(q, v, tau)``, likewise for ``v``) and
        ``B_v^-1 = M T^-1``, the solution of ``A - B K = H``, ``B W = Q`` is::

            K = [(d tau_layers/dq - d RNEA/dq) T^-1 + M T^-1 F,
                 (d tau_layers/dv - d RNEA/dv) T^-1 + alpha M T^-1 F],
            W = [M T^-1 F, alpha M T^-1 F],

        that is ``[K | W] = [M | dRNEA/dq - J_q | dRNEA/dv - J_v] @ G`` with a
        constant ``G``: one ABA-derivative call (which leaves the RNEA
        derivatives in Pinocchio's data, see :func:`_rnea_derivatives_left_by_aba`;
        otherwise one ABA and one RNEA-derivative call), one CRBA, the layers'
        Jacobian entries and one matrix product.
        """
        m, d, X, X_M, X_q, X_v, X_flat, n, G, dtau_views = self._work
        layers = self.leg.layers
        if layers:
            total = tau.copy()
            if len(layers) == 1:
                entries = layers[0].add_torque_and_linearize(q, v, total)
            else:
                entries = ()
                for layer in layers:
                    entries += layer.add_torque_and_linearize(q, v, total)
        else:
            total, entries = tau, ()
        # X = [M | dRNEA/dq | dRNEA/dv], a work space of shape (n, 3n)
        if dtau_views is not None:
            # one ABA-derivative call leaves d RNEA/dq, d RNEA/dv at a = FD(q, v, tau)
            # in data (probed in __post_init__); CRBA gives M
            _aba_derivatives(m, d, q, v, total)
            X_q[...], X_v[...] = dtau_views
            X_M[...] = _crba(m, d, q)
        else:
            X_q[...], X_v[...], X_M[...] = _rnea_derivatives(m, d, q, v, _aba(m, d, q, v, total))
            if not self._m_full:
                X_M[...] = np.triu(X_M) + np.triu(X_M, 1).T
        # dRNEA/dq - J_q, dRNEA/dv - J_v, by scalar writes through a flat view of X
        for i, j, jq, jv in entries:
            k = 3 * n * i + n + j  # X[i, n + j]; X[i, 2n + j] is n further on
            X_flat[k] -= jq
            X_flat[k + n] -= jv
        return X.dot(G)  # (ndarray.dot is faster than @ at these sizes)

    def gains(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(K, W)`` at ``(q, v, tau)``, each (n, 2n) (see :meth:`gain_matrix`)."""
        KW = self.gain_matrix(q, v, tau)
        n = q.shape[0]
        return KW[:, : 2 * n], KW[:, 2 * n :]

    def agent_state(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``y = [x; x_dot]`` in agent coordinates, (2n,)."""
        agents = self.agents
        assert agents is not None  # set in __post_init__
        return np.concatenate((agents.positions(q), agents.T @ v))

    def __call__(
        self, t: float, q: np.ndarray, v: np.ndarray, desired: object = None
    ) -> np.ndarray:
        """Joint torque at time ``t`` (s) and state ``(q, v)``, (n,)."""
        delta, gamma = self.target(t)
        eta = np.concatenate((delta, gamma))
        y = self.agent_state(q, v)
        if self.mode == "relinearize":
            # tau = tau_ref - K dy + W d_eta = tau_ref + [K | W] [-dy; d_eta]
            KW = self.gain_matrix(q, v, self._tau_applied)
            self.gain_updates += 1
            tau = self.tau_ref + KW.dot(np.concatenate((self.y_ref - y, eta - self.y_ref)))
        else:
            # dy = 0 at the current state: no K, and W = M T^-1 [F, alpha F]
            W = self.leg.mass_matrix(q) @ self._W_of_M
            self.gain_updates += 1
            h = self.leg.nonlinear_effects(q, v)  # C v + G - tau_layers
            tau = h + W @ (eta - y)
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
