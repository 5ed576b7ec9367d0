"""Computed-torque (feedback-linearization) tracking, seed 000 section 3.

The control law, in joint coordinates, with the controller's own model of the
leg (which may differ from the plant):

    tau = M(q) (a_d - Kd (v - v_d) - Kp (q - q_d)) + C(q, v) v + G(q) - tau_layers(q, v)

evaluated as one RNEA call. ``tau_layers`` are the model's force layers; with
``compensate_impact=False`` the knee stop is left out of them, so the stop acts
on the plant as an unmodelled disturbance. When model and plant agree and the
stop is compensated, the tracking error obeys ``e'' + Kd e' + Kp e = 0``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin

from swingleg_pin.errors import InvalidParameterError
from swingleg_pin.forces import KneeStop, LayerStack
from swingleg_pin.leg import Leg
from swingleg_pin.pools import ModelPools
from swingleg_pin.reference.gait import Desired, JointReference
from swingleg_pin.validation import positive

#: Default closed-loop natural frequency (rad/s) and damping ratio of every coordinate.
DEFAULT_NATURAL_FREQUENCY = 30.0
DEFAULT_DAMPING_RATIO = 1.0


@dataclass(frozen=True)
class TrackingGains:
    """PD gains on the tracking error, per coordinate.

    Attributes:
        kp: stiffness gains, 1/s^2, shape (nv,).
        kd: damping gains, 1/s, shape (nv,).
    """

    kp: np.ndarray
    kd: np.ndarray

    def __post_init__(self) -> None:
        kp = np.atleast_1d(np.asarray(self.kp, dtype=float))
        kd = np.atleast_1d(np.asarray(self.kd, dtype=float))
        if kp.shape != kd.shape or kp.ndim != 1:
            raise InvalidParameterError(
                f"gains kp and kd must be vectors of one length, got {kp.shape} and {kd.shape}"
            )
        for name, g in (("kp", kp), ("kd", kd)):
            bad = np.flatnonzero(~np.isfinite(g) | (g < 0.0))
            if bad.size:
                raise InvalidParameterError(
                    f"gain {name}[{bad[0]}] must be finite and >= 0, got {g[bad[0]]}"
                )
        if np.any(kp + kd == 0.0):
            raise InvalidParameterError("each coordinate needs kp > 0 or kd > 0")
        object.__setattr__(self, "kp", kp)
        object.__setattr__(self, "kd", kd)

    @classmethod
    def from_frequency(
        cls,
        nv: int,
        natural_frequency: float | np.ndarray = DEFAULT_NATURAL_FREQUENCY,
        damping_ratio: float | np.ndarray = DEFAULT_DAMPING_RATIO,
    ) -> TrackingGains:
        """``kp = w^2``, ``kd = 2 zeta w``: error dynamics with natural frequency w (rad/s)."""
        w = np.broadcast_to(np.asarray(natural_frequency, dtype=float), (nv,)).copy()
        z = np.broadcast_to(np.asarray(damping_ratio, dtype=float), (nv,)).copy()
        for name, arr in (("natural frequency (rad/s)", w), ("damping ratio", z)):
            for x in arr:
                positive(x, name)
        return cls(w * w, 2.0 * z * w)


def perturbed_leg(leg: Leg, fraction: float) -> Leg:
    """A copy of ``leg`` with every mass and length off by ``fraction``.

    Masses scale by ``1 + fraction``, lengths (joint offsets, centres of mass)
    by ``1 + fraction``, rotational inertias by ``(1 + fraction)^3``. Force
    layers are kept as they are. For model-mismatch studies.
    """
    f = 1.0 + float(fraction)
    if not np.isfinite(f) or f <= 0.0:
        raise InvalidParameterError(f"model mismatch must be a fraction > -1, got {fraction!r}")
    model = pin.Model(leg.model)
    for j in range(1, model.njoints):
        inertia = model.inertias[j]
        model.inertias[j] = pin.Inertia(inertia.mass * f, inertia.lever * f, inertia.inertia * f**3)
        placement = model.jointPlacements[j]
        model.jointPlacements[j] = pin.SE3(placement.rotation, placement.translation * f)
    return replace(leg, model=model, layers=list(leg.layers), name=f"{leg.name} (x{f:g})")


@dataclass
class ComputedTorque:
    """Computed-torque tracking controller.

    Attributes:
        model: the controller's leg model (its dynamics and force layers).
        reference: desired trajectory.
        gains: PD gains on the tracking error.
        compensate_impact: include the knee stop in the compensation.
        torque_limit: symmetric actuator limits, (nv,) N m or N; ``None`` = none.
        saturations: number of evaluations in which some torque was clipped.
    """

    model: Leg
    reference: JointReference
    gains: TrackingGains
    compensate_impact: bool = True
    torque_limit: np.ndarray | None = None
    saturations: int = field(default=0, init=False)

    def __post_init__(self) -> None:
        nv = self.model.nv
        if self.gains.kp.shape != (nv,):
            raise InvalidParameterError(
                f"gains have {self.gains.kp.shape[0]} entries, the leg {self.model.name!r} "
                f"has {nv} coordinates"
            )
        if self.reference.nv != nv:
            raise InvalidParameterError(
                f"the reference has {self.reference.nv} coordinates, the leg "
                f"{self.model.name!r} has {nv}"
            )
        if self.torque_limit is not None:
            lim = np.broadcast_to(np.asarray(self.torque_limit, dtype=float), (nv,)).copy()
            for i, x in enumerate(lim):
                if not x > 0.0:
                    raise InvalidParameterError(
                        f"torque limit of {self.model.joints.names[i]!r} must be > 0, got {x}"
                    )
            self.torque_limit = lim
        self._layers = [
            layer
            for layer in self.model.layers
            if self.compensate_impact or not isinstance(layer, KneeStop)
        ]
        self._kp, self._kd = self.gains.kp, self.gains.kd
        self._m, self._d = self.model.model, self.model.model.createData()

    def cancels(self, layer: object) -> bool:
        """Whether this controller subtracts exactly ``layer``'s torque (same object).

        Then the plant's total force has no trace of the layer (unless torques
        saturate), which lets the simulator skip restarts at its switches.
        """
        return self.torque_limit is None and any(la is layer for la in self._layers)

    def unsaturated_torque(
        self,
        t: float,
        q: np.ndarray,
        v: np.ndarray,
        desired: Desired | None = None,
    ) -> np.ndarray:
        """The control law's torque before any limit, (nv,).

        ``desired`` is ``reference.evaluate(t)`` when the caller already has it.
        """
        qd, vd, ad = self.reference.evaluate(t) if desired is None else desired
        tau = pin.rnea(self._m, self._d, q, v, ad - self._kd * (v - vd) - self._kp * (q - qd))
        if self._layers:
            layer_tau = np.zeros(tau.shape[0])
            for layer in self._layers:
                layer.add_torque(q, v, layer_tau)
            tau -= layer_tau
        return tau

    def __call__(
        self,
        t: float,
        q: np.ndarray,
        v: np.ndarray,
        desired: Desired | None = None,
    ) -> np.ndarray:
        """Motor torque at time ``t`` (s) and state ``(q, v)``, limits applied, (nv,)."""
        tau = self.unsaturated_torque(t, q, v, desired)
        lim = self.torque_limit
        if lim is not None and np.any(np.abs(tau) > lim):
            self.saturations += 1
            np.clip(tau, -lim, lim, out=tau)
        return tau


class ComputedTorqueBatch:
    """Many members' computed-torque controllers evaluated together.

    Each member keeps its own model (one ``ModelPool`` per distinct model: one
    ``rneaInParallel`` call per group), gains, compensation and torque limit;
    the law is :meth:`ComputedTorque.__call__`'s, row by row.

    Args:
        controllers: ``controllers[j]`` is member ``j``'s controller.
        threads: OpenMP threads of the batched RNEA.
    """

    def __init__(self, controllers: Sequence[ComputedTorque], threads: int = 1) -> None:
        self.controllers = list(controllers)
        self.pools = ModelPools([c._m for c in controllers], threads)
        self.kp = np.array([c._kp for c in controllers])
        self.kd = np.array([c._kd for c in controllers])
        nv = self.kp.shape[1]
        self.limit = np.array(
            [np.full(nv, np.inf) if c.torque_limit is None else c.torque_limit for c in controllers]
        )
        self.limited = bool(np.isfinite(self.limit).any())
        self.layers = LayerStack([c._layers for c in controllers])
        #: evaluations in which some torque was clipped, per member
        self.saturations = np.zeros(len(self.controllers), dtype=np.int64)
        self._gathered: tuple[np.ndarray, ...] | None = None

    def torque(
        self,
        members: np.ndarray,
        q: np.ndarray,
        v: np.ndarray,
        desired: Desired,
        count: bool = True,
    ) -> np.ndarray:
        """Motor torques of the rows (members ``members``), limits applied, (m, nv).

        ``desired`` is ``(q_d, v_d, a_d)`` of the rows; ``count`` adds clipped
        evaluations to :attr:`saturations`.
        """
        qd, vd, ad = desired
        cached = self._gathered
        if cached is None or cached[0] is not members:  # kept over a step's stages
            cached = self._gathered = (members, self.kp[members], self.kd[members])
        _, kp, kd = cached
        a = ad - kd * (v - vd) - kp * (q - qd)
        tau = self.pools.rnea(members, q, v, a)
        if self.layers:
            layer_tau = np.zeros_like(tau)
            self.layers.add_torque(members, q, v, layer_tau)
            tau = tau - layer_tau
        if self.limited:
            lim = self.limit[members]
            over = np.any(np.abs(tau) > lim, axis=1)
            if over.any():
                if count:
                    np.add.at(self.saturations, members[over], 1)
                tau = np.clip(tau, -lim, lim)
        return tau
