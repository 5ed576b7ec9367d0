"""Shooting problems of the swing: least effort and tracking, on RK4 knots.

A :class:`SwingTask` says what to solve: start and target states, the swing's
duration and knots, the reference (for tracking) and the torque limits. The
problems are Crocoddyl shooting problems of
:func:`~swingleg_pin.optimal.dynamics.differential_model` nodes integrated with
``IntegratedActionModelRK`` (RK4), the torque held over each
knot interval:

- ``effort``: running cost ``sum_i tau_i^2`` (so the cost is the effort
  ``integral of sum tau^2 dt`` to RK4's accuracy), terminal cost
  ``terminal_weight/2 |x_N - x_target|^2`` (a heavy terminal cost: Crocoddyl's FDDP
  solvers take no equality constraints);
- ``track``: running cost ``1/2 (w_q |q - q_ref(t)|^2 + w_v |v - v_ref(t)|^2) + w_tau sum tau^2``,
  terminal cost the same state term at the reference's end (tracking the reference, not
  forcing its end state: the measured gait's end is where the reference is).

Torque limits are the nodes' ``u_lb``/``u_ub`` (``SolverBoxFDDP`` keeps to them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import crocoddyl
import numpy as np

from swingleg_pin.errors import InfeasibleProblemError, InvalidParameterError
from swingleg_pin.leg import Leg
from swingleg_pin.optimal.dynamics import differential_model
from swingleg_pin.optimal.setup import CostWeights, ProblemKind
from swingleg_pin.reference.gait import JointReference
from swingleg_pin.validation import positive


@dataclass(frozen=True)
class SwingTask:
    """One swing to solve for.

    Attributes:
        x0: start state ``(q, v)``, (2 nv,).
        x_target: target state at the end, (2 nv,).
        duration: swing time (s).
        knots: number of knot intervals (the torque is held over each).
        reference: desired motion over ``[0, duration]`` (the track problem's, and the
            warm start's); ``None`` for a swing without one.
        torque_limit: symmetric limits per coordinate (N m, N), (nv,), or None.
    """

    x0: np.ndarray
    x_target: np.ndarray
    duration: float
    knots: int
    reference: JointReference | None = None
    torque_limit: np.ndarray | None = None

    def __post_init__(self) -> None:
        positive(self.duration, "swing duration (s)")
        if int(self.knots) != self.knots or self.knots < 1:
            raise InvalidParameterError(f"knots must be a whole number >= 1, got {self.knots!r}")
        for name in ("x0", "x_target"):
            x = np.asarray(getattr(self, name), dtype=float)
            if not np.isfinite(x).all():
                raise InvalidParameterError(f"swing {name} is not finite: {x}")

    @property
    def dt(self) -> float:
        """Knot spacing (s)."""
        return self.duration / self.knots

    @property
    def times(self) -> np.ndarray:
        """Knot times (s), (knots + 1,)."""
        return np.linspace(0.0, self.duration, self.knots + 1)


def holding_torque(leg: Leg, q: np.ndarray) -> np.ndarray:
    """The torque that holds configuration ``q`` at rest against gravity and the layers, (nv,)."""
    return leg.nonlinear_effects(q, np.zeros(leg.nv))


def check_reachable(leg: Leg, task: SwingTask) -> None:
    """Refuse, before solving, a swing whose torque limit cannot hold its start or end
    state against gravity (:class:`InfeasibleProblemError`, naming the state and joint)."""
    if task.torque_limit is None:
        return
    nv = leg.nv
    for what, x in (("start (toe-off)", task.x0), ("end (heel-strike)", task.x_target)):
        hold = holding_torque(leg, np.asarray(x[:nv], dtype=float))
        for i, name in enumerate(leg.joints.names):
            if abs(hold[i]) > task.torque_limit[i]:
                raise InfeasibleProblemError(
                    f"torque limit {task.torque_limit[i]:.6g} cannot hold the {what} state "
                    f"against gravity: {name} needs {abs(hold[i]):.6g} "
                    f"({'N' if i in (leg.joints.hip_x, leg.joints.hip_z) else 'N m'})"
                )


def _state_cost(
    state: crocoddyl.StateVector, target: np.ndarray, nu: int
) -> crocoddyl.CostModelResidual:
    return crocoddyl.CostModelResidual(state, crocoddyl.ResidualModelState(state, target, nu))


def _tracking_cost(
    state: crocoddyl.StateVector, target: np.ndarray, nu: int, weights: CostWeights
) -> crocoddyl.CostModelResidual:
    nv = state.nv
    w = np.concatenate([np.full(nv, weights.tracking), np.full(nv, weights.tracking_velocity)])
    residual = crocoddyl.ResidualModelState(state, target, nu)
    return crocoddyl.CostModelResidual(state, crocoddyl.ActivationModelWeightedQuad(w), residual)


def _effort_cost(state: crocoddyl.StateVector, nu: int) -> crocoddyl.CostModelResidual:
    return crocoddyl.CostModelResidual(state, crocoddyl.ResidualModelControl(state, nu))


def shooting_problem(
    leg: Leg,
    task: SwingTask,
    kind: ProblemKind = "effort",
    weights: CostWeights | None = None,
) -> crocoddyl.ShootingProblem:
    """The task's shooting problem on ``leg`` (its layers included): ``kind`` ``"effort"`` or
    ``"track"`` (see the module docstring)."""
    if kind not in ("effort", "track"):
        raise InvalidParameterError(f"problem kind must be 'effort' or 'track', got {kind!r}")
    weights = weights or CostWeights()
    nv = leg.nv
    state = crocoddyl.StateVector(2 * nv)
    dt = task.dt
    if kind == "track":
        if task.reference is None:
            raise InvalidParameterError("the track problem needs the task's reference")
        q_ref, v_ref, _ = task.reference.sample(task.times)
        x_ref = np.hstack([q_ref, v_ref])
    nodes = []
    for k in range(task.knots):
        costs = crocoddyl.CostModelSum(state, nv)
        if kind == "effort":
            # residual u, activation 1/2 |r|^2, weight 2: the running cost sum tau^2
            costs.addCost("effort", _effort_cost(state, nv), 2.0)
        else:
            costs.addCost("effort", _effort_cost(state, nv), 2.0 * weights.effort)
            costs.addCost("tracking", _tracking_cost(state, x_ref[k], nv, weights), 1.0)
        dam = differential_model(leg, costs)
        if task.torque_limit is not None:
            dam.u_lb = -task.torque_limit
            dam.u_ub = task.torque_limit.copy()
        nodes.append(crocoddyl.IntegratedActionModelRK(dam, crocoddyl.RKType.four, dt))
    terminal_costs = crocoddyl.CostModelSum(state, nv)
    if kind == "effort":
        terminal = _state_cost(state, np.asarray(task.x_target, float), nv)
        terminal_costs.addCost("terminal", terminal, weights.terminal)
    else:
        terminal_costs.addCost("tracking", _tracking_cost(state, x_ref[-1], nv, weights), 1.0)
    terminal = crocoddyl.IntegratedActionModelRK(
        differential_model(leg, terminal_costs), crocoddyl.RKType.four, 0.0
    )
    return crocoddyl.ShootingProblem(np.asarray(task.x0, dtype=float), nodes, terminal)


def effort(torques: np.ndarray, dt: float) -> float:
    """``integral of sum tau^2 dt`` of knot-held torques (N, nv) over spacing ``dt``
    (N^2 m^2 s for revolute coordinates)."""
    return float(np.sum(np.asarray(torques) ** 2) * dt)


def knots_for(duration: float, spacing: float) -> int:
    """The number of knot intervals closest to ``spacing`` (s) over ``duration`` (s), >= 1."""
    return max(1, int(math.floor(duration / spacing + 0.5)))
