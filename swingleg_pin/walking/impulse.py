"""A plastic impulse on a Pinocchio model and its exact Jacobian.

The impulse stops the constrained velocities: with ``J(q)`` (m, nv) the constraint rows
(frame-origin velocities in world axes, or joint rates),

    M(q) (v+ - v) = J(q)^T lambda,        J(q) v+ = 0,

solved as that KKT system, by LU with partial pivoting, from Pinocchio's ``M`` (CRBA) and
``J`` (frame Jacobians). Not by :func:`pinocchio.impulseDynamics`: it goes through the
Delassus matrix ``J M^-1 J^T``, which loses digits as ``cond(M)`` grows (a walker with
feet of 1e-10 times the hip's mass: 5e-8 m/s off, against 1e-16 for the KKT solve, both
checked against a 50-digit solve; docs/walking.md). Its Jacobian is the KKT system
differentiated by hand (docs/walking.md, "The impact map's Jacobian"): for each
coordinate ``q_k``,

    [ M  -J^T ] [ dv+/dq_k    ]   [ -(dM/dq_k) (v+ - v) + (dJ/dq_k)^T lambda ]
    [ J    0  ] [ dlambda/dq_k ] = [ -(dJ/dq_k) v+                            ],

and ``dv+/dv = I - M^-1 J^T (J M^-1 J^T)^-1 J``. The pieces come from Pinocchio's
analytic derivatives: ``d(M(q) w)/dq`` is RNEA's configuration derivative at zero
velocity and gravity with acceleration ``w``; ``d(J(q) v+)/dq`` is
``v+^T`` times the Hessian of the frame origin's position, and ``(dJ/dq_k)^T lambda``
``lambda`` times it; the Hessian comes from classical accelerations at zero joint
acceleration (``v^T (d^2 p/dq^2) v``, polarized). No finite differences: the walkers'
step maps must stay exact where the mass matrix is badly conditioned (light feet:
cond(M) ~ 1/beta).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from swingleg_pin.pools import ModelPools

_WORLD = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class ImpulseConstraint:
    """What an impulse stops: ``frames`` ``(frame id, rows of its world-axis linear
    velocity: 0 = x, 1 = y, 2 = z)``, and ``joints``: velocity indices held at rest."""

    frames: tuple[tuple[int, tuple[int, ...]], ...] = ()
    joints: tuple[int, ...] = ()

    @property
    def size(self) -> int:
        """Number of constraint rows (m)."""
        return sum(len(rows) for _, rows in self.frames) + len(self.joints)


@dataclass(frozen=True)
class PlasticImpulse:
    """The outcome of a plastic impulse.

    Attributes:
        v_plus: velocity after the impulse, (nv,).
        impulse: ``lambda``, the impulse along the constraint rows (N s or N m s), (m,).
        kinetic_energy_lost: J (>= 0).
        dv_dq, dv_dv: ``dv+/dq`` and ``dv+/dv`` (nv, nv), or None when not asked for.
    """

    v_plus: np.ndarray
    impulse: np.ndarray
    kinetic_energy_lost: float
    dv_dq: np.ndarray | None = None
    dv_dv: np.ndarray | None = None


@dataclass(frozen=True)
class AppliedImpulse:
    """A given impulse's outcome (:meth:`ImpulseModel.applied`).

    Attributes:
        v_after: velocity after it, (nv,).
        work: the kinetic energy it added (J; the impulse's work).
        dv_dq: ``dv'/dq`` (nv, nv), or None when not asked for (``dv'/dv = I``).
    """

    v_after: np.ndarray
    work: float
    dv_dq: np.ndarray | None = None


class ImpulseModel:
    """A model's plastic impulses (model and data kept apart, as Crocoddyl does: the
    zero-gravity copy that the Jacobian needs is built once here)."""

    def __init__(self, model: pin.Model, constraint: ImpulseConstraint) -> None:
        self.model = model
        self.data = model.createData()
        self.constraint = constraint
        self._inertial = pin.Model(model)
        self._inertial.gravity = pin.Motion.Zero()
        self._inertial_data = self._inertial.createData()
        self._zero = np.zeros(model.nv)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """``J(q)`` (m, nv); leaves the frames' placements of ``q`` in ``data``."""
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        rows = [pin.getFrameJacobian(model, data, f, _WORLD)[list(r)] for f, r in
                self.constraint.frames]  # fmt: skip
        for j in self.constraint.joints:
            row = np.zeros((1, model.nv))
            row[0, j] = 1.0
            rows.append(row)
        return np.vstack(rows)

    def _position_hessians(self, q: np.ndarray) -> list[np.ndarray]:
        """``d^2 p_r/dq dq`` (len(rows), nv, nv) of each constrained frame's origin ``p``.

        From classical accelerations at zero joint acceleration, which are
        ``v^T (d^2 p/dq^2) v``: the diagonal at the unit velocities, the rest by polarization
        (Pinocchio's world-aligned velocity derivatives are not the derivatives of the
        origin's velocity, so they are not used)."""
        model, data = self.model, self.data
        n = model.nv
        unit = np.eye(n)
        frames = self.constraint.frames

        def accelerations(u: np.ndarray) -> list[np.ndarray]:
            pin.forwardKinematics(model, data, q, u, self._zero)
            return [
                pin.getFrameClassicalAcceleration(model, data, f, _WORLD).linear[list(rows)]
                for f, rows in frames
            ]

        diagonal = [accelerations(unit[i]) for i in range(n)]
        out = [np.zeros((len(rows), n, n)) for _, rows in frames]
        for i in range(n):
            for k, h in enumerate(out):
                h[:, i, i] = diagonal[i][k]
            for j in range(i + 1, n):
                both = accelerations(unit[i] + unit[j])
                for k, h in enumerate(out):
                    h[:, i, j] = h[:, j, i] = 0.5 * (both[k] - diagonal[i][k] - diagonal[j][k])
        return out

    def apply(self, q: np.ndarray, v: np.ndarray, derivatives: bool = False) -> PlasticImpulse:
        """The plastic impulse at ``(q, v)``; with ``derivatives`` its exact Jacobian."""
        model, data = self.model, self.data
        J = self.jacobian(q)
        M = np.array(pin.crba(model, data, q))
        M = np.triu(M) + np.triu(M, 1).T
        n, m = model.nv, J.shape[0]
        kkt = np.zeros((n + m, n + m))
        kkt[:n, :n], kkt[:n, n:], kkt[n:, :n] = M, -J.T, J
        if not derivatives:
            sol = np.linalg.solve(kkt, np.concatenate([M @ v, np.zeros(m)]))
            v_plus, lam = sol[:n].copy(), sol[n:].copy()
            return PlasticImpulse(v_plus, lam, self._lost(M, v, v_plus))
        # the value first: the derivatives' right-hand side depends on it
        sol = np.linalg.solve(kkt, np.concatenate([M @ v, np.zeros(m)]))
        v_plus, lam = sol[:n].copy(), sol[n:].copy()
        w = v_plus - v
        dmw_dq = np.array(
            pin.computeRNEADerivatives(self._inertial, self._inertial_data, q, self._zero, w)[0]
        )
        jt_lambda_dq = np.zeros((n, n))  # d(J^T lambda)/dq = sum_r lambda_r d^2 p_r/dq^2
        j_vplus_dq = np.zeros((m, n))  # d(J v+)/dq: row r is v+^T d^2 p_r/dq^2
        r0 = 0
        for hessian in self._position_hessians(q) if self.constraint.frames else []:
            rows = hessian.shape[0]
            jt_lambda_dq += np.tensordot(lam[r0 : r0 + rows], hessian, axes=1)
            j_vplus_dq[r0 : r0 + rows] = hessian @ v_plus
            r0 += rows
        rhs = np.zeros((n + m, 2 * n))
        rhs[:n, :n] = -dmw_dq + jt_lambda_dq
        rhs[n:, :n] = -j_vplus_dq
        rhs[:n, n:] = M
        d = np.linalg.solve(kkt, rhs)
        return PlasticImpulse(v_plus, lam, self._lost(M, v, v_plus), d[:n, :n].copy(),
                              d[:n, n:].copy())  # fmt: skip

    def applied(self, q: np.ndarray, v: np.ndarray, b: np.ndarray,
                db_dq: np.ndarray | None = None) -> AppliedImpulse:  # fmt: skip
        """A generalized impulse ``b(q)`` (nv,; N s or N m s) applied to the model at
        ``(q, v)``: ``v' = v + M(q)^-1 b``. With ``db_dq`` (nv, nv), also
        ``dv'/dq = M^-1 (db/dq - d(M w)/dq)`` at ``w = M^-1 b`` (RNEA's configuration
        derivative at zero velocity and gravity, as in :meth:`apply`); ``dv'/dv = I``."""
        M = np.array(pin.crba(self.model, self.data, q))
        M = np.triu(M) + np.triu(M, 1).T
        w = np.linalg.solve(M, b)
        v_after = v + w
        work = 0.5 * float(v_after @ M @ v_after - v @ M @ v)
        if db_dq is None:
            return AppliedImpulse(v_after, work)
        dmw_dq = np.array(
            pin.computeRNEADerivatives(self._inertial, self._inertial_data, q, self._zero, w)[0]
        )
        return AppliedImpulse(v_after, work, np.linalg.solve(M, db_dq - dmw_dq))

    @staticmethod
    def _lost(M: np.ndarray, v: np.ndarray, v_plus: np.ndarray) -> float:
        return 0.5 * float(v @ M @ v - v_plus @ M @ v_plus)


def mass_matrices(pool: ModelPools, Q: np.ndarray) -> np.ndarray:
    """``M(q)`` (m, nv, nv) of the rows of ``Q`` at once, from batched RNEA over ``pool``:
    ``M e_i = RNEA(q, 0, e_i) - RNEA(q, 0, 0)``."""
    m, n = Q.shape
    members = np.arange(m)
    zero = np.zeros_like(Q)
    gravity = pool.rnea(members, Q, zero, zero)
    M = np.empty((m, n, n))
    for i in range(n):
        unit = np.zeros_like(Q)
        unit[:, i] = 1.0
        M[:, :, i] = pool.rnea(members, Q, zero, unit) - gravity
    return M


def plastic_velocities(M: np.ndarray, J: np.ndarray, V: np.ndarray) -> np.ndarray:
    """``v+`` (m, nv) of many plastic impulses at once: the KKT system of the module
    docstring for each row (``M`` (m, nv, nv), ``J`` (m, k, nv), ``V`` (m, nv))."""
    m, n = V.shape
    k = J.shape[1]
    kkt = np.zeros((m, n + k, n + k))
    kkt[:, :n, :n], kkt[:, :n, n:], kkt[:, n:, :n] = M, -np.swapaxes(J, 1, 2), J
    rhs = np.zeros((m, n + k, 1))
    rhs[:, :n, 0] = np.einsum("mij,mj->mi", M, V)
    return np.linalg.solve(kkt, rhs)[:, :n, 0]
