"""The stance knee of the knee-stop walkers: the torque that holds it straight, and who gives it.

The knee-stop walker and the biped take the stance leg as rigid, its knee straight (as McGeer
1990 and Hsu Chen 2007 lock it). Something has to hold it: the torque it takes is the stance
knee's generalized force in a model that has the joint, the **four-link chain** (stance shank
up from the foot, the stance knee, the stance thigh with the hip mass, the swing thigh and
shank: :func:`stance_knee_urdf`), from Pinocchio's RNEA at the rigid model's state and
accelerations with the stance knee's angle, rate and acceleration zero. The chain's other
forces are then the rigid model's own: none at the ankle (to round-off: a test), the layers'
at the hip and the swing knee.

Sign (:func:`holding_torque`): **positive resists flexion**, the load would buckle the knee
(its hip-side link pushed toward hyperextension holds it), **negative resists hyperextension**:
the knee stop's push. A stop only pushes, so it holds the stance knee only while the torque is
<= 0; the biped's ``stance_knee`` option says who holds it:

- ``"controller"`` (default): a stance-knee actuator holding the knee straight (the rigid limit
  of a stiff position loop: it does no work, the knee does not move); its torque is reported;
- ``"stop"``: the knee stop alone: the step ends as ``stance_knee_buckled`` where the torque
  turns positive (a fall).
"""

from __future__ import annotations

import math
from typing import Final, Literal

import numpy as np
import pinocchio as pin

from swingleg_pin.leg import Leg
from swingleg_pin.walking.engine import Guard
from swingleg_pin.walking.kneed import KneedParameters
from swingleg_pin.walking.models import _inertial, revolute_joint, with_slope_gravity

#: Who holds the stance knee straight (module docstring).
STANCE_KNEE_HOLDERS = ("controller", "stop")
#: The outcome of a step whose stance knee the stop cannot hold.
BUCKLED: Final[Literal["stance_knee_buckled"]] = "stance_knee_buckled"


def stance_knee_urdf(p: KneedParameters) -> str:
    """The four-link chain with the stance knee a joint (module docstring); joints ``stance``,
    ``stance_knee``, ``hip``, ``knee``: the stance knee's angle is the thigh's rotation from
    the shank (0 straight; the rigid model's state with it 0 is this chain's)."""
    shank = [(p.shank_mass, p.shank_length - p.shank_com)]
    thigh = [(p.thigh_mass, p.thigh_length - p.thigh_com), (p.hip_mass, p.thigh_length)]
    return f"""<?xml version="1.0"?>
<robot name="kneed_walker_stance_knee">
  <link name="slope"/>
  <link name="stance_shank">{_inertial(shank, 1.0, p.shank_inertia)}</link>
  <link name="stance_thigh">{_inertial(thigh, 1.0, p.thigh_inertia)}</link>
  <link name="swing_thigh">{_inertial([(p.thigh_mass, p.thigh_com)], -1.0, p.thigh_inertia)}</link>
  <link name="swing_shank">{_inertial([(p.shank_mass, p.shank_com)], -1.0, p.shank_inertia)}</link>
  {revolute_joint("stance", "slope", "stance_shank", 0.0)}
  {revolute_joint("stance_knee", "stance_shank", "stance_thigh", p.shank_length)}
  {revolute_joint("hip", "stance_thigh", "swing_thigh", p.thigh_length)}
  {revolute_joint("knee", "swing_thigh", "swing_shank", -p.thigh_length)}
</robot>
"""


class StanceKnee:
    """The stance knee's holding torque of a walker whose rigid stance model is ``leg`` (its
    layers included: their torques set the accelerations), legs ``p`` on ``slope`` (rad)."""

    def __init__(self, p: KneedParameters, slope: float, leg: Leg) -> None:
        model = pin.buildModelFromXML(stance_knee_urdf(p))
        self.model = with_slope_gravity(model, p.gravity, slope)
        self.data = self.model.createData()
        self.leg = leg
        self._tau = np.zeros(3)

    def generalized_forces(self, x: np.ndarray) -> np.ndarray:
        """The chain's generalized forces (ankle, stance knee, hip, swing knee; N m, (4,)) that
        give the rigid model's motion at its state ``x`` (6,)."""
        q, v = x[:3], x[3:6]
        a = self.leg.forward_dynamics(q, v, self._tau)
        return pin.rnea(self.model, self.data, np.array([q[0], 0.0, q[1], q[2]]),
                        np.array([v[0], 0.0, v[1], v[2]]),
                        np.array([a[0], 0.0, a[1], a[2]]))  # fmt: skip

    def holding_torque(self, x: np.ndarray) -> float:
        """The torque (N m) holding the stance knee straight at ``x``: > 0 resists flexion,
        < 0 hyperextension (module docstring)."""
        return float(self.generalized_forces(x)[1])

    def guard(self) -> Guard:
        """The knee stop's failure to hold: the holding torque turning positive
        (``-holding_torque`` crossing zero downward)."""

        def values(X: np.ndarray) -> np.ndarray:
            return np.array([-self.holding_torque(x) for x in X])

        return Guard(BUCKLED, values, lambda x: -self.holding_torque(x), -1.0)


def stance_knee_report(torques: np.ndarray, t: np.ndarray, held_by: str) -> dict[str, object]:
    """The actuation summary's ``stance_knee`` of one step's holding torques ``torques`` (N m)
    at times ``t`` (s): ``held_by``, ``torque_peak_N_m`` (the largest absolute torque),
    ``torque_rms_N_m`` (the trapezoid rule over the samples), ``flexion_resisting_peak_N_m``
    (the largest positive torque, 0 if none: what a stop cannot give) and ``stop_could_hold``
    (no positive torque in the step)."""
    torques = np.asarray(torques, dtype=float)
    t = np.asarray(t, dtype=float)
    span = float(t[-1] - t[0])
    squares = float(np.trapezoid(torques * torques, t)) if t.size > 1 else 0.0
    return {
        "held_by": held_by,
        "torque_peak_N_m": float(np.abs(torques).max()),
        "torque_rms_N_m": math.sqrt(squares / span) if span > 0 else float(abs(torques[0])),
        "flexion_resisting_peak_N_m": float(max(torques.max(), 0.0)),
        "stop_could_hold": bool(torques.max() <= 0.0),
    }
