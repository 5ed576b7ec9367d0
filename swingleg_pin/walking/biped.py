"""The actuated kneed biped: the package's controllers walking the knee-stop walker (issue 29).

The plant is the knee-stop walker (:mod:`swingleg_pin.walking.knee_stop`): the stance foot a
pin joint, the stance leg straight (its knee held against its stop: taken as rigid, as the
passive walkers take it), the swing leg's thigh and shank with seed 000's knee stop, the heel
strike by impulse. Its hip and swing knee are actuated; the stance ankle is not.

The controllers are the package's own (:mod:`swingleg_pin.control`), unchanged, each with its
model of the swing leg hanging from a *fixed* hip (seed 000's Case A: the hip's motion is a
disturbance to them), in the swing leg's coordinates ``q_c = (psi_t, theta3)`` (the thigh's
absolute angle ``theta1 + theta2`` and the knee; walking/models.py's signs):

- ``computed-torque``: :class:`~swingleg_pin.control.ComputedTorque` tracking the brain's
  targets with PD gains ``kp = w^2``, ``kd = 2 zeta w``, the knee stop compensated or not;
- ``consensus``: :class:`~swingleg_pin.control.consensus.ConsensusController` in its exact
  mode (seed 001's eq. 18 imposed on the swing leg's model): the brain the leader, the thigh's
  and shank's absolute angles the followers on a graph, gains ``alpha``, ``beta``;
- ``passive``: no joint torque (with ``push_off``: Kuo's impulse along the trailing leg).

**The brain's targets** are a phase reference: ``q_c`` as a function of the stance angle
``theta1`` (the phase variable: it grows monotonically over a step), from the passive
knee-stop walker's own gait at ``reference_slope_deg`` (a quintic smoothing spline through its
samples, :class:`PhaseReference`), or from a gait cycle's swing, the package's normal gait or a
gait file's (:func:`gait_phase_reference`: toe-off to heel strike over a symmetric step).
Their rates follow from the phase's: ``v_d = S'(theta1)
theta1'`` and ``a_d = S''(theta1) theta1'^2``; the term ``S'(theta1) theta1''`` is left out (the
stance acceleration depends on the torque being computed), so the targets are time-invariant
functions of the state and the closed loop is autonomous: its step map has fixed points.

The controller's torque enters the plant as a force layer (:class:`SwingLegControl`): the
hip's torque acts between the stance leg and the swing thigh, the knee's between thigh and
shank, so the generalized force is ``(0, tau_hip, tau_knee)``. The layer gives its exact
Jacobian (the control law ``tau = RNEA_c(q_c, v_c, a_cmd) - tau_stop`` differentiated:
Pinocchio's RNEA derivatives of the controller's model, the command's gains, the targets'
derivatives along the phase), so the closed loop's step map is differentiated exactly like
the passive walkers' (the variational equations see it through
:meth:`~swingleg_pin.leg.Leg.forward_dynamics_derivatives`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import pinocchio as pin

from swingleg_pin.control import ComputedTorque, TrackingGains
from swingleg_pin.control.consensus import AgentMap, ConsensusController
from swingleg_pin.control.graphs import make_graph
from swingleg_pin.conventions import AbsoluteMap
from swingleg_pin.errors import InvalidParameterError
from swingleg_pin.forces import ForceLayer, JacobianEntries, KneeStop
from swingleg_pin.leg import Leg, LegJoints
from swingleg_pin.limits import (
    CONSENSUS_ALPHA_RANGE,
    CONSENSUS_BETA_RANGE,
    DAMPING_RATIO_RANGE,
    NATURAL_FREQUENCY_RANGE,
)
from swingleg_pin.reference.gait import (
    DEFAULT_STRIDE_S,
    TOE_OFF_FRACTION,
    JointReference,
)
from swingleg_pin.reference.spline import constant_spline
from swingleg_pin.validation import in_range
from swingleg_pin.walking.engine import ATOL, RTOL, Guard
from swingleg_pin.walking.knee_stop import KneeStopWalker, knee_stop_layer
from swingleg_pin.walking.kneed import KneedParameters
from swingleg_pin.walking.models import _inertial, revolute_joint, with_slope_gravity
from swingleg_pin.walking.powered import push_off
from swingleg_pin.walking.stance_knee import (
    BUCKLED,
    STANCE_KNEE_HOLDERS,
    StanceKnee,
    stance_knee_report,
)
from swingleg_pin.walking.targets import PhaseReference, cached_gait_reference, passive_reference
from swingleg_pin.walking.walker import StepResult

CONTROLLERS = ("computed-torque", "consensus", "passive")
#: Defaults of the controllers' gains (every one here).
DEFAULT_NATURAL_FREQUENCY = 20.0  # rad/s, computed torque
DEFAULT_DAMPING_RATIO = 1.0
DEFAULT_ALPHA = 0.1  # consensus velocity coupling (s)
DEFAULT_BETA = 300.0  # consensus Laplacian scale (1/s^2)
#: The integration tolerance ``(rtol, atol)`` of Newton's first iterations on a biped.
COARSE_TOLERANCE = (1e-8, 1e-10)
#: The kneed walkers' starting guesses a biped tries after the brain's gait.
BIPED_GUESSES = 2
#: The passive gait behind the default reference (deg).
DEFAULT_REFERENCE_SLOPE_DEG = 2.3
#: The brain's targets: the passive walker's own gait (default), the package's normal gait,
#: or a gait file's mean cycle (:func:`brain_reference`).
PASSIVE_REFERENCE = "passive"
#: What the brain's targets are functions of: the stance angle (``"phase"``, the default) or
#: the time since heel strike (``"time"``).
CLOCKS = ("phase", "time")
#: The brain's stride (s) bounds: a gait reference's swing lasts (1 - toe-off) of it.
STRIDE_RANGE_S = (0.3, 5.0)
#: The fastest commanded error mode (1/s) a biped may have: DOP853's stability interval on
#: the negative real axis (a step of about 6 / abs(lambda)) and the engine's budget of right-hand
#: sides a phase (``engine.MAX_RHS_PER_PHASE``, 12 a step) allow about 1e5 1/s over a 1 s
#: phase; half that, for the error control's own margin.
MAX_CLOSED_LOOP_RATE = 5e4


@dataclass(frozen=True)
class BipedParameters(KneedParameters):
    """The actuated kneed biped: a kneed walker's legs with the knee stop (the fields of
    :class:`~swingleg_pin.walking.kneed.KneedParameters`), and its controller (every default
    here).

    Attributes:
        controller: ``"computed-torque"``, ``"consensus"`` or ``"passive"``.
        natural_frequency, damping_ratio: computed torque's PD gains (rad/s, 1).
        alpha, beta: consensus's velocity coupling (s) and Laplacian scale (1/s^2).
        graph: the consensus graph (``"path"``, ``"complete"`` or a graph file).
        compensate_impact: the controller's model includes the knee stop (default off: the
            targets ask for the knee's catch at the stop, and a controller that cancels the
            stop's torque then drives the knee through it).
        torque_limit: the hip's and knee's torque limit (N m), or None.
        push_off: Kuo's push-off along the trailing leg (units of the hip mass times
            ``sqrt(g l)``), >= 0.
        reference_slope_deg: the slope of the passive gait that gives the brain's targets.
        reference: the brain's targets: ``"passive"`` (the passive knee-stop walker's gait at
            ``reference_slope_deg``), ``"normal"`` (the package's normal gait) or a gait
            file (read as its mean cycle, as ``--gait`` reads it): :func:`brain_reference`.
        toe_off_fraction: where a gait cycle's swing starts (heel strike = 0; a gait
            reference's targets are its swing, toe-off to heel strike).
        clock: the targets as functions of the stance angle (``"phase"``: the closed loop is
            autonomous) or of the time since heel strike (``"time"``: the brain plays the
            swing at its own pace, held at its last pose if the step lasts longer).
        stride_s: the brain's stride (s) for a gait reference: on the time clock its swing
            lasts ``(1 - toe_off_fraction) stride_s`` (the brain's speed); on the phase clock
            only Newton's first guess uses it.
        stance_knee: who holds the stance knee straight
            (:mod:`~swingleg_pin.walking.stance_knee`): ``"controller"`` (a stance-knee
            actuator, its torque reported) or
            ``"stop"`` (the knee stop alone: the step ends as ``stance_knee_buckled`` where
            the knee would need a torque against flexion; phase clock only).
    """

    knee: str = "stop"
    kind: str = "biped"
    controller: str = "computed-torque"
    natural_frequency: float = DEFAULT_NATURAL_FREQUENCY
    damping_ratio: float = DEFAULT_DAMPING_RATIO
    alpha: float = DEFAULT_ALPHA
    beta: float = DEFAULT_BETA
    graph: str = "path"
    compensate_impact: bool = False
    torque_limit: float | None = None
    push_off: float = 0.0
    reference_slope_deg: float = DEFAULT_REFERENCE_SLOPE_DEG
    reference: str = PASSIVE_REFERENCE
    toe_off_fraction: float = TOE_OFF_FRACTION
    clock: str = "phase"
    stride_s: float = DEFAULT_STRIDE_S
    stance_knee: str = "controller"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.stance_knee not in STANCE_KNEE_HOLDERS:
            raise InvalidParameterError(
                f"--stance-knee must be {' or '.join(STANCE_KNEE_HOLDERS)}, "
                f"got {self.stance_knee!r}"
            )
        if self.stance_knee == "stop" and self.clock == "time":
            raise InvalidParameterError(
                "--stance-knee stop needs --clock phase: the stop's holding torque is watched "
                "as a function of the state alone"
            )
        if self.clock not in CLOCKS:
            raise InvalidParameterError(f"--clock must be phase or time, got {self.clock!r}")
        in_range(self.stride_s, STRIDE_RANGE_S, "stride_s (s)")
        if not (isinstance(self.reference, str) and self.reference.strip()):
            raise InvalidParameterError(
                f"--reference must be passive, normal or a gait file, got {self.reference!r}"
            )
        if not (math.isfinite(self.toe_off_fraction) and 0.3 <= self.toe_off_fraction <= 0.9):
            raise InvalidParameterError(
                f"toe_off_fraction must be in [0.3, 0.9], got {self.toe_off_fraction!r}"
            )
        if self.knee != "stop":
            raise InvalidParameterError("the biped's knees carry the knee stop: knee = 'stop'")
        if self.controller not in CONTROLLERS:
            raise InvalidParameterError(
                f"--controller must be one of {', '.join(CONTROLLERS)}, got {self.controller!r}"
            )
        for name, bounds in (("natural_frequency", NATURAL_FREQUENCY_RANGE),
                             ("damping_ratio", DAMPING_RATIO_RANGE),
                             ("alpha", CONSENSUS_ALPHA_RANGE),
                             ("beta", CONSENSUS_BETA_RANGE)):  # fmt: skip
            in_range(getattr(self, name), bounds, name)
        if self.torque_limit is not None and not (
            math.isfinite(self.torque_limit) and self.torque_limit > 0
        ):
            raise InvalidParameterError(f"torque_limit must be > 0 N m, got {self.torque_limit!r}")
        if not (math.isfinite(self.push_off) and 0 <= self.push_off <= 10):
            raise InvalidParameterError(f"push_off must be in [0, 10], got {self.push_off!r}")
        if not (math.isfinite(self.reference_slope_deg) and 0 < self.reference_slope_deg < 20):
            raise InvalidParameterError(
                f"reference_slope_deg must be in (0, 20) deg, got {self.reference_slope_deg!r}"
            )
        rate = closed_loop_rate(self)
        if rate > MAX_CLOSED_LOOP_RATE:
            gains = ("--natural-frequency, --damping-ratio" if self.controller == "computed-torque"
                     else "--alpha, --beta")  # fmt: skip
            raise InvalidParameterError(
                f"the {self.controller} gains command an error mode of {rate:.3g} 1/s, faster "
                f"than the {MAX_CLOSED_LOOP_RATE:.0e} 1/s the walking engine's explicit "
                f"integrator can follow over a step: lower {gains}"
            )

    @property
    def walker_kind(self) -> str:
        """The walker's row in :data:`swingleg_pin.walking.walkers.WALKERS`."""
        return "biped"

    @property
    def powered(self) -> bool:
        """A controller or a push-off may put energy in: level ground is allowed."""
        return self.controller != "passive" or self.push_off > 0

    def legs(self) -> KneedParameters:
        """The legs alone (the passive knee-stop walker's parameters)."""
        fields = {name: getattr(self, name) for name in KneedParameters.__dataclass_fields__}
        return KneedParameters(**{**fields, "kind": "kneed"})

    def as_dict(self) -> dict[str, float | str]:
        """Plain data (for summaries), SI units in the names."""
        out = self.legs().as_dict()
        out |= {"model": "biped", "controller": self.controller,
                "reference_slope_deg": self.reference_slope_deg, "push_off": self.push_off,
                "compensate_impact": str(self.compensate_impact).lower(),
                "torque_limit_N_m": self.torque_limit if self.torque_limit else 0.0,
                "reference": self.reference}  # fmt: skip
        out["clock"] = self.clock
        out["stance_knee"] = self.stance_knee
        if self.reference != PASSIVE_REFERENCE:
            out["toe_off_fraction"] = self.toe_off_fraction
            out["stride_s"] = self.stride_s
        if self.controller == "computed-torque":
            out |= {"natural_frequency_rad_s": self.natural_frequency,
                    "damping_ratio": self.damping_ratio}  # fmt: skip
        elif self.controller == "consensus":
            out |= {"alpha_s": self.alpha, "beta_per_s2": self.beta, "graph": self.graph}
        return out


def commanded_error_dynamics(p: BipedParameters) -> np.ndarray | None:
    """The error dynamics ``e'' = -Kq e - Kv e'`` the controller commands on the swing leg's
    model, as ``[[0, I], [-Kq, -Kv]]`` (4, 4): computed torque's ``kp = w^2``, ``kd = 2 zeta
    w``; seed 001's consensus matrix ``H = [[0, I], [-F, -alpha F]]`` on the graph (in the
    agents' coordinates, where it is the same matrix up to similarity); None when passive."""
    if p.controller == "passive":
        return None
    if p.controller == "computed-torque":
        kq = p.natural_frequency**2 * np.eye(2)
        kv = 2.0 * p.damping_ratio * p.natural_frequency * np.eye(2)
    else:
        kq = make_graph(p.graph, ("theta_thigh", "theta_shank")).grounded(p.beta)
        kv = p.alpha * kq
    return np.block([[np.zeros((2, 2)), np.eye(2)], [-kq, -kv]])


def closed_loop_rate(p: BipedParameters) -> float:
    """The fastest commanded error mode, ``max |eig|`` of :func:`commanded_error_dynamics`
    (1/s; 0 when passive)."""
    matrix = commanded_error_dynamics(p)
    return 0.0 if matrix is None else float(np.abs(np.linalg.eigvals(matrix)).max())


#: The biped's own fields, beside its legs' (:class:`KneedParameters`'): its controller's,
#: the brain's targets', the push-off (a walk sweep's biped keys are these names).
BIPED_OPTIONS = tuple(
    f.name for f in fields(BipedParameters) if f.name not in KneedParameters.__dataclass_fields__
)


# ------------------------------------------------------------------ the brain's targets
def brain_reference(p: BipedParameters) -> PhaseReference:
    """The brain's targets of the biped ``p``: the passive gait's (:func:`passive_reference`)
    or a gait's swing (:func:`gait_phase_reference`; ``"normal"`` or a gait file)."""
    if p.reference == PASSIVE_REFERENCE:
        return passive_reference(p.legs(), math.radians(p.reference_slope_deg), p.clock)
    return cached_gait_reference(p.reference, p.legs(), p.toe_off_fraction, p.clock,
                                 p.stride_s)


# ------------------------------------------------------------- the controller's swing leg
def swing_leg_urdf(p: KneedParameters) -> str:
    """The controllers' model: the swing thigh and shank hanging from a fixed hip."""
    return f"""<?xml version="1.0"?>
<robot name="biped_swing_leg">
  <link name="pelvis"/>
  <link name="thigh">{_inertial([(p.thigh_mass, p.thigh_com)], -1.0, p.thigh_inertia)}</link>
  <link name="shank">{_inertial([(p.shank_mass, p.shank_com)], -1.0, p.shank_inertia)}</link>
  {revolute_joint("hip", "pelvis", "thigh", 0.0)}
  {revolute_joint("knee", "thigh", "shank", -p.thigh_length)}
</robot>
"""


def swing_leg(p: KneedParameters, slope: float, compensate_impact: bool = True) -> Leg:
    """The controllers' swing leg as a :class:`~swingleg_pin.leg.Leg` on the slope: ``q_c =
    (psi_t, theta3)``, absolute angles ``(psi_t, psi_t + theta3)``, the knee stop as the
    plant's (coordinate 1) when ``compensate_impact``."""
    model = with_slope_gravity(pin.buildModelFromXML(swing_leg_urdf(p)), p.gravity, slope)
    stop = knee_stop_layer(p)
    layers: list[ForceLayer] = (
        [KneeStop(1, stop.direction, stop.stop_position, stop.params)] if compensate_impact else []
    )
    absolute = AbsoluteMap(np.array([[1.0, 0.0], [1.0, 1.0]]), np.zeros(2))
    return Leg("biped_swing_leg", model, LegJoints(("hip", "knee"), hip=0, knee=1), absolute,
               layers=layers)  # fmt: skip


#: The plant's coordinates -> the controller's: ``q_c = P q``.
TO_SWING = np.array([[1.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
#: The controller's torques -> the plant's generalized forces: ``Q = E tau_c``.
TO_PLANT = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])


class _HeldTarget:
    """The consensus controller's target ``t -> (delta, gamma)``: the brain's formation at
    the current phase, set by the layer before each call (the target moves with the phase,
    not with time)."""

    def __init__(self) -> None:
        self.value: tuple[np.ndarray, np.ndarray] = (np.zeros(2), np.zeros(2))

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        return self.value


@dataclass(frozen=True)
class CommandGains:
    """The command ``a_cmd = feedforward a_d + Kq (q_d - q_c) + Kv (v_d - v_c)`` of a
    controller of the form ``tau = RNEA_c(q_c, v_c, a_cmd) - tau_stop`` (computed torque:
    ``Kq = diag(kp)``, ``Kv = diag(kd)``, feed-forward; seed 001's exact consensus:
    ``Kq = T^-1 F T``, ``Kv = alpha T^-1 F T``, none), (2, 2) each."""

    kq: np.ndarray
    kv: np.ndarray
    feedforward: bool


class SwingLegControl(ForceLayer):
    """A controller of :mod:`swingleg_pin.control` acting on the biped's hip and swing knee
    (module docstring): its torque from the controller object itself, its exact Jacobian
    from the law's form (:class:`CommandGains`)."""

    name = "swing_control"

    def __init__(self, law: Callable[[np.ndarray, np.ndarray, tuple], np.ndarray],
                 leg: Leg, gains: CommandGains, reference: PhaseReference,
                 torque_limit: float | None = None) -> None:  # fmt: skip
        self.law = law
        self.leg = leg
        self.gains = gains
        self.reference = reference
        self.torque_limit = torque_limit
        self._data = leg.model.createData()
        self._last: tuple[bytes, tuple, np.ndarray] | None = None
        self.time = 0.0  # s from the step's start: a time clock's targets

    def set_time(self, t: float) -> None:
        """The time (s from the step's start) of the next evaluations (the stance flow's
        clock; the phase clock's targets ignore it)."""
        self.time = float(t)

    def targets(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, ...]:
        """The brain's ``(q_d, v_d, a_d)`` and their derivatives along the phase
        (:meth:`PhaseReference.desired`) at the plant's ``(q, v)`` and the layer's time."""
        if self.reference.clock == "time":
            return self.reference.at_time(self.time)
        return self.reference.desired(float(q[0]), float(v[0]))

    def _evaluate(self, q: np.ndarray, v: np.ndarray) -> tuple[tuple, np.ndarray]:
        """The targets and the limited torque at ``(q, v)`` (and the time), kept for the last
        state (the integrator asks for the torque, its Jacobian and the powers at the same
        state)."""
        key = q.tobytes() + v.tobytes() + np.float64(self.time).tobytes()
        last = self._last
        if last is not None and last[0] == key:
            return last[1], last[2]
        desired = self.targets(q, v)
        tau = np.array(self.law(TO_SWING @ q, TO_SWING @ v, desired[:3]), dtype=float)
        if self.torque_limit is not None:
            np.clip(tau, -self.torque_limit, self.torque_limit, out=tau)
        self._last = (key, desired, tau)
        return desired, tau

    def swing_torque(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The controller's ``(tau_hip, tau_knee)`` (N m) at the plant's ``(q, v)`` (3,),
        limits applied."""
        return self._evaluate(q, v)[1]

    def add_torque(self, q: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
        tau = self.swing_torque(q, v)
        out[1] += tau[0]
        out[2] += tau[1]

    def _rows(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The torque (2,) and the hip's and knee's rows of ``dQ/dq``, ``dQ/dv`` (2, 3)."""
        leg, g = self.leg, self.gains
        qc = np.array([q[0] + q[1], q[2]])
        vc = np.array([v[0] + v[1], v[2]])
        desired, tau = self._evaluate(q, v)
        qd, vd, ad, dqd, dvd_dt, dvd_dw, dad_dt, dad_dw = desired
        a_cmd = g.kq @ (qd - qc) + g.kv @ (vd - vc)
        phase = g.kq @ dqd + g.kv @ dvd_dt
        rate = g.kv @ dvd_dw
        if g.feedforward:
            a_cmd += ad
            phase += dad_dt
            rate += dad_dw
        dtau_dq, dtau_dv, M = pin.computeRNEADerivatives(leg.model, self._data, qc, vc, a_cmd)
        M = M.copy()
        M[1, 0] = M[0, 1]  # Pinocchio fills the upper triangle
        jq = dtau_dq - M @ g.kq
        jv = dtau_dv - M @ g.kv
        for layer in leg.layers:
            lq, lv = layer.jacobians(qc, vc)
            jq -= lq
            jv -= lv
        # q_c = (theta1 + theta2, theta3); the targets move with theta1 and theta1'
        dq = np.empty((2, 3))
        dv = np.empty((2, 3))
        dq[:, 1:] = jq
        dv[:, 1:] = jv
        dq[:, 0] = jq[:, 0] + M @ phase
        dv[:, 0] = jv[:, 0] + M @ rate
        if self.torque_limit is not None:
            clipped = np.abs(tau) >= self.torque_limit
            dq[clipped] = 0.0
            dv[clipped] = 0.0
        return tau, dq, dv

    def jacobians(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(dQ/dq, dQ/dv)`` (3, 3), exact (module docstring); a clipped torque's rows 0."""
        _, dq, dv = self._rows(q, v)
        return TO_PLANT @ dq, TO_PLANT @ dv

    def add_torque_and_linearize(
        self, q: np.ndarray, v: np.ndarray, out: np.ndarray
    ) -> JacobianEntries:
        tau, dq, dv = self._rows(q, v)
        out[1] += tau[0]
        out[2] += tau[1]
        a, b = dq.tolist(), dv.tolist()
        return ((1, 0, a[0][0], b[0][0]), (1, 1, a[0][1], b[0][1]), (1, 2, a[0][2], b[0][2]),
                (2, 0, a[1][0], b[1][0]), (2, 1, a[1][1], b[1][1]), (2, 2, a[1][2], b[1][2]))


def controller_layer(p: BipedParameters, slope: float,
                     reference: PhaseReference) -> SwingLegControl | None:  # fmt: skip
    """The biped's controller as a layer (None for ``passive``): the controller object of
    :mod:`swingleg_pin.control` on the swing leg's model, and its command's gains."""
    if p.controller == "passive":
        return None
    leg = swing_leg(p, slope, p.compensate_impact)
    if p.controller == "computed-torque":
        gains = TrackingGains.from_frequency(2, p.natural_frequency, p.damping_ratio)
        unused = JointReference(constant_spline(np.zeros(2), 0.0, 1.0), np.zeros(2),
                                ("psi_t", "theta3"), 1.0)  # fmt: skip
        ct = ComputedTorque(leg, unused, gains, compensate_impact=p.compensate_impact)

        def law(qc: np.ndarray, vc: np.ndarray, desired: tuple) -> np.ndarray:
            return ct.unsaturated_torque(0.0, qc, vc, desired)

        command = CommandGains(np.diag(gains.kp), np.diag(gains.kd), True)
        return SwingLegControl(law, leg, command, reference, p.torque_limit)
    names = ("theta_thigh", "theta_shank")
    agents = AgentMap(np.array([[1.0, 0.0], [1.0, 1.0]]), np.zeros(2), names)
    F = make_graph(p.graph, agents.names).grounded(p.beta)
    target = _HeldTarget()
    cc = ConsensusController(leg, F, p.alpha, target, mode="exact", agents=agents)
    T = agents.T

    def consensus(qc: np.ndarray, vc: np.ndarray, desired: tuple) -> np.ndarray:
        target.value = (T @ desired[0] + agents.c, T @ desired[1])
        return cc(0.0, qc, vc)

    kq = np.linalg.solve(T, F @ T)
    return SwingLegControl(consensus, leg, CommandGains(kq, p.alpha * kq, False), reference,
                           p.torque_limit)  # fmt: skip


class BipedWalker(KneeStopWalker):
    """The actuated kneed biped (module docstring; a
    :class:`~swingleg_pin.walking.walker.Walker`): the knee-stop walker with its controller
    as a layer and, with a push-off, Kuo's impulse before each heel strike."""

    parameters: Any

    def __init__(self, parameters: BipedParameters, slope: float,
                 layers: Sequence[ForceLayer] = (),
                 tolerance: tuple[float, float] = (RTOL, ATOL),
                 reference: PhaseReference | None = None) -> None:  # fmt: skip
        p = parameters
        self.reference = reference or brain_reference(p)
        self.control = controller_layer(p, slope, self.reference)
        super().__init__(p, slope, layers, tolerance)
        self.stance_knee = StanceKnee(p.legs(), self.slope, self.leg)

    def own_layers(self) -> tuple[ForceLayer, ...]:
        """The controller's layer (none when passive)."""
        return (self.control,) if self.control is not None else ()

    def stance_guards(self) -> tuple[Guard, ...]:
        """The stance knee's buckling where the stop alone holds it (``stance_knee =
        "stop"``)."""
        if self.parameters.stance_knee == "stop":
            return (self.stance_knee.guard(),)
        return ()

    def step(self, x0: np.ndarray, max_time: float = 10.0, variational: bool = False,
             dense: bool = False) -> StepResult:  # fmt: skip
        """The knee-stop walker's step; held by the stop alone, a stance knee that needs a
        torque against flexion already at ``x0`` buckles there (``stance_knee_buckled``)."""
        if self.parameters.stance_knee == "stop" and self.stance_knee.holding_torque(x0) > 0:
            x = np.array(x0, dtype=float)
            return StepResult(BUCKLED, 0.0, x, None, None, np.zeros(1), x[None, :])
        return super().step(x0, max_time, variational, dense)

    def clock(self) -> Callable[[float], None] | None:
        """The controller's :meth:`SwingLegControl.set_time` on the time clock."""
        if self.control is not None and self.reference.clock == "time":
            return self.control.set_time
        return None

    def step_batch(self, X0: np.ndarray, max_time: float = 10.0, threads: int = 1,
                   rtol: float = 1e-9, atol: float = 1e-11) -> Any:  # fmt: skip
        """The knee-stop walker's batched step; refused on the time clock (the batched flow
        has no clock)."""
        if self.clock() is not None:
            raise InvalidParameterError(
                "the batched step (basins) of a biped needs --clock phase: its targets in "
                "time need the stance flow's clock"
            )
        if self.parameters.stance_knee == "stop":
            raise InvalidParameterError(
                "the batched step (basins) of a biped needs --stance-knee controller: it does "
                "not watch the stop's hold on the stance knee"
            )
        return super().step_batch(X0, max_time, threads, rtol, atol)

    def starting_guesses(self) -> list[np.ndarray]:
        """The brain's gait first (the passive gait the targets came from) or, for a gait
        reference, the heel strike of its last pose (the swing leg on the targets and their
        rates at the reference's stance rate), then the kneed walkers' first guesses."""
        own = [] if self.reference.gait is None else [np.array(self.reference.gait)]
        if self.reference.heel_strike is not None:
            theta1, rate = self.reference.heel_strike
            if self.reference.clock == "time":  # heel strike after the swing's time
                swing_s = 2.0 * theta1 / rate
                qd, vd = self.reference.at_time(swing_s)[:2]
            else:
                qd, vd = self.reference.desired(theta1, rate)[:2]
            x_minus = np.array([theta1, qd[0] - theta1, qd[1], rate, vd[0] - rate, vd[1]])
            own.append(self.selection @ self.heel(x_minus).x_plus)
        return own + super().starting_guesses()[:BIPED_GUESSES]

    def report(self, z: np.ndarray) -> dict[str, Any]:
        """:func:`actuation_report` of the gait at ``z``, as the summary's ``actuation``."""
        return {"actuation": actuation_report(self, z)}

    def coarse(self) -> BipedWalker:
        """The same biped integrated at rtol 1e-8 (the stiff stop makes a step at full
        accuracy cost a second; Newton's first iterations need not pay it)."""
        return BipedWalker(self.parameters, self.slope, self.layers, COARSE_TOLERANCE,
                           self.reference)  # fmt: skip

    def on_slope(self, slope: float) -> BipedWalker:
        """The same biped (and brain's targets) on ``slope`` (rad)."""
        return BipedWalker(self.parameters, slope, self.layers, self.tolerance, self.reference)

    def integrand(self) -> tuple[tuple[str, ...], Callable[[np.ndarray, np.ndarray], Any]]:
        """The stop's dissipation and, with a controller, the actuators' net and positive
        power (W) and the squared torques (N^2 m^2; the RMS torques' integrals), the torque
        evaluated once."""
        names, passive = super().integrand()
        control = self.control
        if control is None:
            return names, passive
        stop = self.stop

        def integrand(q: np.ndarray, v: np.ndarray) -> tuple[float, ...]:
            # Python floats: a wild trial state's huge torque overflows to inf, no warning
            t_hip, t_knee = control.swing_torque(q, v).tolist()
            hip, knee = t_hip * float(v[1]), t_knee * float(v[2])
            return (stop.dissipated_power(q, v), hip + knee, max(hip, 0.0) + max(knee, 0.0),
                    t_hip * t_hip, t_knee * t_knee)  # fmt: skip

        return (*names, "actuators_net", "actuators", "hip_torque_squared",
                "knee_torque_squared"), integrand  # fmt: skip

    def step_energies(
        self, values: dict[str, float]
    ) -> tuple[dict[str, float], dict[str, float]]:
        """``work``: ``actuators`` (their positive work, J); ``energy_lost``: ``knee_stop`` and
        ``actuators_absorbed`` (their negative work, J)."""
        lost = {"knee_stop": values["knee_stop"]}
        if "actuators" not in values:
            return {}, lost
        # the actuators' negative work, as a loss: positive work - net work
        lost["actuators_absorbed"] = values["actuators"] - values["actuators_net"]
        return {"actuators": values["actuators"]}, lost

    def before_heel_strike(
        self, q: np.ndarray, v: np.ndarray, dq: np.ndarray | None, dv: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray | None, float]:
        """Kuo's push-off along the trailing leg (coordinate 4 of the impact model)."""
        p = self.parameters
        if p.push_off == 0.0:
            return v, dv, 0.0
        impulse = p.push_off * p.hip_mass * math.sqrt(p.gravity * p.leg_length)
        return push_off(self.impulse, q, v, dq, dv, impulse, 4)


def actuation_samples(walker: BipedWalker, z: np.ndarray) -> dict[str, np.ndarray]:
    """One step from the section state ``z``, densely sampled (every 2 ms and at the heel
    strike): ``t`` (s), ``theta1`` (rad), the swing leg's ``q_swing`` and the brain's
    ``q_target`` ``(psi_t, theta3)`` (rad, (m, 2)), the controller's ``tau`` (N m, (m, 2);
    zeros when passive), the knee stop's ``stop_torque`` (N m) and ``penetration`` (rad)."""
    return _samples_of(walker, _dense_step(walker, z))


def _dense_step(walker: BipedWalker, z: np.ndarray) -> StepResult:
    return walker.step(walker.embedding @ np.asarray(z, dtype=float), dense=True)


def _samples_of(walker: BipedWalker, step: StepResult) -> dict[str, np.ndarray]:
    """:func:`actuation_samples` of a densely sampled step."""
    t, x = step.t, step.x
    q, v = x[:, :3], x[:, 3:]
    ref = walker.reference
    if ref.clock == "time":
        targets = np.array([ref.at_time(float(ti))[0] for ti in t])
    else:
        targets = np.array([ref.desired(float(a), 0.0)[0] for a in q[:, 0]])
    control = walker.control
    tau = np.zeros((t.size, 2))
    holding = np.zeros(t.size)
    for i, (ti, xi) in enumerate(zip(t, x, strict=True)):
        if control is not None:  # the time once a sample: the torque and the hold share it
            control.set_time(float(ti))
            tau[i] = control.swing_torque(xi[:3], xi[3:])
        holding[i] = walker.stance_knee.holding_torque(xi)
    stop = walker.stop
    stop_torque = np.array([stop.stop_torque(qi, vi) for qi, vi in zip(q, v, strict=True)])
    penetration = np.array([stop.penetration(qi, vi)[0] for qi, vi in zip(q, v, strict=True)])
    return {"t": t, "theta1": q[:, 0], "q_swing": q[:, :3] @ TO_SWING.T, "q_target": targets,
            "tau": tau, "stop_torque": stop_torque, "penetration": penetration,
            "stance_knee_torque": holding}  # fmt: skip


def actuation_report(walker: BipedWalker, z: np.ndarray) -> dict[str, Any]:
    """The summary's ``actuation`` section of the gait at ``z`` (docs/metrics.md): the
    controller, cadence, the joints' peak and RMS torques, the knee stop's engagement."""
    step = _dense_step(walker, z)  # one step: its samples and its integrals
    s = _samples_of(walker, step)
    t, tau = s["t"], s["tau"]
    squares = [step.integrals.get(f"{j}_torque_squared", 0.0) for j in ("hip", "knee")]
    engaged = np.flatnonzero(s["penetration"] > 0.0)
    period = float(t[-1])
    return {
        "controller": walker.parameters.controller,
        "cadence_steps_per_min": 60.0 / period,
        "torque_peak_N_m": {"hip": float(np.abs(tau[:, 0]).max()),
                            "knee": float(np.abs(tau[:, 1]).max())},
        "torque_rms_N_m": {"hip": math.sqrt(squares[0] / step.time),
                           "knee": math.sqrt(squares[1] / step.time)},
        "knee_stop": {
            "engaged_at_s": float(t[engaged[0]]) if engaged.size else None,
            "peak_torque_N_m": float(np.abs(s["stop_torque"]).max()),
            "max_penetration_rad": float(max(s["penetration"].max(), 0.0)),
        },
        "stance_knee": stance_knee_report(s["stance_knee_torque"], t,
                                          walker.parameters.stance_knee),
        "samples": "peaks at 2 ms samples (engine.DENSE_SPACING_S) and the heel strike; RMS "
                   "from the torques' squares integrated with the step (the stance knee's: "
                   "the trapezoid rule over the samples)",
    }  # fmt: skip
