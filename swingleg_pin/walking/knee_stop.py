"""The kneed walker with the project's knee stop in place of the plastic lock (``--knee stop``).

The swing knee carries a :class:`~swingleg_pin.forces.KneeStop` (the seed's self-impact
spring-damper, penetration ``delta = -theta3``: hyperextension) in the unlocked model of
:mod:`swingleg_pin.walking.kneed`, through a :class:`~swingleg_pin.leg.Leg` (its forward
dynamics and exact derivatives, layers included). There is no knee-strike event: the
stop catches the shank. A step is one phase, from heel strike to the next:

- heel strike: the swing foot's height ``l cos theta1 - l_t cos psi_t - l_s cos psi_s``
  (``psi_t = theta1 + theta2``, ``psi_s = psi_t + theta3``) crossing zero downward with the
  stance leg past the slope normal (the mid-stance scuff ignored);
- the impact is computed with both knees locked, at the swing knee's angle then (a
  floating model with the hip on prismatic x, z, the trailing leg straight, the leading
  thigh and shank; constraints: the new foot's x, z and the knee's rate); the new stance
  leg is then taken straight along its hip-foot line (the stance model's assumption), an
  error of the order of the knee's penetration, which vanishes as the stop stiffens;
- falls as for the other walkers.

As the stop stiffens (with its damping critical or more) the gait approaches the plastic
lock's (a test). The map's Jacobian: ``S dDelta Sigma Phi E`` (variational equations from
:meth:`~swingleg_pin.leg.Leg.forward_dynamics_derivatives`; the impact's Jacobian exact:
the impulse's (:mod:`swingleg_pin.walking.impulse`) and the straightening's, by hand).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any, cast

import numpy as np
import pinocchio as pin

from swingleg_pin.errors import InvalidStateError
from swingleg_pin.forces import ForceLayer, KneeStop, SelfImpactParameters
from swingleg_pin.walking.batch import (
    BatchFlow,
    heel_strike_modes,
    heel_strike_switch,
    run_phase_batch,
    starting_modes,
)
from swingleg_pin.walking.engine import (
    ATOL,
    RTOL,
    Guard,
    StanceFlow,
    event_time_gradient,
    fall_guards,
    initial_augmented,
    run_to_heel_strike,
    saltation_matrix,
)
from swingleg_pin.walking.impulse import ImpulseConstraint, ImpulseModel
from swingleg_pin.walking.kneed import (
    KneedParameters,
    KneedWalkerCommon,
    kneed_full_state,
    unlocked_urdf,
)
from swingleg_pin.walking.models import (
    _inertial,
    add_foot_frame,
    check_slope,
    floating_hip,
    floating_model,
    revolute_joint,
    stance_leg,
)
from swingleg_pin.walking.step import LIFT_OFF_TOLERANCE
from swingleg_pin.walking.walker import (
    BatchSteps,
    Impact,
    MapValue,
    Outcome,
    StepResult,
    step_map,
)

#: A heel strike closer to mid-stance than this stance angle (rad) is a scuff.
SCUFF_ANGLE_RAD = 1e-3
_WORLD = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def floating_bent_urdf(p: KneedParameters) -> str:
    """The impact model: hip on prismatic x, z; the trailing leg straight; the leading
    thigh and shank on a knee joint."""
    return f"""<?xml version="1.0"?>
<robot name="kneed_walker_floating_bent">{floating_hip(p.hip_mass)}
  <link name="trailing">{_inertial(p.leg_points(), -1.0, p.leg_inertia)}</link>
  {revolute_joint("trailing", "hip", "trailing", 0.0)}
  <link name="thigh">{_inertial([(p.thigh_mass, p.thigh_com)], -1.0, p.thigh_inertia)}</link>
  {revolute_joint("thigh", "hip", "thigh", 0.0)}
  <link name="shank">{_inertial([(p.shank_mass, p.shank_com)], -1.0, p.shank_inertia)}</link>
  {revolute_joint("knee", "thigh", "shank", -p.thigh_length)}
</robot>
"""


def knee_stop_layer(p: KneedParameters) -> KneeStop:
    """The swing knee's stop (coordinate 2, penetration ``-theta3``: hyperextension)."""
    law = SelfImpactParameters(stiffness=p.stop_stiffness, damping=p.stop_damping,
                               sharpness=p.stop_sharpness)  # fmt: skip
    return KneeStop(2, -1.0, 0.0, law)


def foot_height(p: KneedParameters, x: np.ndarray) -> float:
    """The swing foot's height above the slope (m) in the unlocked state ``x``."""
    t1, t2, t3 = x[0], x[1], x[2]
    psi_t, psi_s = t1 + t2, t1 + t2 + t3
    return (p.leg_length * math.cos(t1) - p.thigh_length * math.cos(psi_t)
            - p.shank_length * math.cos(psi_s))  # fmt: skip


def foot_height_gradient(p: KneedParameters, x: np.ndarray) -> np.ndarray:
    """``d foot_height / dx`` (6,)."""
    t1, t2, t3 = x[0], x[1], x[2]
    st, ss = math.sin(t1 + t2) * p.thigh_length, math.sin(t1 + t2 + t3) * p.shank_length
    return np.array([-p.leg_length * math.sin(t1) + st + ss, st + ss, ss, 0.0, 0.0, 0.0])


def _foot_heights(p: KneedParameters, X: np.ndarray) -> np.ndarray:
    psi_t = X[:, 0] + X[:, 1]
    return (p.leg_length * np.cos(X[:, 0]) - p.thigh_length * np.cos(psi_t)
            - p.shank_length * np.cos(psi_t + X[:, 2]))  # fmt: skip


class KneeStopWalker(KneedWalkerCommon):
    """The kneed walker with the knee stop (module docstring; a
    :class:`~swingleg_pin.walking.walker.Walker`): the unlocked model as a Leg with its
    KneeStop layer (and ``layers``), and the impact model."""

    def __init__(self, parameters: KneedParameters, slope: float,
                 layers: Sequence[ForceLayer] = (),
                 tolerance: tuple[float, float] = (RTOL, ATOL)) -> None:  # fmt: skip
        p = parameters
        self.tolerance = tolerance
        self.parameters = p
        self.slope = check_slope(slope)
        self.layers = tuple(layers)
        self.stop = knee_stop_layer(p)
        self.leg = stance_leg("kneed_walker", unlocked_urdf(p), ("stance", "hip", "knee"),
                              p.gravity, self.slope, [self.stop, *self.own_layers(), *layers],
                              knee=2)  # fmt: skip
        floating = floating_model(floating_bent_urdf(p), p.gravity, self.slope)
        order = list(floating.names)[1:]
        if order != ["hip_x", "hip_z", "thigh", "knee", "trailing"]:
            raise InvalidStateError(  # pragma: no cover - a change of Pinocchio's URDF parser
                f"unexpected joint order of the impact model: {order}"
            )
        self.foot = add_foot_frame(floating, "knee", p.shank_length, "foot")
        self.trailing_foot = add_foot_frame(floating, "trailing", p.leg_length, "trailing_foot")
        self.impulse = ImpulseModel(floating, ImpulseConstraint(frames=((self.foot, (0, 2)),),
                                                                joints=(3,)))  # fmt: skip
        self._integral_names, integrand = self.integrand()
        size = len(self._integral_names)
        clock = self.clock()
        self._flows = {v: StanceFlow(self.leg, v, integrand, size, clock) for v in (False, True)}

    def own_layers(self) -> tuple[ForceLayer, ...]:
        """The walker's own layers besides the stop (a controller's; none when passive)."""
        return ()

    def stance_guards(self) -> tuple[Guard, ...]:
        """Guards of the stance phase besides the heel strike and the falls (none: the
        passive walker's stance knee is locked; a biped's stop may fail to hold it)."""
        return ()

    def clock(self) -> Callable[[float], None] | None:
        """What the stance flow tells the time (s from the step's start) before each
        evaluation (a layer that tracks targets in time), or None (the passive walker)."""
        return None

    def integrand(self) -> tuple[tuple[str, ...], Callable[[np.ndarray, np.ndarray], Any]]:
        """What is integrated over each step: the names and ``(q, v) -> values``:
        ``knee_stop``, the power the stop dissipates (W;
        :meth:`~swingleg_pin.forces.KneeStop.dissipated_power`)."""
        stop = self.stop
        return ("knee_stop",), lambda q, v: (stop.dissipated_power(q, v),)

    def step_energies(
        self, values: dict[str, float]
    ) -> tuple[dict[str, float], dict[str, float]]:
        """A step's ``(work, energy_lost)`` entries from its integrals by name (J)."""
        return {}, {"knee_stop": values["knee_stop"]}

    @property
    def floating(self) -> pin.Model:
        """The impact model (Pinocchio)."""
        return self.impulse.model

    def energy(self, x: np.ndarray) -> float:
        """Kinetic plus potential energy of the unlocked model at ``x`` (J; the stop's
        spring energy not included)."""
        return self.leg.energy(x[:3], x[3:])

    def heel_guard(self) -> Guard:
        """The swing foot's height crossing zero downward."""
        p = self.parameters
        return Guard("heel_strike", lambda X: _foot_heights(p, X), lambda x: foot_height(p, x),
                     -1.0, lambda x: foot_height_gradient(p, x))  # fmt: skip

    def heel(self, x6: np.ndarray, derivatives: bool = False) -> Impact:
        """The heel strike with both knees locked at their angles, then the new stance leg
        straightened along its hip-foot line (module docstring); ``x_plus`` the 6-state."""
        p = self.parameters
        t1, t2, t3, w1, w2, w3 = x6
        length = p.leg_length
        c, s = length * math.cos(t1), length * math.sin(t1)
        # Pinocchio orders the hip's children depth first: (hip_x, hip_z, thigh, knee, trailing)
        q = np.array([s, c, t1 + t2, t3, t1])
        v = np.array([c * w1, -s * w1, w1 + w2, w3, w1])
        dq = dv = None
        if derivatives:
            dq = np.zeros((5, 6))
            dq[0, 0], dq[1, 0], dq[2, :2], dq[3, 2], dq[4, 0] = c, -s, 1.0, 1.0, 1.0
            dv = np.zeros((5, 6))
            dv[0, 0], dv[0, 3] = -s * w1, c
            dv[1, 0], dv[1, 3] = -c * w1, -s
            dv[2, 3] = dv[2, 4] = dv[3, 5] = dv[4, 3] = 1.0
        v, dv, work = self.before_heel_strike(q, v, dq, dv)
        hit = self.impulse.apply(q, v, derivatives)
        vp = hit.v_plus
        model, data = self.impulse.model, self.impulse.data
        trailing = float(pin.getFrameJacobian(model, data, self.trailing_foot, _WORLD)[2] @ vp)
        # the new stance leg along its hip-foot line; its rate: the hip's about the new foot
        foot = data.oMf[self.foot].translation
        rx, rz = q[0] - foot[0], q[1] - foot[2]
        rho2 = rx * rx + rz * rz
        new_t1 = math.atan2(rx, rz)
        new_w1 = (rz * vp[0] - rx * vp[1]) / rho2
        x_plus = np.array([new_t1, -2.0 * new_t1, 0.0, new_w1, vp[4] - new_w1, 0.0])
        jac = None
        if derivatives:
            assert hit.dv_dq is not None and hit.dv_dv is not None
            assert dq is not None and dv is not None
            dvp = hit.dv_dq @ dq + hit.dv_dv @ dv
            j_foot = pin.getFrameJacobian(model, data, self.foot, _WORLD)  # d foot / dq
            drx = (np.eye(5)[0] - j_foot[0]) @ dq
            drz = (np.eye(5)[1] - j_foot[2]) @ dq
            d_t1 = (rz * drx - rx * drz) / rho2
            num = rz * vp[0] - rx * vp[1]
            d_num = drz * vp[0] + rz * dvp[0] - drx * vp[1] - rx * dvp[1]
            d_w1 = d_num / rho2 - num * (2 * rx * drx + 2 * rz * drz) / rho2**2
            jac = np.vstack([d_t1, -2.0 * d_t1, np.zeros(6), d_w1, dvp[4] - d_w1, np.zeros(6)])
        # the straightening's energy: the impact model's (and the stop's spring) after the
        # impulse, less the new stance model's, both from the old stance foot
        before = (pin.computeKineticEnergy(model, data, q, vp)
                  + pin.computePotentialEnergy(model, data, q)
                  + self.stop.potential_energy(x6[:3]))  # fmt: skip
        shift = p.hip_mass + 2.0 * (p.thigh_mass + p.shank_mass)
        after = self.energy(x_plus) - shift * float(model.gravity.linear @ foot)
        return Impact(x_plus, hit.impulse, trailing, hit.kinetic_energy_lost, jac, work,
                      before - after)  # fmt: skip

    def before_heel_strike(
        self, q: np.ndarray, v: np.ndarray, dq: np.ndarray | None, dv: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray | None, float]:
        """What acts on the impact model's ``(q, v)`` just before the heel strike (``dq``,
        ``dv``: their derivatives by the 6-state, when asked for): ``(v, dv, work J)``.
        Nothing for the passive walker; a push-off overrides it."""
        return v, dv, 0.0

    def step(self, x0: np.ndarray, max_time: float = 10.0, variational: bool = False,
             dense: bool = False) -> StepResult:  # fmt: skip
        """One step from the 6-state ``x0`` just after heel strike."""
        flow = self._flows[variational]
        stance = run_to_heel_strike(flow, initial_augmented(flow, x0), 0.0, max_time,
                                    self.heel_guard(), lambda x: bool(x[0] >= SCUFF_ANGLE_RAD),
                                    [*self.stance_guards(), *fall_guards(3)], dense,
                                    self.tolerance)  # fmt: skip
        end = stance.end
        samples = (stance.t_samples, stance.x_samples.reshape(-1, 6))
        if end.guard is None or end.guard.name != "heel_strike":
            outcome = cast(Outcome, "no_heel_strike" if end.guard is None else end.guard.name)
            return StepResult(outcome, end.t, end.x, None, end.phi, *samples)
        hit = self.heel(end.x, variational)
        lifts = hit.trailing_normal_velocity >= LIFT_OFF_TOLERANCE
        transition = time_gradient = None
        if variational:
            assert hit.jacobian is not None and end.phi is not None
            f, h_x = flow.f(end.x, end.t), foot_height_gradient(self.parameters, end.x)
            transition = hit.jacobian @ saltation_matrix(f, h_x) @ end.phi
            time_gradient = event_time_gradient(f, h_x, end.phi)
        integrals = dict(zip(self._integral_names, end.integrals.tolist(), strict=True))
        work, lost = self.step_energies(integrals)
        return StepResult("step" if lifts else "impact_needs_pull", end.t, end.x, hit, end.phi,
                          *samples, transition=transition, time_gradient=time_gradient,
                          energy_lost={"heel": hit.kinetic_energy_lost, **lost,
                                       "reset": hit.reset_loss},
                          work=work | ({"push_off": hit.work} if hit.work else {}),
                          integrals=integrals)  # fmt: skip


    def step_batch(self, X0: np.ndarray, max_time: float = 10.0, threads: int = 1,
                   rtol: float = 1e-9, atol: float = 1e-11) -> BatchSteps:  # fmt: skip
        """One step of each row of ``X0`` (m, 6) in lockstep (the stop through the layers'
        batched form), then each heel strike (one by one)."""
        X0 = np.atleast_2d(np.asarray(X0, dtype=float))
        flow = BatchFlow(self.leg, X0.shape[0], threads)
        heel = self.heel_guard()
        end = run_phase_batch(flow, X0, 0.0, max_time, heel_strike_modes(heel, fall_guards(3)),
                              starting_modes(heel, flow, X0),
                              heel_strike_switch(lambda X: X[:, 0] >= SCUFF_ANGLE_RAD), rtol,
                              atol)  # fmt: skip
        outcome = [g or "no_heel_strike" for g in end.guard]
        x_plus = np.full(X0.shape, np.nan)
        for j, g in enumerate(end.guard):
            if g == "heel_strike":
                hit = self.heel(end.x[j])
                lifts = hit.trailing_normal_velocity >= LIFT_OFF_TOLERANCE
                outcome[j] = "step" if lifts else "impact_needs_pull"
                x_plus[j] = hit.x_plus
        return BatchSteps(outcome, end.t, x_plus)


def stop_heel_strike(walker: KneeStopWalker, x6: np.ndarray) -> Impact:
    """:meth:`KneeStopWalker.heel`."""
    return walker.heel(x6)


def stop_step(walker: KneeStopWalker, x6: np.ndarray, max_time: float = 10.0,
              variational: bool = False) -> StepResult:  # fmt: skip
    """:meth:`KneeStopWalker.step`."""
    return walker.step(x6, max_time, variational)


def stop_step_map(walker: KneeStopWalker, z: np.ndarray, jacobian: bool = False,
                  max_time: float = 10.0) -> MapValue:  # fmt: skip
    """The knee-stop walker's step map on the section ``z = (theta1, theta1', theta2')``."""
    return step_map(walker, z, jacobian, max_time)


__all__ = ["KneeStopWalker", "foot_height", "kneed_full_state", "stop_step", "stop_step_map"]
