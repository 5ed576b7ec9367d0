"""Joint-space force layers added on top of Pinocchio's rigid-body dynamics.

A layer applies a generalized force ``tau_layer(q, v)`` (N m for revolute
coordinates, N for prismatic ones) *to* the leg, so the equations of motion are

    M(q) a + C(q, v) v + G(q) = tau + tau_layer(q, v).

Seed 000 writes its stop term on the left-hand side as ``tau_f``; hence
``tau_f = -tau_layer``.

Each layer also gives its Jacobians ``d tau_layer / dq`` and ``d tau_layer / dv``
so that the linearization of rigid body + layers is exact.
"""

from __future__ import annotations

import math
import warnings
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from scipy import integrate

from swingleg_pin.errors import InvalidParameterError
from swingleg_pin.validation import finite, non_negative, positive

Switch = Literal["smooth", "exact"]

#: Non-zero Jacobian entries of a layer, each ``(i, j, d tau_i/d q_j, d tau_i/d v_j)``.
JacobianEntries = tuple[tuple[int, int, float, float], ...]


def logistic_array(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Logistic ``s = 1 / (1 + exp(-z))`` and ``s (1 - s)``, elementwise.

    Only ``exp`` of non-positive numbers is taken, so any finite ``z`` (e.g.
    ``2 r x`` with ``r = 1e9``) is safe and emits no warning.
    """
    z = np.asarray(z, dtype=float)
    e = np.exp(-np.abs(z))
    d = 1.0 + e
    s = np.where(z >= 0.0, 1.0 / d, e / d)
    return s, e / (d * d)


def _set_constants(layer: object, **values: object) -> None:
    """Store a frozen layer's precomputed hot-path constants."""
    for name, value in values.items():
        object.__setattr__(layer, name, value)


class ForceLayer(ABC):
    """Interface of a joint-space force layer (see the module docstring)."""

    #: Short name used in results and plots.
    name: str = "layer"

    @abstractmethod
    def add_torque(self, q: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
        """Add the layer's generalized force at ``(q, v)`` to ``out`` in place."""

    @abstractmethod
    def jacobians(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(d tau/dq, d tau/dv)``, each of shape (nv, nv)."""

    def torque(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The layer's generalized force at ``(q, v)``, shape (nv,)."""
        out = np.zeros(v.shape[0])
        self.add_torque(q, v, out)
        return out

    def add_torque_and_linearize(
        self, q: np.ndarray, v: np.ndarray, out: np.ndarray
    ) -> JacobianEntries:
        """Add the torque to ``out`` and return the Jacobians' non-zero entries.

        Each entry is ``(i, j, d tau_i/d q_j, d tau_i/d v_j)``; entries not
        listed are zero. One pass for the hot paths (forward-dynamics
        derivatives, consensus gains). The default goes through the dense
        :meth:`jacobians`; sparse layers override it.
        """
        self.add_torque(q, v, out)
        jq, jv = self.jacobians(q, v)
        rows, cols = np.nonzero((jq != 0.0) | (jv != 0.0))
        return tuple(
            (i, j, float(jq[i, j]), float(jv[i, j]))
            for i, j in zip(rows.tolist(), cols.tolist(), strict=True)
        )

    def potential_energy(self, q: np.ndarray) -> float:
        """Energy stored by the layer's conservative part (J); 0 if none."""
        return 0.0

    @classmethod
    def batch(cls, layers: Sequence[ForceLayer]) -> LayerBatch:
        """One evaluator for a layer of each of many runs (the batched simulator's).

        ``layers[j]`` belongs to member ``j``. This default calls each layer's
        :meth:`add_torque` in turn; layers with a vectorized law override it.
        """
        return LayerBatch(layers)


class LayerBatch:
    """Many members' layers of one type evaluated together (per-member fallback).

    Rows of the state arrays are members: ``members[r]`` is the index (into
    ``layers``) of the member whose state is row ``r``.
    """

    def __init__(self, layers: Sequence[ForceLayer]) -> None:
        self.layers = list(layers)

    def add_torque(
        self, members: np.ndarray, q: np.ndarray, v: np.ndarray, out: np.ndarray
    ) -> None:
        """Add each member's layer torque to its row of ``out`` (m, nv), in place."""
        layers = self.layers
        for r, j in enumerate(members.tolist()):
            layers[j].add_torque(q[r], v[r], out[r])


@dataclass(frozen=True)
class SelfImpactParameters:
    """Knee self-impact spring-damper (seed 000 eqs. 3-10, Table 1).

    Attributes:
        stiffness: ``k``, N m/rad (Table 1: 42; the table's unit "N/rad" is a typo).
        damping: ``c``, N m s/rad (Table 1: 2.4).
        sharpness: ``r`` of the smoothed Heaviside ``1 / (1 + exp(-2 r x))``,
            1/rad (Table 1 prints "10e5", meaning 1e6).
        force_sharpness: sharpness of the no-adhesion factor, applied to the
            linear stop torque ``k delta + c delta_dot`` (1/(N m)); ``None``
            uses ``sharpness`` as the paper does.
        switch: ``"smooth"`` (the paper's logistic switches) or ``"exact"``
            (true Heaviside steps, ``delta > 0`` and ``k delta + c delta_dot > 0``).
    """

    stiffness: float = 42.0
    damping: float = 2.4
    sharpness: float = 1.0e6
    force_sharpness: float | None = None
    switch: Switch = "smooth"

    def __post_init__(self) -> None:
        non_negative(self.stiffness, "knee stop stiffness k (N m/rad)")
        non_negative(self.damping, "knee stop damping c (N m s/rad)")
        positive(self.sharpness, "knee stop sharpness r (1/rad)")
        if self.force_sharpness is not None:
            positive(self.force_sharpness, "knee stop force sharpness (1/(N m))")
        if self.switch not in ("smooth", "exact"):
            raise InvalidParameterError(
                f"knee stop switch must be 'smooth' or 'exact', got {self.switch!r}"
            )

    @property
    def r_force(self) -> float:
        """Sharpness of the no-adhesion factor actually used."""
        return self.sharpness if self.force_sharpness is None else self.force_sharpness


#: seed 000's knee stop (Table 1: k, c, r): the defaults every setup quotes
DEFAULT_STOP = SelfImpactParameters()


def self_impact_torque(
    delta: np.ndarray | float,
    delta_dot: np.ndarray | float,
    params: SelfImpactParameters,
) -> np.ndarray:
    """Stop torque ``F`` resisting hyperextension, vectorized (N m).

    ``F = (k delta + c delta_dot) U(delta) U(k delta + c delta_dot)``, with
    ``delta`` the penetration past the stop (rad, > 0 = hyperextended) and
    ``U`` the smoothed (or exact) Heaviside step. The no-adhesion factor keeps
    the stop from pulling: exactly with the exact switch, and with the smooth
    one up to ``min_x x sigmoid(x) / (2 r_force) = -0.2785 / (2 r_force)``
    (-1.4e-7 N m at Table 1's r). This is seed 000's ``tau_fA2`` (eq. 10) with
    ``delta = theta2 - theta1``.
    """
    d = np.asarray(delta, dtype=float)
    dd = np.asarray(delta_dot, dtype=float)
    lin = params.stiffness * d + params.damping * dd
    if params.switch == "exact":
        return np.where((d > 0.0) & (lin > 0.0), lin, 0.0)
    u1, _ = logistic_array(2.0 * params.sharpness * d)
    u2, _ = logistic_array(2.0 * params.r_force * lin)
    return lin * u1 * u2


@dataclass(frozen=True)
class KneeStop(ForceLayer):
    """Knee self-impact constraint as a joint-space layer.

    Acts on one coordinate, the knee joint ``q[index]``. With ``direction`` = +1
    when increasing ``q[index]`` hyperextends the knee (our URDFs) and -1 when it
    flexes it (example-robot-data's human), the penetration is
    ``delta = direction (q[index] - stop_position)`` and the layer applies
    ``tau[index] = -direction F(delta, delta_dot)``.

    Attributes:
        index: velocity index of the knee coordinate.
        direction: +1 or -1 (see above).
        stop_position: knee joint coordinate at which the stop engages (rad).
        params: spring-damper and switch parameters.
    """

    index: int
    direction: float = 1.0
    stop_position: float = 0.0
    params: SelfImpactParameters = field(default_factory=SelfImpactParameters)
    name: str = "knee_stop"
    # hot-path constants, set in __post_init__ (not arguments, not compared)
    _k: float = field(init=False, repr=False, compare=False)
    _c: float = field(init=False, repr=False, compare=False)
    _r: float = field(init=False, repr=False, compare=False)
    _rf: float = field(init=False, repr=False, compare=False)
    _exact: bool = field(init=False, repr=False, compare=False)
    _cutoff: float = field(init=False, repr=False, compare=False)
    _hot: tuple[Any, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.direction not in (1.0, -1.0):
            raise InvalidParameterError(
                f"knee stop direction must be +1 or -1, got {self.direction!r}"
            )
        finite(self.stop_position, "knee stop position (rad)")
        p = self.params
        k, c, r, rf = p.stiffness, p.damping, p.sharpness, p.r_force
        exact = p.switch == "exact"
        # at or below this penetration the stop is off (exact switch: delta <= 0;
        # smooth: both switches are exactly 0 in double precision)
        cutoff = 0.0 if exact else -400.0 / r
        # above these, both switches are 1 (smooth: tanh(r delta) and tanh(r_f lin)
        # are exactly 1.0), and the Jacobian entry is (-k, -c) on the knee's diagonal
        saturated = 0.0 if exact else 20.0 / r
        saturated_force = 0.0 if exact else 20.0 / rf
        linear = ((self.index, self.index, -k, -c),)
        _set_constants(
            self,
            _k=k,
            _c=c,
            _r=r,
            _rf=rf,
            _exact=exact,
            _cutoff=cutoff,
            # add_torque_and_linearize's constants, bundled (one attribute lookup)
            _hot=(
                self.direction,
                self.index,
                self.stop_position,
                cutoff,
                k,
                c * self.direction,
                saturated,
                saturated_force,
                linear,
            ),
        )

    def penetration(self, q: np.ndarray, v: np.ndarray) -> tuple[Any, Any]:
        """``(delta, delta_dot)``: how far (rad) and how fast past the stop.

        ``q``, ``v`` may be one state (nv,) or a stack of states (..., nv); the
        results are then arrays (...).
        """
        s = self.direction
        return s * (q[..., self.index] - self.stop_position), s * v[..., self.index]

    # The switching law, written once: the stop pushes exactly while delta > 0 and
    # k delta + c delta_dot > 0 (no adhesion). Everything else (the simulator's events,
    # the per-sample outputs, the summaries) asks these methods.
    def switching_function(
        self, delta: np.ndarray | float, delta_dot: np.ndarray | float
    ) -> np.ndarray | float:
        """``g = min(k delta, k delta + c delta_dot)``: positive exactly while the stop pushes.

        Its zero crossings are the engagements (``delta = 0`` with the knee moving
        in) and the no-adhesion releases (``k delta + c delta_dot = 0``). For a pure
        damper (``k = 0``) it is ``delta`` itself (its release at ``delta_dot = 0`` is
        inside the smooth law). Scalars or arrays alike.

        Example:
            >>> from swingleg_pin import load_leg
            >>> stop = load_leg("fixed").stop  # k = 42 N m/rad, c = 2.4 N m s/rad
            >>> round(float(stop.switching_function(0.01, -0.5)), 6)  # past it, leaving fast
            -0.78
        """
        k, c = self.params.stiffness, self.params.damping
        if k == 0.0:
            return delta
        return np.minimum(k * delta, k * delta + c * delta_dot)

    def engaged_mask(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Per state of a stack (..., nv): whether the stop pushes, (...) booleans."""
        delta, delta_dot = self.penetration(np.asarray(q), np.asarray(v))
        p = self.params
        return np.asarray((delta > 0.0) & (p.stiffness * delta + p.damping * delta_dot > 0.0))

    def _evaluate(self, delta: float, delta_dot: float) -> tuple[float, float, float]:
        """``(F, dF/d delta, dF/d delta_dot)`` at one state (scalar fast path)."""
        k, c = self._k, self._c
        lin = k * delta + c * delta_dot
        if self._exact:
            if delta > 0.0 and lin > 0.0:
                return lin, k, c
            return 0.0, 0.0, 0.0
        if delta < self._cutoff:
            return 0.0, 0.0, 0.0
        # logistic(2 r x) = (1 + tanh(r x)) / 2 and its slope factor s (1 - s) =
        # (1 - tanh^2) / 4: tanh never overflows, whatever r.
        t1 = math.tanh(self._r * delta)
        t2 = math.tanh(self._rf * lin)
        u1 = 0.5 + 0.5 * t1
        u2 = 0.5 + 0.5 * t2
        u = u1 * u2
        g = lin * u1 * self._rf * 0.5 * (1.0 - t2 * t2)  # d(lin u1 u2)/d lin - u
        return (
            lin * u,
            k * u + lin * self._r * 0.5 * (1.0 - t1 * t1) * u2 + g * k,
            c * u + g * c,
        )

    def _force(self, delta: float, delta_dot: float) -> float:
        """``F`` alone (the forward-dynamics hot path)."""
        lin = self._k * delta + self._c * delta_dot
        if self._exact:
            return lin if delta > 0.0 and lin > 0.0 else 0.0
        if delta < self._cutoff:
            return 0.0
        return (
            lin * (0.5 + 0.5 * math.tanh(self._r * delta)) * (0.5 + 0.5 * math.tanh(self._rf * lin))
        )

    def engaged(self, q: np.ndarray, v: np.ndarray) -> bool:
        """True when the stop pushes (``delta > 0`` and ``k delta + c delta_dot > 0``)."""
        return bool(self.engaged_mask(q, v))

    def stop_torque(self, q: np.ndarray, v: np.ndarray) -> float:
        """``F >= 0`` (N m), the magnitude of the torque resisting hyperextension."""
        return self._force(*self.penetration(q, v))

    def add_torque(self, q: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
        s = self.direction
        i = self.index
        f = self._force(s * (q.item(i) - self.stop_position), s * v.item(i))
        if f != 0.0:
            out[i] = out.item(i) - s * f

    def jacobians(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        nv = v.shape[0]
        jq = np.zeros((nv, nv))
        jv = np.zeros((nv, nv))
        _, df_dd, df_ddd = self._evaluate(*self.penetration(q, v))
        # tau_i = -s F(s (q_i - q0), s v_i)  =>  d tau_i / d q_i = -s^2 dF/d delta
        jq[self.index, self.index] = -df_dd
        jv[self.index, self.index] = -df_ddd
        return jq, jv

    def add_torque_and_linearize(
        self, q: np.ndarray, v: np.ndarray, out: np.ndarray
    ) -> JacobianEntries:
        # A hot path (forward-dynamics derivatives, consensus gains): _evaluate
        # inlined. tau_i = -s F(s (q_i - q0), s v_i), so d tau_i/d q_i = -dF/d delta
        # and d tau_i/d v_i = -dF/d delta_dot: one diagonal entry, or none.
        s, i, q0, cutoff, k, c_signed, saturated, saturated_force, linear = self._hot
        delta = s * (q.item(i) - q0)
        if delta <= cutoff:  # clear of the stop: no torque, no Jacobian
            return ()
        lin = k * delta + c_signed * v.item(i)
        if delta > saturated and lin > saturated_force:
            # both switches are 1 (exactly so in double precision for the smooth one)
            out[i] = out.item(i) - s * lin
            return linear
        if self._exact:  # delta > 0 but k delta + c delta_dot <= 0: released
            return ()
        c = self._c
        t1 = math.tanh(self._r * delta)
        t2 = math.tanh(self._rf * lin)
        u1 = 0.5 + 0.5 * t1
        u2 = 0.5 + 0.5 * t2
        u = u1 * u2
        out[i] = out.item(i) - s * (lin * u1 * u2)  # as in _force, to the last bit
        g = lin * u1 * self._rf * 0.5 * (1.0 - t2 * t2)  # d(lin u1 u2)/d lin - u
        df_dd = k * u + lin * self._r * 0.5 * (1.0 - t1 * t1) * u2 + g * k
        return ((i, i, -df_dd, -(c * u + g * c)),)

    @classmethod
    def batch(cls, layers: Sequence[ForceLayer]) -> LayerBatch:
        """A vectorized evaluator of many members' stops (each with its own parameters)."""
        stops = [layer for layer in layers if isinstance(layer, KneeStop)]
        if len(stops) != len(layers):
            return LayerBatch(layers)
        return KneeStopBatch(stops)

    def dissipated_power(self, q: np.ndarray, v: np.ndarray) -> float:
        """Power the stop removes from the leg beyond its spring's storage (W), >= 0.

        ``(F(delta, delta_dot) - F(delta, 0)) delta_dot``: the damper's
        ``c delta_dot^2`` while engaged, plus, with the no-adhesion factor, the
        spring energy given up when the stop releases before ``delta`` is back
        to 0. With it, ``kinetic + gravity + potential_energy`` plus the time
        integral of this power is constant for a passive leg.
        """
        delta, delta_dot = self.penetration(q, v)
        return (self._evaluate(delta, delta_dot)[0] - self._evaluate(delta, 0.0)[0]) * delta_dot

    def potential_energy(self, q: np.ndarray) -> float:
        """Energy of the stop's spring with ``c = 0`` (J).

        ``V(delta) = integral_{-inf}^{delta} k x U(x) U(k x) dx``: exactly
        ``k delta^2 / 2`` past the stop for the exact switch; for the smooth one
        the integral is evaluated with its small correction, so that
        ``V' = F(delta, 0)`` holds to rounding.
        """
        p = self.params
        k = p.stiffness
        delta = self.direction * (q[self.index] - self.stop_position)
        exact = 0.5 * k * delta * delta if delta > 0.0 else 0.0
        if p.switch == "exact" or k == 0.0:
            return exact
        # F(x, 0) - k x H(x) vanishes outside |x| < w: integrate only there.
        w = 40.0 / (2.0 * min(p.sharpness, p.r_force * k))
        lo = -w
        hi = min(delta, w)
        if hi <= lo:
            return exact

        def corr(x: float) -> float:
            f = self._evaluate(x, 0.0)[0]
            return f - (k * x if x > 0.0 else 0.0)

        pts = [0.0] if lo < 0.0 < hi else None
        with warnings.catch_warnings():  # tolerances far below what energy checks need
            warnings.simplefilter("ignore", integrate.IntegrationWarning)
            value, _ = integrate.quad(
                corr, lo, hi, points=pts, epsabs=1e-15, epsrel=1e-10, limit=200
            )
        return exact + value


class KneeStopBatch(LayerBatch):
    """Many members' knee stops, vectorized: :meth:`KneeStop.add_torque` row by row.

    Each member keeps its own index, direction, stop position, k, c, r, r_force
    and switch; every operation is elementwise, so a member's torque does not
    depend on which other members share the call.
    """

    def __init__(self, layers: Sequence[KneeStop]) -> None:
        super().__init__(layers)
        self.index = np.array([la.index for la in layers], dtype=np.intp)
        self.direction = np.array([la.direction for la in layers], dtype=float)
        self.position = np.array([la.stop_position for la in layers], dtype=float)
        self.k = np.array([la._k for la in layers], dtype=float)
        self.c = np.array([la._c for la in layers], dtype=float)
        self.r = np.array([la._r for la in layers], dtype=float)
        self.rf = np.array([la._rf for la in layers], dtype=float)
        self.exact = np.array([la._exact for la in layers], dtype=bool)
        self.cutoff = np.array([la._cutoff for la in layers], dtype=float)
        self.any_exact = bool(self.exact.any())
        # one knee coordinate for every member (the usual case): a column, not a gather
        self.column = int(self.index[0]) if np.all(self.index == self.index[0]) else None
        # the per-member parameters as one table, a row each: a step gathers its
        # members' columns at once (each parameter then contiguous)
        self._table = np.vstack(
            (self.direction, self.position, self.k, self.c, self.r, self.rf, self.cutoff)
        )
        self._gathered: tuple[np.ndarray, ...] | None = None

    def parameters(self, members: np.ndarray) -> tuple[np.ndarray, ...]:
        """``(direction, position, k, c, r, rf, cutoff, index)`` of the rows.

        Those of the latest ``members`` array (the same object) are kept: the
        stages of one step gather them once.
        """
        cached = self._gathered
        if cached is None or cached[0] is not members:
            rows = np.take(self._table, members, axis=1)
            cached = (members, *rows, self.index[members])
            self._gathered = cached
        return cached[1:]

    def penetration(
        self, members: np.ndarray, q: np.ndarray, v: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(delta, delta_dot)`` of each row (rad, rad/s), (m,)."""
        s, position, *_, index = self.parameters(members)
        if self.column is not None:
            i = self.column
            return s * (q[:, i] - position), s * v[:, i]
        rows = np.arange(members.size)
        return s * (q[rows, index] - position), s * v[rows, index]

    def force(
        self,
        members: np.ndarray,
        q: np.ndarray,
        v: np.ndarray,
        penetration: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> np.ndarray:
        """``F >= 0`` of each row (N m), as :meth:`KneeStop.stop_torque` computes it.

        ``penetration`` is :meth:`penetration` of the same rows, if already known.
        """
        delta, delta_dot = penetration or self.penetration(members, q, v)
        _, _, k, c, r, rf, cutoff, _ = self.parameters(members)
        lin = k * delta + c * delta_dot
        f = np.zeros_like(lin)
        near = np.flatnonzero(delta >= cutoff)  # the law only where the stop can push
        if near.size:
            # tanh saturates without overflow; finite states give finite products (the
            # batched simulator runs with numpy's errors ignored, a run's outputs are finite)
            x, y = delta[near], lin[near]
            f[near] = y * (0.5 + 0.5 * np.tanh(r[near] * x)) * (0.5 + 0.5 * np.tanh(rf[near] * y))
        if self.any_exact:
            exact = self.exact[members]
            f = np.where(exact, np.where((delta > 0.0) & (lin > 0.0), lin, 0.0), f)
        return f

    def add_torque(
        self, members: np.ndarray, q: np.ndarray, v: np.ndarray, out: np.ndarray
    ) -> None:
        torque = self.parameters(members)[0] * self.force(members, q, v)
        if self.column is not None:
            out[:, self.column] -= torque
        else:
            out[np.arange(members.size), self.index[members]] -= torque


@dataclass(frozen=True)
class LimitStop(KneeStop):
    """A joint-limit stop: :class:`KneeStop`'s law at one end of a joint's range.

    ``direction`` = +1 at the upper limit (``delta = q - upper``), -1 at the lower
    (``delta = lower - q``); the torque pushes back into the range. It is a
    separate type so that :attr:`~swingleg_pin.leg.Leg.stop` (the knee stop) never
    names a limit stop. The simulator locates a limit stop's engagements and
    releases as events, as the knee stop's (``SimulationResult.stop_contacts``). Named
    ``"<joint>:lower"`` or ``"<joint>:upper"`` by :func:`~swingleg_pin.load_leg`.
    """

    name: str = "limit_stop"


@dataclass(frozen=True)
class ViscousDamping(ForceLayer):
    """Linear viscous joint damping ``tau_i = -b_i v_i``.

    Attributes:
        indices: velocity indices the damping acts on.
        coefficients: ``b_i`` (N m s/rad or N s/m), same length, each >= 0.
    """

    indices: tuple[int, ...]
    coefficients: tuple[float, ...]
    name: str = "joint_damping"
    # hot-path constants, set in __post_init__ (not arguments, not compared)
    _idx: np.ndarray = field(init=False, repr=False, compare=False)
    _b: np.ndarray = field(init=False, repr=False, compare=False)
    _entries: JacobianEntries = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if len(self.indices) != len(self.coefficients):
            raise InvalidParameterError(
                f"joint damping needs one coefficient per index: "
                f"{len(self.indices)} indices, {len(self.coefficients)} coefficients"
            )
        if len(set(self.indices)) != len(self.indices):
            raise InvalidParameterError(f"joint damping indices repeat: {self.indices}")
        for i, b in zip(self.indices, self.coefficients, strict=True):
            non_negative(b, f"joint damping coefficient of coordinate {i}")
        _set_constants(
            self,
            _idx=np.asarray(self.indices, dtype=int),
            _b=np.asarray(self.coefficients, dtype=float),
            _entries=tuple(
                (int(i), int(i), 0.0, -float(b))
                for i, b in zip(self.indices, self.coefficients, strict=True)
            ),
        )

    def add_torque(self, q: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
        out[self._idx] -= self._b * v[self._idx]

    def jacobians(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        nv = v.shape[0]
        jv = np.zeros((nv, nv))
        jv[self._idx, self._idx] = -self._b
        return np.zeros((nv, nv)), jv

    def add_torque_and_linearize(
        self, q: np.ndarray, v: np.ndarray, out: np.ndarray
    ) -> JacobianEntries:
        self.add_torque(q, v, out)
        return self._entries

    @classmethod
    def batch(cls, layers: Sequence[ForceLayer]) -> LayerBatch:
        """A vectorized evaluator of many members' damping (each its own coefficients)."""
        dampers = [layer for layer in layers if isinstance(layer, ViscousDamping)]
        if len(dampers) != len(layers) or not layers:
            return LayerBatch(layers)
        return ViscousDampingBatch(dampers)


@dataclass(frozen=True)
class JointSpring(ForceLayer):
    """A linear torsional spring on one coordinate, ``tau_i = -k (q_i - rest)``.

    Attributes:
        index: the coordinate (its velocity index; a revolute joint's angle).
        stiffness: ``k`` (N m/rad or N/m), >= 0.
        rest: the spring's rest value of ``q_i`` (rad or m).
    """

    index: int
    stiffness: float
    rest: float = 0.0
    name: str = "joint_spring"

    def __post_init__(self) -> None:
        non_negative(self.stiffness, f"spring stiffness of coordinate {self.index}")
        finite(self.rest, f"spring rest value of coordinate {self.index}")

    def add_torque(self, q: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
        out[self.index] -= self.stiffness * (q[self.index] - self.rest)

    def jacobians(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        nv = v.shape[0]
        jq = np.zeros((nv, nv))
        jq[self.index, self.index] = -self.stiffness
        return jq, np.zeros((nv, nv))

    def add_torque_and_linearize(
        self, q: np.ndarray, v: np.ndarray, out: np.ndarray
    ) -> JacobianEntries:
        self.add_torque(q, v, out)
        return ((self.index, self.index, -float(self.stiffness), 0.0),)

    def potential_energy(self, q: np.ndarray) -> float:
        """``k (q_i - rest)^2 / 2`` (J)."""
        return 0.5 * self.stiffness * float(q[self.index] - self.rest) ** 2


class ViscousDampingBatch(LayerBatch):
    """Many members' viscous damping as one dense (members, nv) coefficient table."""

    def __init__(self, layers: Sequence[ViscousDamping]) -> None:
        super().__init__(layers)
        nv = 1 + max((max(la.indices, default=0) for la in layers), default=0)
        self.b = np.zeros((len(layers), nv))
        for j, la in enumerate(layers):
            self.b[j, la._idx] = la._b

    def add_torque(
        self, members: np.ndarray, q: np.ndarray, v: np.ndarray, out: np.ndarray
    ) -> None:
        b = self.b[members]
        nv = b.shape[1]
        out[:, :nv] -= b * v[:, :nv]


class LayerStack:
    """Every member's list of layers, evaluated for many members at once.

    Layers are grouped by their place in a member's list and their type; each
    group is one :meth:`ForceLayer.batch` evaluator. A member's layers are added
    in its own list's order, so its sum does not depend on the other members.

    Args:
        member_layers: ``member_layers[j]`` is member ``j``'s list of layers.
    """

    def __init__(self, member_layers: Sequence[Sequence[ForceLayer]]) -> None:
        n = len(member_layers)
        groups: dict[tuple[int, str], tuple[type[ForceLayer], list[int], list[ForceLayer]]] = {}
        for j, layers in enumerate(member_layers):
            for position, layer in enumerate(layers):
                kind = type(layer)
                key = (position, f"{kind.__module__}.{kind.__qualname__}")
                groups.setdefault(key, (kind, [], []))
                groups[key][1].append(j)
                groups[key][2].append(layer)
        self._groups: list[tuple[LayerBatch, np.ndarray, bool]] = []
        for key in sorted(groups):
            kind, members, layers = groups[key]
            local = np.full(n, -1, dtype=np.intp)
            local[members] = np.arange(len(members))
            self._groups.append((kind.batch(layers), local, len(members) == n))
        self._ids: tuple[np.ndarray, list] | None = None

    def __bool__(self) -> bool:
        return bool(self._groups)

    def add_torque(
        self, members: np.ndarray, q: np.ndarray, v: np.ndarray, out: np.ndarray
    ) -> None:
        """Add the layers' torques of ``members`` (rows of ``q``, ``v``, ``out``) to ``out``.

        The groups' member indices of the latest ``members`` array (the same
        object) are kept, so that their batches' own caches hold over a step.
        """
        cached = self._ids
        if cached is None or cached[0] is not members:
            ids = []
            for _, local, everyone in self._groups:
                group_ids = local[members]
                rows = None if everyone else np.flatnonzero(group_ids >= 0)
                if rows is not None:
                    group_ids = group_ids[rows]
                ids.append((group_ids, rows))
            cached = self._ids = (members, ids)
        for (batch, _, _), (group_ids, rows) in zip(self._groups, cached[1], strict=True):
            if rows is None:
                batch.add_torque(group_ids, q, v, out)
            elif rows.size:
                part = out[rows]
                batch.add_torque(group_ids, q[rows], v[rows], part)
                out[rows] = part
