"""The powered simplest walker (Kuo 2002): Garcia's walker with a push-off and a hip spring.

Kuo (2002, "Energetics of actively powered locomotion using the simplest walking
model", J. Biomech. Eng. 124:113) powers the simplest walker of Garcia et al. (1998)
on level ground by an impulsive **push-off** ``P`` along the trailing (stance) leg,
applied just before the heel strike, and tunes its swing by a **hip spring** whose
torque on the swing leg is ``-K phi`` in his units. Here both act on the same
finite-mass models as the passive walker (:mod:`swingleg_pin.walking.step`):

- the push-off is a ground impulse at the trailing foot along its leg, ``P M sqrt(g l)``
  (N s; ``P`` in Kuo's units of the hip mass ``M`` times ``sqrt(g l)``), applied to the
  floating model just before the plastic heel-strike impulse. On the floating model's
  coordinates ``(x_hip, z_hip, alpha1, alpha2)`` it is the generalized impulse
  ``P M sqrt(g l) (sin alpha1, cos alpha1, 0, 0)``: a massless leg passes it to the hip
  along itself (its moment about the hip is zero). Its work is the kinetic energy it
  adds, ``P^2 M g l / 2`` in the limit of light feet;
- the hip spring is a torque ``-k theta2`` between the legs (a
  :class:`~swingleg_pin.forces.JointSpring` on the stance model's hip coordinate) with
  ``k = K m g l`` (N m/rad), ``m = beta M`` the swing foot's mass: divided by the swing
  leg's ``m l^2`` and with time in ``sqrt(l/g)``, the swing equation gains ``-K phi``
  (``phi = theta2``), as in Kuo's.

In the limit of light feet the hip's post-impact rate is Kuo's
``theta1'+ = cos(2 alpha) theta1'- + sin(2 alpha) P sqrt(g/l)`` (``alpha`` half the
inter-leg angle; tests/test_powered_walking.py holds the models to it). The walker
walks on level ground (slope 0) when ``P > 0``; the mechanical **cost of transport**
of a step is the push-off's work over the walker's weight times the step length.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from swingleg_pin.errors import InvalidParameterError
from swingleg_pin.forces import ForceLayer, JointSpring
from swingleg_pin.walking.impulse import ImpulseModel
from swingleg_pin.walking.models import WalkerParameters
from swingleg_pin.walking.step import StraightImpact, StraightLegWalker

#: The largest push-off accepted (Kuo's units, M sqrt(g l)): far beyond a walking gait's.
MAX_PUSH_OFF = 10.0
#: The stiffest hip spring accepted (Kuo's units).
MAX_HIP_SPRING = 1e4


@dataclass(frozen=True)
class PoweredParameters:
    """The powered simplest walker (every default here; Kuo 2002).

    Attributes:
        push_off: ``P``, the push-off impulse along the trailing leg (units of
            ``hip_mass * sqrt(gravity * leg_length)``), >= 0.
        hip_spring: ``K``, the hip spring (Kuo's units: the swing leg's equation gains
            ``-K phi`` with time in ``sqrt(l/g)``), >= 0.
        leg_length: l (m); hip_mass: M (kg); mass_ratio: beta = m / M (the feet);
        gravity: g (m/s^2).
    """

    push_off: float = 0.0
    hip_spring: float = 0.0
    leg_length: float = 1.0
    hip_mass: float = 1.0
    mass_ratio: float = 1e-6
    gravity: float = 9.81

    def __post_init__(self) -> None:
        for name, top in (("push_off", MAX_PUSH_OFF), ("hip_spring", MAX_HIP_SPRING)):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and 0 <= value <= top):
                raise InvalidParameterError(
                    f"{name} must be in [0, {top:g}] (Kuo's units), got {value!r}"
                )
        self.passive()  # the walker's own checks

    kind = "simplest"

    @property
    def walker_kind(self) -> str:
        """The walker's row in :data:`swingleg_pin.walking.walkers.WALKERS`."""
        return "simplest-powered"

    @property
    def powered(self) -> bool:
        """Whether the walker puts energy in (it may then walk on level ground)."""
        return self.push_off > 0.0

    def passive(self) -> WalkerParameters:
        """The same walker without its push-off and spring."""
        return WalkerParameters("simplest", self.leg_length, self.hip_mass, 5.0, 0.5,
                                self.mass_ratio, self.gravity)  # fmt: skip

    @property
    def total_mass(self) -> float:
        """The walker's mass (kg): the hip and both feet."""
        return self.hip_mass * (1.0 + 2.0 * self.mass_ratio)

    def leg_points(self) -> list[tuple[float, float]]:
        """The point masses of one leg: ``(mass kg, distance from the hip m)``."""
        return self.passive().leg_points()

    @property
    def push_off_impulse(self) -> float:
        """The push-off impulse (N s)."""
        return self.push_off * self.hip_mass * math.sqrt(self.gravity * self.leg_length)

    @property
    def hip_stiffness(self) -> float:
        """The hip spring's ``k = K beta M g l`` (N m/rad)."""
        return (self.hip_spring * self.mass_ratio * self.hip_mass * self.gravity
                * self.leg_length)  # fmt: skip

    def as_dict(self) -> dict[str, float | str]:
        """Plain data (for summaries), SI units in the names."""
        return {
            **self.passive().as_dict(),
            "push_off": self.push_off,
            "push_off_N_s": self.push_off_impulse,
            "hip_spring": self.hip_spring,
            "hip_stiffness_N_m_rad": self.hip_stiffness,
        }


class PushOffImpact(StraightImpact):
    """The heel strike of two straight legs preceded by a push-off ``impulse`` (N s) along
    the trailing leg (module docstring), with its exact Jacobian."""

    def __init__(self, floating: Any, leg_length: float, impulse: float) -> None:
        super().__init__(floating, leg_length)
        self.push = float(impulse)

    def generalized_push(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The push-off's generalized impulse ``b(q)`` (4,) and ``db/dq`` (4, 4)."""
        return generalized_push(q, self.push, 2)

    def before_heel_strike(
        self, q: np.ndarray, v: np.ndarray, dq: np.ndarray | None, dv: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray | None, float]:
        """The push-off (:func:`push_off`)."""
        return push_off(self.impulse, q, v, dq, dv, self.push, 2)

    def before_heel_strike_batch(self, Q: np.ndarray, V: np.ndarray,
                                 M: np.ndarray) -> np.ndarray:  # fmt: skip
        """The push-offs of many states at once."""
        B = self.push * np.column_stack([np.sin(Q[:, 2]), np.cos(Q[:, 2]),
                                         np.zeros(len(Q)), np.zeros(len(Q))])  # fmt: skip
        return V + np.linalg.solve(M, B[:, :, None])[:, :, 0]


class PoweredSimplestWalker(StraightLegWalker):
    """Kuo's powered simplest walker (module docstring; a
    :class:`~swingleg_pin.walking.walker.Walker`): the simplest walker's stance model with
    a hip spring, its heel strike after a push-off."""

    parameters: Any

    def own_layers(self) -> tuple[ForceLayer, ...]:
        """The hip spring (none when ``K = 0``)."""
        k = self.parameters.hip_stiffness
        return (JointSpring(1, k),) if k > 0.0 else ()

    def heel_strike_model(self, floating: Any) -> StraightImpact:
        """The push-off and heel strike (a plain heel strike when ``P = 0``)."""
        p = self.parameters
        if p.push_off_impulse == 0.0:
            return StraightImpact(floating, p.leg_length)
        return PushOffImpact(floating, p.leg_length, p.push_off_impulse)

    def starting_guesses(self) -> list[np.ndarray]:
        """The passive walker's guesses, and smaller steps (level ground, light pushes)."""
        omega = math.sqrt(self.parameters.gravity / self.parameters.leg_length)
        small = [np.array([-a, r * omega * a, -0.1 * r * omega * a])
                 for a in (0.05, 0.08, 0.12) for r in (1.0, 0.7, 1.4)]  # fmt: skip
        return super().starting_guesses() + small



def generalized_push(q: np.ndarray, impulse: float, trailing: int) -> tuple[np.ndarray, np.ndarray]:
    """A push-off of ``impulse`` (N s) along a straight trailing leg on a floating model whose
    first coordinates are the hip's ``x``, ``z`` and whose coordinate ``trailing`` is that
    leg's absolute angle: ``b = impulse (sin a, cos a, 0, ...)`` (the foot's Jacobian
    transposed times the leg's direction: no moment about the hip) and ``db/dq``."""
    n = q.size
    s, c = math.sin(q[trailing]), math.cos(q[trailing])
    b = np.zeros(n)
    b[0], b[1] = impulse * s, impulse * c
    db = np.zeros((n, n))
    db[0, trailing], db[1, trailing] = impulse * c, -impulse * s
    return b, db


def push_off(model: ImpulseModel, q: np.ndarray, v: np.ndarray, dq: np.ndarray | None,
             dv: np.ndarray | None, impulse: float,
             trailing: int) -> tuple[np.ndarray, np.ndarray | None, float]:  # fmt: skip
    """The push-off applied to the floating state ``(q, v)``: ``v' = v + M^-1 b(q)``, with
    ``dq = dq/dx``, ``dv = dv/dx`` (when derivatives are asked for) ``dv'/dx = dv/dx +
    (dv'/dq) dq/dx``; ``(v', dv'/dx, its work J)``."""
    b, db = generalized_push(q, impulse, trailing)
    pushed = model.applied(q, v, b, db if dq is not None else None)
    if dq is None or dv is None:
        return pushed.v_after, None, pushed.work
    assert pushed.dv_dq is not None
    return pushed.v_after, dv + pushed.dv_dq @ dq, pushed.work
