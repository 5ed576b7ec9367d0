"""The straight-legged walkers (simplest and compass): one step, the heel strike, falls.

The stance phase is the stance model's :class:`~swingleg_pin.leg.Leg` (layers included)
on the package's integrator (:mod:`swingleg_pin.walking.engine`). Its guards:

- **heel strike**: ``h = theta2 + 2 theta1 = 0`` crossed upward (the swing foot coming
  down) with the stance leg past the slope normal (``theta1 > 0``); the crossing at
  mid-stance (the swing foot scuffing through the slope, ``theta1 <= 0``) is ignored, as in
  McGeer (1990) and Garcia et al. (1998);
- **fell backward**: the stance leg stops (``theta1' = 0``) before passing the normal;
- **hip below the ground**: ``|theta1| = pi/2``;
- **no heel strike within the time limit** (fell forward).

The heel strike is a plastic impulse on the floating model
(:mod:`swingleg_pin.walking.impulse`: Pinocchio's impulse dynamics, its Jacobian exact):
no slip at the new stance foot (its velocity zero after the impulse), the trailing foot
free. A post-impact state in which the trailing foot would move into the slope needs
the ground to pull on it: the outcome ``"impact_needs_pull"``.

The step map acts on the section just after heel strike, ``z = (theta1, theta1',
theta2')`` (``theta2 = -2 theta1`` there); its Jacobian ``S dDelta (I - f h_x / (h_x f))
Phi(t_e) E``: the variational equations to the event, the saltation matrix of the
heel-strike surface, the impact map's exact Jacobian, the section's embedding and selection.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, cast

import numpy as np
import pinocchio as pin

from swingleg_pin.forces import ForceLayer
from swingleg_pin.leg import Leg
from swingleg_pin.pools import ModelPools
from swingleg_pin.walking import walker as _walker
from swingleg_pin.walking.batch import (
    BatchFlow,
    BatchPhaseEnd,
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
from swingleg_pin.walking.impulse import (
    ImpulseConstraint,
    ImpulseModel,
    mass_matrices,
    plastic_velocities,
)
from swingleg_pin.walking.models import (
    WalkerParameters,
    add_foot_frame,
    check_slope,
    floating_model,
    floating_urdf,
    stance_leg,
    stance_urdf,
)
from swingleg_pin.walking.walker import BatchSteps, Impact, MapValue, Outcome, StepResult

__all__ = [
    "ATOL", "RTOL", "EMBED", "SELECT", "HEEL_STRIKE_GRADIENT", "Impact", "MapValue", "Outcome",
    "StepResult", "StraightLegWalker", "WalkerModels", "StraightImpact", "build_models",
    "energy", "full_state", "heel_strike_guard", "impact", "impact_jacobian", "step_map",
    "take_step", "to_floating",
]  # fmt: skip

#: The section's embedding x = E z: x = (theta1, theta2, theta1', theta2'),
#: z = (theta1, theta1', theta2').
EMBED = np.array([[1.0, 0, 0], [-2.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]])
SELECT = np.array([[1.0, 0, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]])
#: The heel strike of straight legs: near it h = theta2 + 2 theta1 < 0 while the swing
#: foot is above the slope.
HEEL_STRIKE_GRADIENT = np.array([2.0, 1.0, 0.0, 0.0])
#: Trailing-foot normal velocities above this (m/s) count as lifting off.
LIFT_OFF_TOLERANCE = -1e-12


def heel_strike_guard() -> Guard:
    """The straight legs' heel strike, ``theta2 + 2 theta1`` crossed upward."""
    return Guard("heel_strike", lambda X: X[:, 1] + 2.0 * X[:, 0],
                 lambda x: x[1] + 2.0 * x[0], 1.0, lambda x: HEEL_STRIKE_GRADIENT)  # fmt: skip


def _stance_past_normal(x: np.ndarray) -> bool:
    return bool(x[0] > 0.0)


class StraightImpact:
    """The heel strike of two straight legs on their floating model (hip x, z; legs 1 and
    2 at the hip), its impulse and its exact Jacobian."""

    def __init__(self, floating: Any, leg_length: float) -> None:
        self.length = leg_length
        self.feet = [add_foot_frame(floating, f"leg{i}", leg_length, f"foot{i}") for i in (1, 2)]
        self.impulse = ImpulseModel(floating, ImpulseConstraint(frames=((self.feet[1], (0, 2)),)))

    def floating_state(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The floating model's ``(q, v)`` of stance state ``x`` (stance foot at the
        origin): ``(x_hip, z_hip, alpha1 = theta1, alpha2 = theta1 + theta2)``, rates."""
        t1, t2, w1, w2 = x
        length = self.length
        q = np.array([length * math.sin(t1), length * math.cos(t1), t1, t1 + t2])
        v = np.array([length * math.cos(t1) * w1, -length * math.sin(t1) * w1, w1, w1 + w2])
        return q, v

    def _floating_jacobians(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t1, _, w1, _ = x
        c, s = self.length * math.cos(t1), self.length * math.sin(t1)
        dq = np.array([[c, 0, 0, 0], [-s, 0, 0, 0], [1.0, 0, 0, 0], [1.0, 1.0, 0, 0]])
        dv_dx = np.array([[-s * w1, 0, c, 0], [-c * w1, 0, -s, 0], [0, 0, 1.0, 0],
                          [0, 0, 1.0, 1.0]])  # fmt: skip
        return dq, dv_dx, dq

    def before_heel_strike(
        self, q: np.ndarray, v: np.ndarray, dq: np.ndarray | None, dv: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray | None, float]:
        """What acts just before the heel strike on the floating state ``(q, v)`` (with
        ``dq = dq/dx-``, ``dv = dv/dx-`` when derivatives are asked for): ``(v, dv/dx-,
        work J)``. Nothing for a passive walker; a push-off overrides it."""
        return v, dv, 0.0

    def before_heel_strike_batch(self, Q: np.ndarray, V: np.ndarray,
                                 M: np.ndarray) -> np.ndarray:  # fmt: skip
        """:meth:`before_heel_strike` of many floating states (m, 4) at once (``M`` their
        mass matrices (m, 4, 4)): the velocities."""
        return V

    def __call__(self, x_minus: np.ndarray, derivatives: bool = False) -> Impact:
        """The heel strike at ``x_minus`` (4,): the new stance leg is the old swing leg
        (``alpha2``); relabelled, ``theta1+ = alpha2``, ``theta2+ = alpha1 - alpha2``."""
        q, v = self.floating_state(x_minus)
        dq = dv = None
        if derivatives:
            dq, dv, _ = self._floating_jacobians(x_minus)
        v, dv, work = self.before_heel_strike(q, v, dq, dv)
        hit = self.impulse.apply(q, v, derivatives)
        vp = hit.v_plus
        model, data = self.impulse.model, self.impulse.data
        trail = pin.getFrameJacobian(model, data, self.feet[0],
                                     pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[2]  # fmt: skip
        x_plus = np.array([q[3], q[2] - q[3], vp[3], vp[2] - vp[3]])
        jac = None
        if derivatives:
            assert hit.dv_dq is not None and hit.dv_dv is not None
            assert dq is not None and dv is not None
            dvp = hit.dv_dq @ dq + hit.dv_dv @ dv
            jac = np.vstack([dq[3], dq[2] - dq[3], dvp[3], dvp[2] - dvp[3]])
        return Impact(x_plus, hit.impulse, float(trail @ vp), hit.kinetic_energy_lost, jac,
                      work)  # fmt: skip


    def batch(self, X: np.ndarray, pool: ModelPools) -> tuple[np.ndarray, np.ndarray]:
        """The heel strikes of the rows of ``X`` (m, 4) at once: ``(x_plus (m, 4), the
        trailing feet's normal velocities (m,))``. The same KKT system as :meth:`__call__`,
        ``M`` from batched RNEA (``M e_i = RNEA(q, 0, e_i) - RNEA(q, 0, 0)``) over ``pool``
        (the floating model's), the feet's Jacobians written out (a straight leg's foot is
        ``l (-sin alpha, -cos alpha)`` from the hip; a test holds them to Pinocchio's)."""
        m = X.shape[0]
        t1, t2, w1, w2 = X.T
        length = self.length
        a1, a2 = t1, t1 + t2
        Q = np.column_stack([length * np.sin(t1), length * np.cos(t1), a1, a2])
        V = np.column_stack([length * np.cos(t1) * w1, -length * np.sin(t1) * w1, w1, w1 + w2])
        J = np.zeros((m, 2, 4))
        J[:, 0, 0] = J[:, 1, 1] = 1.0
        J[:, 0, 3], J[:, 1, 3] = -length * np.cos(a2), length * np.sin(a2)
        M = mass_matrices(pool, Q)
        vp = plastic_velocities(M, J, self.before_heel_strike_batch(Q, V, M))
        trailing = vp[:, 1] + length * np.sin(a1) * vp[:, 2]  # foot 1: z_hip - l cos(alpha1)
        x_plus = np.column_stack([a2, a1 - a2, vp[:, 3], vp[:, 2] - vp[:, 3]])
        return x_plus, trailing


class StraightLegWalker:
    """The simplest (Garcia et al. 1998) or compass (Goswami et al. 1996) walker on a
    slope: its stance :class:`~swingleg_pin.leg.Leg` and heel strike (a
    :class:`~swingleg_pin.walking.walker.Walker`)."""

    embedding = EMBED
    selection = SELECT
    state_names: tuple[str, ...] = ("theta1_rad", "theta2_rad", "theta1_dot_rad_s",
                                    "theta2_dot_rad_s")  # fmt: skip

    def __init__(self, parameters: WalkerParameters, slope: float,
                 layers: Sequence[ForceLayer] = (),
                 tolerance: tuple[float, float] = (RTOL, ATOL)) -> None:  # fmt: skip
        p = parameters
        self.tolerance = tolerance
        self.parameters = p
        self.slope = check_slope(slope)
        self.layers = tuple(layers)
        self.leg: Leg = stance_leg(f"{p.kind}_walker_stance", stance_urdf(p), ("stance", "hip"),
                                   p.gravity, self.slope,
                                   (*self.own_layers(), *layers))  # fmt: skip
        self.heel_strike = self.heel_strike_model(floating_model(floating_urdf(p), p.gravity,
                                                                 self.slope))  # fmt: skip
        self._flows = {False: StanceFlow(self.leg), True: StanceFlow(self.leg, True)}

    def own_layers(self) -> tuple[ForceLayer, ...]:
        """The walker's own force layers on its stance model (none when passive)."""
        return ()

    def heel_strike_model(self, floating: Any) -> StraightImpact:
        """The heel strike on the floating model (a plain plastic impulse when passive)."""
        return StraightImpact(floating, self.parameters.leg_length)

    # the Pinocchio models, by their former names
    @property
    def stance(self) -> Any:
        """The stance model (Pinocchio)."""
        return self.leg.model

    @property
    def floating(self) -> Any:
        """The heel strike's floating model (Pinocchio)."""
        return self.heel_strike.impulse.model

    def on_slope(self, slope: float) -> StraightLegWalker:
        """The same walker on ``slope`` (rad)."""
        return type(self)(self.parameters, slope, self.layers, self.tolerance)

    def starting_guesses(self) -> list[np.ndarray]:
        """Half angles 0.1-0.5 rad, the stance rate of a rigid pendulum swinging through
        that angle (times 0.7-1.4), the swing rate small."""
        p = self.parameters
        omega = math.sqrt(p.gravity / p.leg_length)
        out = []
        for alpha in (0.15, 0.2, 0.25, 0.3, 0.35, 0.1, 0.4, 0.5):
            for rate in (1.0, 0.7, 1.4):
                w = rate * omega * alpha
                out.append(np.array([-alpha, w, -0.1 * w]))
        return out

    def segment_lengths(self) -> tuple[float, float]:
        """Half a straight leg each (m)."""
        half = 0.5 * self.parameters.leg_length
        return half, half

    def coarse(self) -> Any:
        """Itself: its steps are cheap enough for Newton at full accuracy."""
        return self

    def report(self, z: np.ndarray) -> dict[str, Any]:
        """Nothing beyond the common summary: a passive walker."""
        return {}

    def energy(self, x: np.ndarray) -> float:
        """Kinetic plus potential energy of the stance model (J; potential zero at the origin)."""
        return self.leg.energy(x[:2], x[2:])

    def step(self, x0: np.ndarray, max_time: float = 10.0, variational: bool = False,
             dense: bool = False) -> StepResult:  # fmt: skip
        """Integrate one stance phase from ``x0`` (just after heel strike) to its event;
        with ``variational``, ``dx+/dx0`` of the whole step."""
        flow = self._flows[variational]
        y0 = initial_augmented(flow, x0)
        stance = run_to_heel_strike(flow, y0, 0.0, max_time, heel_strike_guard(),
                                    _stance_past_normal, fall_guards(2), dense,
                                    tolerance=self.tolerance)  # fmt: skip
        end = stance.end
        samples = (stance.t_samples, stance.x_samples.reshape(-1, 4))
        if end.guard is None:
            return StepResult("no_heel_strike", end.t, end.x, None, end.phi, *samples)
        if end.guard.name != "heel_strike":
            outcome = cast(Outcome, end.guard.name)  # a fall guard's name is its outcome
            return StepResult(outcome, end.t, end.x, None, end.phi, *samples)
        hit = self.heel_strike(end.x, derivatives=variational)
        lifts = hit.trailing_normal_velocity >= LIFT_OFF_TOLERANCE
        outcome = "step" if lifts else "impact_needs_pull"
        transition = time_gradient = None
        if variational:
            assert hit.jacobian is not None and end.phi is not None
            f = flow.f(end.x)
            transition = hit.jacobian @ saltation_matrix(f, HEEL_STRIKE_GRADIENT) @ end.phi
            time_gradient = event_time_gradient(f, HEEL_STRIKE_GRADIENT, end.phi)
        return StepResult(outcome, end.t, end.x, hit, end.phi, *samples, transition=transition,
                          time_gradient=time_gradient,
                          energy_lost={"heel": hit.kinetic_energy_lost},
                          work={"push_off": hit.work} if hit.work else {})  # fmt: skip


    def step_batch(self, X0: np.ndarray, max_time: float = 10.0, threads: int = 1,
                   rtol: float = 1e-9, atol: float = 1e-11) -> BatchSteps:  # fmt: skip
        """One step of each row of ``X0`` (m, 4) in lockstep, then each heel strike."""
        X0 = np.atleast_2d(np.asarray(X0, dtype=float))
        flow = BatchFlow(self.leg, X0.shape[0], threads)
        heel = heel_strike_guard()
        modes = heel_strike_modes(heel, fall_guards(2))
        end = run_phase_batch(flow, X0, 0.0, max_time, modes, starting_modes(heel, flow, X0),
                              heel_strike_switch(lambda X: X[:, 0] > 0.0), rtol, atol)  # fmt: skip
        return straight_impacts(end, self.heel_strike, self._floating_pool(X0.shape[0], threads))

    def _floating_pool(self, members: int, threads: int) -> ModelPools:
        return ModelPools([self.floating] * members, threads)


def straight_impacts(end: BatchPhaseEnd, heel_strike: StraightImpact, pool: ModelPools,
                     embed: np.ndarray | None = None) -> BatchSteps:  # fmt: skip
    """The heel strikes of a batch's members that reached one, at once
    (:meth:`StraightImpact.batch`; ``embed``: the post-impact state's embedding, for
    walkers whose stance model after the impact is larger)."""
    n = end.x.shape[1] if embed is None else embed.shape[0]
    x_plus = np.full((end.x.shape[0], n), np.nan)
    outcome = [guard or "no_heel_strike" for guard in end.guard]
    rows = np.array([j for j, guard in enumerate(end.guard) if guard == "heel_strike"], dtype=int)
    if rows.size:
        xp, trailing = heel_strike.batch(end.x[rows], pool)
        for r, j in enumerate(rows.tolist()):
            outcome[j] = "step" if trailing[r] >= LIFT_OFF_TOLERANCE else "impact_needs_pull"
        x_plus[rows] = xp if embed is None else xp @ embed.T
    return BatchSteps(outcome, end.t, x_plus)


#: The former name of the straight-legged walker's models.
WalkerModels = StraightLegWalker


def build_models(p: WalkerParameters, slope: float, layers: Sequence[ForceLayer] = (),
                 tolerance: tuple[float, float] = (RTOL, ATOL)) -> StraightLegWalker:  # fmt: skip
    """Walker ``p`` on slope ``slope`` (rad), from its generated URDFs, with ``layers`` on
    its stance model and the integrator's ``tolerance`` ``(rtol, atol)``."""
    return StraightLegWalker(p, slope, layers, tolerance)


# ------------------------------------------------- functions of a walker, by their names
def full_state(z: np.ndarray) -> np.ndarray:
    """``x = (theta1, theta2, theta1', theta2')`` on the section from ``z`` (rad, rad/s)."""
    return EMBED @ np.asarray(z, dtype=float)


def take_step(models: StraightLegWalker, x0: np.ndarray, max_time: float = 10.0,
              variational: bool = False, dense: bool = False) -> StepResult:  # fmt: skip
    """One stance phase from ``x0`` (:meth:`StraightLegWalker.step`)."""
    return models.step(x0, max_time, variational, dense)


def step_map(models: StraightLegWalker, z: np.ndarray, jacobian: bool = False,
             max_time: float = 10.0) -> MapValue:  # fmt: skip
    """The step map on the section (:func:`swingleg_pin.walking.walker.step_map`)."""
    return _walker.step_map(models, z, jacobian, max_time)


def energy(models: StraightLegWalker, x: np.ndarray) -> float:
    """Kinetic plus potential energy of the stance model (J)."""
    return models.energy(x)


def to_floating(models: StraightLegWalker, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The floating model's ``(q, v)`` of stance state ``x``."""
    return models.heel_strike.floating_state(x)


def impact(models: StraightLegWalker, x_minus: np.ndarray) -> Impact:
    """The heel strike at ``x_minus`` (both feet on the slope)."""
    return models.heel_strike(x_minus)


def impact_jacobian(models: StraightLegWalker, x_minus: np.ndarray) -> np.ndarray:
    """``d x+/d x-`` (4, 4) of the impact map, exact (the impulse's KKT system
    differentiated: :mod:`swingleg_pin.walking.impulse`)."""
    jac = models.heel_strike(x_minus, derivatives=True).jacobian
    assert jac is not None
    return jac
