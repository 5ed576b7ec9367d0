"""The kneed walker (McGeer 1990; Hsu Chen 2007's parameters) with a plastic knee lock.

Three models (URDFs built from :class:`KneedParameters`, frames and signs as in
:mod:`swingleg_pin.walking.models`): the **unlocked** stance model (the stance leg
straight; ``theta1`` stance, ``theta2`` swing thigh relative to the stance leg, ``theta3``
the swing knee, shank relative to thigh, positive = flexed, the foot behind the knee),
the **locked** stance model (the swing knee straight: a compass with the leg's two point
masses) and the **floating** model of the heel strike (both knees locked).

A step: from heel strike the new swing knee unlocks with its thigh's velocity
(``theta3 = 0``, ``theta3' = 0``) and swings (the swing foot's passage through the slope
near mid-stance ignored: scuffing, as for the compass); the **knee strike** when the knee
returns to full extension (``theta3 = 0`` crossed downward) is a plastic lock, an exact
impulse (``pinocchio.impulseDynamics`` with the joint-space constraint ``theta3' = 0``);
the locked phase runs to the **heel strike**, computed with both knees locked (the
floating model's impulse dynamics). A heel strike geometry already passed at the knee
strike (the swing foot below the slope when the knee locks) is the outcome
``"heel_strike_before_knee_lock"``; a knee that would hyperextend at unlock stays locked
(the step is then a compass step).

The step map's Jacobian chains both phases: ``S dDelta_h Sigma_h Phi_2 dL Sigma_k Phi_1 E``
(the knee lock ``L`` maps the 6-state to the locked 4-state; its and the heel strike's
Jacobians by central differences of the algebraic maps).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
import pinocchio as pin

from swingleg_pin.errors import InvalidParameterError
from swingleg_pin.forces import ForceLayer
from swingleg_pin.leg import Leg
from swingleg_pin.limits import SHARPNESS_RANGE, STOP_DAMPING_RANGE, STOP_STIFFNESS_RANGE
from swingleg_pin.pools import ModelPools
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
    run_phase,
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
    GRAVITY,
    _inertial,
    check_slope,
    floating_model,
    revolute_joint,
    stance_leg,
    straight_floating_urdf,
    straight_stance_urdf,
)
from swingleg_pin.walking.step import (
    HEEL_STRIKE_GRADIENT,
    LIFT_OFF_TOLERANCE,
    StraightImpact,
    heel_strike_guard,
    straight_impacts,
)
from swingleg_pin.walking.walker import (
    BatchSteps,
    Impact,
    MapValue,
    Outcome,
    StepResult,
    step_map,
)

#: The section's embedding in the 6-state, ``x = E z`` (``theta2 = -2 theta1``, the swing
#: knee straight and moving with its thigh), and the selection ``z = S x``.
EMBED6 = np.zeros((6, 3))
EMBED6[0, 0], EMBED6[1, 0], EMBED6[3, 1], EMBED6[4, 2] = 1.0, -2.0, 1.0, 1.0
SELECT6 = np.zeros((3, 6))
SELECT6[0, 0] = SELECT6[1, 3] = SELECT6[2, 4] = 1.0
#: The knee-strike surface ``theta3 = 0``'s gradient.
KNEE_GRADIENT = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])


@dataclass(frozen=True)
class KneedParameters:
    """A kneed walker (every default here: Hsu Chen 2007).

    Attributes:
        hip_mass: kg. thigh_mass, shank_mass: kg (point masses).
        thigh_length, shank_length: m. thigh_com: the thigh's mass below the hip (m);
        shank_com: the shank's mass below the knee (m). gravity: m/s^2.
        knee: ``"lock"`` (a plastic lock at full extension) or ``"stop"`` (the project's
            :class:`~swingleg_pin.forces.KneeStop` spring-damper there instead:
            :mod:`swingleg_pin.walking.knee_stop`), with ``stop_stiffness`` (N m/rad),
            ``stop_damping`` (N m s/rad) and ``stop_sharpness`` (1/rad).
        thigh_inertia, shank_inertia: rotational inertia about the segment's own mass
            centre (kg m^2; 0: point masses, as Hsu Chen's).
        source: the project leg the segments came from (:func:`kneed_from_leg`), or None.
    """

    hip_mass: float = 0.5
    thigh_mass: float = 0.5
    thigh_length: float = 0.5
    thigh_com: float = 0.325
    shank_mass: float = 0.05
    shank_length: float = 0.5
    shank_com: float = 0.125
    gravity: float = GRAVITY
    kind: str = "kneed"
    knee: str = "lock"
    thigh_inertia: float = 0.0
    shank_inertia: float = 0.0
    source: str | None = None
    stop_stiffness: float = 1e3
    stop_damping: float = 5.0
    stop_sharpness: float = 1e6

    def __post_init__(self) -> None:
        if self.knee not in ("lock", "stop"):
            raise InvalidParameterError(f"--knee must be 'lock' or 'stop', got {self.knee!r}")
        for name in ("thigh_inertia", "shank_inertia"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise InvalidParameterError(f"{name} must be >= 0 (kg m^2), got {value!r}")
        for name, unit, (_, top) in (
            ("stop_stiffness", "N m/rad", STOP_STIFFNESS_RANGE),
            ("stop_damping", "N m s/rad", STOP_DAMPING_RANGE),
            ("stop_sharpness", "1/rad", SHARPNESS_RANGE),
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0 < value <= top):
                raise InvalidParameterError(
                    f"{name} must be in (0, {top:g}] {unit}, got {value!r}"
                )
        for name in ("hip_mass", "thigh_mass", "thigh_length", "shank_mass", "shank_length",
                     "gravity"):  # fmt: skip
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InvalidParameterError(f"{name} must be > 0, got {value!r}")
        if not (math.isfinite(self.thigh_com) and 0 <= self.thigh_com <= self.thigh_length):
            raise InvalidParameterError(
                f"thigh_com must be in [0, thigh_length], got {self.thigh_com!r}"
            )
        if not (math.isfinite(self.shank_com) and 0 <= self.shank_com <= self.shank_length):
            raise InvalidParameterError(
                f"shank_com must be in [0, shank_length], got {self.shank_com!r}"
            )

    @property
    def leg_length(self) -> float:
        """Hip to foot (m)."""
        return self.thigh_length + self.shank_length

    @property
    def walker_kind(self) -> str:
        """The walker's row in :data:`swingleg_pin.walking.walkers.WALKERS`."""
        return "kneed" if self.knee == "lock" else "kneed-stop"

    @property
    def powered(self) -> bool:
        """False: a passive walker's energy comes from the slope."""
        return False

    @property
    def total_mass(self) -> float:
        """The walker's mass (kg): the hip and both legs."""
        return self.hip_mass + 2.0 * (self.thigh_mass + self.shank_mass)

    @property
    def leg_inertia(self) -> float:
        """The segments' own rotational inertias, summed (kg m^2; a straight leg's extra)."""
        return self.thigh_inertia + self.shank_inertia

    def leg_points(self) -> list[tuple[float, float]]:
        """A straight leg's point masses: ``(kg, distance below the hip m)``."""
        return [(self.thigh_mass, self.thigh_com),
                (self.shank_mass, self.thigh_length + self.shank_com)]  # fmt: skip

    def as_dict(self) -> dict[str, float | str]:
        """Plain data (for summaries), SI units in the names."""
        out: dict[str, float | str] = {
            "model": "kneed",
            "leg_length_m": self.leg_length,
            "hip_mass_kg": self.hip_mass,
            "thigh_mass_kg": self.thigh_mass,
            "thigh_length_m": self.thigh_length,
            "thigh_com_below_hip_m": self.thigh_com,
            "shank_mass_kg": self.shank_mass,
            "shank_length_m": self.shank_length,
            "shank_com_below_knee_m": self.shank_com,
            "gravity_m_s2": self.gravity,
            "knee": self.knee,
            "thigh_inertia_kg_m2": self.thigh_inertia,
            "shank_inertia_kg_m2": self.shank_inertia,
            "leg": self.source or "",
        }
        if self.knee == "stop":
            out["stop_stiffness_n_m_per_rad"] = self.stop_stiffness
            out["stop_damping_n_m_s_per_rad"] = self.stop_damping
            out["stop_sharpness_per_rad"] = self.stop_sharpness
        return out


def kneed_from_leg(
    leg: Leg, hip_mass: float, gravity: float = GRAVITY, **options: Any
) -> KneedParameters:
    """A kneed walker whose thigh and shank are ``leg``'s (masses, lengths, mass centres and
    rotational inertias about the joints' axes, measured on the straight leg, ``q = 0``),
    with a point hip mass ``hip_mass`` (kg). ``options``: other :class:`KneedParameters`
    fields (``knee``, the stop's).

    The thigh is the hip joint's body, the shank the knee joint's (with what is welded to
    it: a foot); the shank ends at the frame on the knee's body farthest from the knee.
    """
    if leg.joints.knee is None:
        raise InvalidParameterError(f"leg {leg.name!r} has no knee: a kneed walker needs one")
    model = leg.model
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    pin.updateFramePlacements(model, data)
    hip = model.getJointId(leg.joints.names[leg.joints.hip])
    knee = model.getJointId(leg.joints.names[leg.joints.knee])
    if model.parents[knee] != hip:
        raise InvalidParameterError(f"leg {leg.name!r}: the knee's parent is not the hip")

    def segment(joint: int, end: np.ndarray) -> tuple[float, float, float, float]:
        origin = data.oMi[joint].translation
        axis_vec = end - origin
        length = float(np.linalg.norm(axis_vec))
        inertia = model.inertias[joint]
        rotation = data.oMi[joint].rotation
        com = origin + rotation @ inertia.lever
        along = float((com - origin) @ axis_vec / length)
        joint_axis = rotation @ _revolute_axis(model, joint)
        about_com = float(joint_axis @ rotation @ inertia.inertia @ rotation.T @ joint_axis)
        return float(inertia.mass), length, along, about_com

    knee_at = data.oMi[knee].translation
    ends = [
        data.oMf[f].translation for f in range(model.nframes) if model.frames[f].parentJoint == knee
    ]
    foot = max(ends, key=lambda p_: float(np.linalg.norm(p_ - knee_at)))
    m_t, l_t, c_t, i_t = segment(hip, knee_at)
    m_s, l_s, c_s, i_s = segment(knee, foot)
    return KneedParameters(hip_mass, m_t, l_t, c_t, m_s, l_s, c_s, gravity,
                           thigh_inertia=i_t, shank_inertia=i_s, source=leg.name,
                           **options)  # fmt: skip


def _revolute_axis(model: pin.Model, joint: int) -> np.ndarray:
    """The unit rotation axis of a revolute joint, in its own frame."""
    motion = model.joints[joint].shortname()
    axes = {"JointModelRX": [1.0, 0, 0], "JointModelRY": [0, 1.0, 0], "JointModelRZ": [0, 0, 1.0]}
    if motion in axes:
        return np.array(axes[motion])
    return np.asarray(model.joints[joint].extract().axis, dtype=float)


def unlocked_urdf(p: KneedParameters) -> str:
    """The unlocked stance model: stance leg (straight) up from the foot, swing thigh and shank."""
    length = p.leg_length
    stance = [(p.hip_mass, length)] + [(m, length - d) for m, d in p.leg_points()]
    return f"""<?xml version="1.0"?>
<!-- kneed walker, unlocked stance model; generated by swingleg_pin.walking.kneed from {p} -->
<robot name="kneed_walker_unlocked">
  <link name="slope"/>
  <link name="stance_leg">{_inertial(stance, 1.0, p.leg_inertia)}</link>
  <link name="swing_thigh">{_inertial([(p.thigh_mass, p.thigh_com)], -1.0, p.thigh_inertia)}</link>
  <link name="swing_shank">{_inertial([(p.shank_mass, p.shank_com)], -1.0, p.shank_inertia)}</link>
  {revolute_joint("stance", "slope", "stance_leg", 0.0)}
  {revolute_joint("hip", "stance_leg", "swing_thigh", length)}
  {revolute_joint("knee", "swing_thigh", "swing_shank", -p.thigh_length)}
</robot>
"""


def locked_urdf(p: KneedParameters) -> str:
    """The locked stance model: both legs straight (a compass of the legs' point masses)."""
    return straight_stance_urdf("kneed_walker_locked", p.hip_mass, p.leg_points(), p.leg_length,
                                p.leg_inertia)  # fmt: skip


def floating_urdf(p: KneedParameters) -> str:
    """The heel strike's model: the hip on prismatic x, z joints, both legs straight."""
    return straight_floating_urdf("kneed_walker_floating", p.hip_mass, p.leg_points(),
                                  p.leg_inertia)  # fmt: skip


def kneed_full_state(z: np.ndarray) -> np.ndarray:
    """The unlocked 6-state ``(theta1, theta2, theta3, rates)`` just after heel strike."""
    return EMBED6 @ np.asarray(z, dtype=float)


def straight_knee_states(x4: np.ndarray) -> np.ndarray:
    """Locked (straight-knee) 4-states (m, 4) as 6-states (``theta3 = theta3' = 0``)."""
    zeros = np.zeros(len(x4))
    return np.column_stack([x4[:, :2], zeros, x4[:, 2:], zeros])


#: ``x6 = STRAIGHTEN x4``: a locked 4-state as the unlocked 6-state.
STRAIGHTEN = straight_knee_states(np.eye(4)).T


def knee_guard() -> Guard:
    """The knee strike: ``theta3 = 0`` crossed downward (the shank back in line)."""
    return Guard("knee_strike", lambda X: X[:, 2], lambda x: x[2], -1.0, lambda x: KNEE_GRADIENT)


def kneed_starting_guesses(p: Any) -> list[np.ndarray]:
    """The kneed walkers' starting grid (their two period-one gaits need swing rates
    against the stance leg's): 3 half angles 0.15-0.3 rad x 4 rate factors 0.8-1.7 x 2
    swing rates."""
    omega = math.sqrt(p.gravity / p.leg_length)
    out = []
    for alpha in (0.15, 0.22, 0.3):
        for rate in (0.8, 1.0, 1.3, 1.7):
            for swing in (-1.0, -0.3):
                w = rate * omega * alpha
                out.append(np.array([-alpha, w, swing * w]))
    return out


class KneedWalkerCommon:
    """What the kneed walkers share (the lock's and the stop's): their section, state names,
    starting guesses, segments, and the same walker on another slope."""

    embedding = EMBED6
    selection = SELECT6
    state_names: tuple[str, ...] = ("theta1_rad", "theta2_rad", "theta3_rad", "theta1_dot_rad_s",
                                    "theta2_dot_rad_s", "theta3_dot_rad_s")  # fmt: skip
    parameters: KneedParameters
    layers: tuple[ForceLayer, ...]
    tolerance: tuple[float, float]

    def on_slope(self, slope: float) -> Any:
        """The same walker on ``slope`` (rad)."""
        walker: Any = type(self)  # a subclass, built as (parameters, slope, layers, tolerance)
        return walker(self.parameters, slope, self.layers, self.tolerance)

    def starting_guesses(self) -> list[np.ndarray]:
        """:func:`kneed_starting_guesses`."""
        return kneed_starting_guesses(self.parameters)

    def coarse(self) -> Any:
        """Itself: its steps are cheap enough for Newton at full accuracy."""
        return self

    def report(self, z: np.ndarray) -> dict[str, Any]:
        """Nothing beyond the common summary: a passive walker."""
        return {}

    def segment_lengths(self) -> tuple[float, float]:
        """Thigh and shank lengths (m)."""
        return self.parameters.thigh_length, self.parameters.shank_length


class KneedWalker(KneedWalkerCommon):
    """The kneed walker with a plastic knee lock (module docstring; a
    :class:`~swingleg_pin.walking.walker.Walker`). ``layers`` act on the unlocked phase's
    :class:`~swingleg_pin.leg.Leg` (coordinates stance, hip, knee)."""

    def __init__(self, parameters: KneedParameters, slope: float,
                 layers: Sequence[ForceLayer] = (),
                 tolerance: tuple[float, float] = (RTOL, ATOL)) -> None:  # fmt: skip
        p = parameters
        self.tolerance = tolerance
        self.parameters = p
        self.slope = check_slope(slope)
        self.layers = tuple(layers)
        self.unlocked_leg = stance_leg("kneed_walker_unlocked", unlocked_urdf(p),
                                       ("stance", "hip", "knee"), p.gravity, self.slope,
                                       layers, knee=2)  # fmt: skip
        self.locked_leg = stance_leg("kneed_walker_locked", locked_urdf(p), ("stance", "hip"),
                                     p.gravity, self.slope)  # fmt: skip
        self.heel_strike = StraightImpact(floating_model(floating_urdf(p), p.gravity,
                                                         self.slope), p.leg_length)  # fmt: skip
        self.knee_lock = ImpulseModel(self.unlocked_leg.model, ImpulseConstraint(joints=(2,)))
        self._flows = {v: (StanceFlow(self.unlocked_leg, v), StanceFlow(self.locked_leg, v))
                       for v in (False, True)}  # fmt: skip

    @property
    def unlocked(self) -> pin.Model:
        """The unlocked stance model (Pinocchio)."""
        return self.unlocked_leg.model

    @property
    def locked(self) -> pin.Model:
        """The locked stance model (Pinocchio)."""
        return self.locked_leg.model

    def energy(self, x: np.ndarray) -> float:
        """Kinetic plus potential energy of the unlocked model at the 6-state ``x`` (J)."""
        return self.unlocked_leg.energy(x[:3], x[3:])

    def lock(self, x6: np.ndarray, derivatives: bool = False):
        """The plastic knee lock at the unlocked 6-state ``x6``: ``(x4, impulse, dx4/dx6)``
        (the locked 4-state after the impulse that stops the knee)."""
        hit = self.knee_lock.apply(x6[:3], x6[3:], derivatives)
        x4 = np.array([x6[0], x6[1], hit.v_plus[0], hit.v_plus[1]])
        jac = None
        if derivatives:
            assert hit.dv_dq is not None and hit.dv_dv is not None
            jac = np.zeros((4, 6))
            jac[0, 0] = jac[1, 1] = 1.0
            jac[2:, :3] = hit.dv_dq[:2]
            jac[2:, 3:] = hit.dv_dv[:2]
        return x4, hit, jac

    def heel(self, x4: np.ndarray, derivatives: bool = False) -> Impact:
        """The heel strike with both knees locked; ``x_plus`` the unlocked 6-state with the
        new swing knee straight and moving with its thigh."""
        hit = self.heel_strike(x4, derivatives)
        jac = STRAIGHTEN @ hit.jacobian if hit.jacobian is not None else None
        return Impact(STRAIGHTEN @ hit.x_plus, hit.impulse, hit.trailing_normal_velocity,
                      hit.kinetic_energy_lost, jac)  # fmt: skip

    def step(self, x0: np.ndarray, max_time: float = 10.0, variational: bool = False,
             dense: bool = False) -> StepResult:  # fmt: skip
        """One step from the unlocked state ``x0`` (6,): the swing, the knee lock, the
        locked phase, the heel strike; with ``variational``, ``dx+/dx0`` of it all."""
        unlocked, locked = self._flows[variational]
        first = run_phase(unlocked, initial_augmented(unlocked, x0), 0.0, max_time,
                          [knee_guard(), *fall_guards(3)], dense,
                          tolerance=self.tolerance)  # fmt: skip
        samples_t, samples_x = [first.t_samples], [first.x_samples.reshape(-1, 6)]
        if first.guard is None or first.guard.name != "knee_strike":
            outcome = cast(Outcome, "no_heel_strike" if first.guard is None else first.guard.name)
            return StepResult(outcome, first.t, first.x, None, first.phi, *_joined(samples_t,
                                                                                samples_x))
        x4, lock, d_lock = self.lock(first.x, variational)
        t_knee = first.t
        if x4[0] > 0.0 and x4[1] + 2.0 * x4[0] >= 0.0:
            return StepResult("heel_strike_before_knee_lock", t_knee, x4, None, None,
                              *_joined(samples_t, samples_x), knee_strike_time=t_knee,
                              knee_strike_state=first.x)  # fmt: skip
        second = run_to_heel_strike(locked, initial_augmented(locked, x4), t_knee, max_time,
                                    heel_strike_guard(), lambda x: bool(x[0] > 0.0),
                                    fall_guards(2), dense, self.tolerance)  # fmt: skip
        end = second.end
        samples_t.append(second.t_samples)
        samples_x.append(straight_knee_states(second.x_samples.reshape(-1, 4)))
        samples = _joined(samples_t, samples_x)
        lost = {"knee": lock.kinetic_energy_lost}
        if end.guard is None or end.guard.name != "heel_strike":
            outcome = cast(Outcome, "no_heel_strike" if end.guard is None else end.guard.name)
            return StepResult(outcome, end.t, end.x, None, end.phi, *samples,
                              knee_strike_time=t_knee,
                              knee_strike_state=first.x,
                              energy_lost=lost)  # fmt: skip
        hit = self.heel(end.x, variational)
        lifts = hit.trailing_normal_velocity >= LIFT_OFF_TOLERANCE
        transition = time_gradient = None
        if variational:
            assert hit.jacobian is not None and end.phi is not None and first.phi is not None
            assert d_lock is not None
            f_k, f_h = unlocked.f(first.x), locked.f(end.x)
            sigma_k = saltation_matrix(f_k, KNEE_GRADIENT)
            sigma_h = saltation_matrix(f_h, HEEL_STRIKE_GRADIENT)
            to_lock = d_lock @ sigma_k @ first.phi  # d x4 / d x0
            transition = hit.jacobian @ sigma_h @ end.phi @ to_lock
            # the step's duration: the knee strike's time, then the locked phase's
            locked_time = event_time_gradient(f_h, HEEL_STRIKE_GRADIENT, end.phi)
            knee_time = event_time_gradient(f_k, KNEE_GRADIENT, first.phi)
            time_gradient = knee_time + locked_time @ to_lock
        lost["heel"] = hit.kinetic_energy_lost
        return StepResult("step" if lifts else "impact_needs_pull", end.t, end.x, hit, end.phi,
                          *samples, transition=transition, time_gradient=time_gradient,
                          knee_strike_time=t_knee,
                          knee_strike_state=first.x, energy_lost=lost)  # fmt: skip


    def step_batch(self, X0: np.ndarray, max_time: float = 10.0, threads: int = 1,
                   rtol: float = 1e-9, atol: float = 1e-11) -> BatchSteps:  # fmt: skip
        """One step of each row of ``X0`` (m, 6) in lockstep: the swings together, the knee
        locks together (batched KKT), the locked phases together, the heel strikes."""
        X0 = np.atleast_2d(np.asarray(X0, dtype=float))
        m = X0.shape[0]
        unlocked = BatchFlow(self.unlocked_leg, m, threads)
        first = run_phase_batch(unlocked, X0, 0.0, max_time, [[knee_guard(), *fall_guards(3)]],
                                np.zeros(m, dtype=np.intp), None, rtol, atol)  # fmt: skip
        outcome = [g or "no_heel_strike" for g in first.guard]
        time = first.t.copy()
        x_plus = np.full((m, 6), np.nan)
        knee = np.array([j for j, g in enumerate(first.guard) if g == "knee_strike"], dtype=int)
        if knee.size == 0:
            return BatchSteps(outcome, time, x_plus)
        x6 = first.x[knee]
        J = np.zeros((knee.size, 1, 3))
        J[:, 0, 2] = 1.0
        pool = ModelPools([self.unlocked] * knee.size, threads)
        vp = plastic_velocities(mass_matrices(pool, x6[:, :3]), J, x6[:, 3:])
        x4 = np.column_stack([x6[:, 0], x6[:, 1], vp[:, 0], vp[:, 1]])
        early = (x4[:, 0] > 0.0) & (x4[:, 1] + 2.0 * x4[:, 0] >= 0.0)
        for j in knee[early].tolist():
            outcome[j] = "heel_strike_before_knee_lock"
        go, x4 = knee[~early], x4[~early]
        if go.size == 0:
            return BatchSteps(outcome, time, x_plus)
        locked = BatchFlow(self.locked_leg, go.size, threads)
        heel = heel_strike_guard()
        second = run_phase_batch(locked, x4, first.t[go], max_time,
                                 heel_strike_modes(heel, fall_guards(2)),
                                 starting_modes(heel, locked, x4),
                                 heel_strike_switch(lambda X: X[:, 0] > 0.0), rtol,
                                 atol)  # fmt: skip
        steps = straight_impacts(second, self.heel_strike,
                                 ModelPools([self.heel_strike.impulse.model] * go.size, threads),
                                 STRAIGHTEN)  # fmt: skip
        for r, j in enumerate(go.tolist()):
            outcome[j], time[j] = steps.outcome[r], steps.time[r]
        x_plus[go] = steps.x_plus
        return BatchSteps(outcome, time, x_plus)


def _joined(ts: list[np.ndarray], xs: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    return np.concatenate(ts), np.vstack(xs)


#: The former name of the kneed walker's models.
KneedModels = KneedWalker


def build_kneed_models(p: KneedParameters, slope: float) -> KneedWalker:
    """The kneed walker with the knee lock of ``p`` on ``slope`` (rad) (the knee-stop
    walker, ``knee="stop"``, is :mod:`swingleg_pin.walking.knee_stop`'s; every walker by
    its parameters: :func:`swingleg_pin.walking.walkers.models_for`)."""
    if p.knee != "lock":
        raise InvalidParameterError(
            "build_kneed_models builds the knee lock's walker; for knee='stop' use "
            "swingleg_pin.walking.walkers.models_for"
        )
    return KneedWalker(p, slope)


def knee_lock(models: KneedWalker, x6: np.ndarray) -> np.ndarray:
    """The plastic knee lock: the locked 4-state after the impulse that stops the knee."""
    return models.lock(x6)[0]


def heel_strike(models: KneedWalker, x4: np.ndarray) -> Impact:
    """The heel strike with both knees locked (:meth:`KneedWalker.heel`)."""
    return models.heel(x4)


def kneed_step(models: KneedWalker, x6: np.ndarray, max_time: float = 10.0,
               variational: bool = False) -> tuple[StepResult, dict]:  # fmt: skip
    """One step of the kneed walker from the unlocked state ``x6``; the result and the
    states at the knee lock and the heel strike (``x6_minus``, ``x4_minus``)."""
    result = models.step(x6, max_time, variational)
    pieces: dict = {}
    if result.knee_strike_state is not None:
        pieces["x6_minus"] = result.knee_strike_state
        pieces["knee_strike_time"] = result.knee_strike_time
    if result.impact is not None:
        pieces["x4_minus"] = result.x_minus
    return result, pieces


def kneed_step_map(models: KneedWalker, z: np.ndarray, jacobian: bool = False,
                   max_time: float = 10.0) -> MapValue:  # fmt: skip
    """The kneed walker's step map on the section (the compass's ``z``)."""
    return step_map(models, z, jacobian, max_time)
