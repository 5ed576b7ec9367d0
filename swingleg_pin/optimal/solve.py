"""Solving a swing problem through the stiff knee stop: warm starts and continuation in r.

Measured on the fixed leg (40-44 knots of 10 ms, RK4, FDDP): a first rollout from
zero torque runs into the stop, and at the stop's own sharpness (r = 1e6 1/rad: the
smooth switch turns over 1e-6 rad) the least-effort swing, which grazes the stop,
often stalls. So :func:`solve_swing`

1. warm-starts from computed torque's states and torques (the reference at the
   knots and the inverse dynamics along it: a point close to feasible);
2. continues in the stop's sharpness ``r``: solves at a soft stop (``r_start``),
   then sharpens it by ``factor`` per stage up to the leg's own ``r``, each stage
   warm-started from the previous one (multiple shooting: its states and torques);
   a stage that does not converge so is retried from computed torque's warm start,
   then from the fallbacks (computed torque's torque averaged over each knot interval:
   where the stop engages inside an interval, the torque at its start leaves a gap of
   10-50 rad/s), and the best attempt (converged first, then lower cost) is kept;
3. keeps the line search's trial points out of overflow (the model rejects any
   point beyond its state bound: :mod:`swingleg_pin.optimal.dynamics`).

Every stage and attempt is reported (:class:`Stage`).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import crocoddyl
import numpy as np

from swingleg_pin.errors import InvalidParameterError, OptimalControlError
from swingleg_pin.leg import Leg
from swingleg_pin.models.leg_layers import with_knee_stop
from swingleg_pin.optimal.problems import SwingTask, shooting_problem
from swingleg_pin.optimal.setup import CostWeights, ProblemKind, SolverOptions

#: ``progress(stage, iteration, cost, stop_criterion, step)`` of each solver iteration.
Progress = Callable[[int, int, float, float, float], None]


@dataclass(frozen=True)
class Stage:
    """One solve of the continuation.

    Attributes:
        sharpness: the stop's r of this stage (1/rad; None: the leg has no stop).
        warm_start: ``"previous"`` (the previous stage's solution), ``"computed_torque"``
            or a fallback's name (``"computed_torque_mean"``: its torque averaged over each
            knot interval).
        iterations, cost, converged, solve_time_s: the solver's.
        kept: whether this attempt's solution was carried on.
    """

    sharpness: float | None
    warm_start: str
    iterations: int
    cost: float
    converged: bool
    solve_time_s: float
    kept: bool = False

    def as_dict(self) -> dict[str, object]:
        """Plain data for a summary."""
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class SwingSolution:
    """The solution of a swing problem.

    Attributes:
        leg: the leg of the last stage (the leg's own stop sharpness).
        task: the task solved; kind: the problem.
        xs: states at the knots, (N + 1, 2 nv); us: knot-held torques, (N, nv).
        cost, iterations (all stages), converged (the last stage's), solve_time_s.
        stages: every attempt, in order.
    """

    leg: Leg
    task: SwingTask
    kind: ProblemKind
    xs: np.ndarray
    us: np.ndarray
    cost: float
    iterations: int
    converged: bool
    solve_time_s: float
    stages: tuple[Stage, ...] = field(default_factory=tuple)

    @property
    def terminal_error(self) -> float:
        """``max |x_N - x_target|`` of the solver's trajectory (rad, rad/s, m, m/s)."""
        return float(np.max(np.abs(self.xs[-1] - np.asarray(self.task.x_target))))


class _IterationCallback(crocoddyl.CallbackAbstract):
    """Calls ``progress`` once per solver iteration."""

    def __init__(self, progress: Progress, stage: int) -> None:
        super().__init__()
        self._progress, self._stage = progress, stage

    def __call__(self, solver: crocoddyl.SolverAbstract) -> None:
        self._progress(self._stage, solver.iter, solver.cost, solver.stop, solver.stepLength)


def sharpness_schedule(final: float | None, options: SolverOptions) -> list[float | None]:
    """The stages' stop sharpness r (1/rad): ``r_start * factor^k`` below ``final``, then
    ``final``; ``[final]`` alone without continuation or stop."""
    if final is None or options.r_start is None or options.r_start >= final:
        return [final]
    n = math.ceil(math.log(final / options.r_start) / math.log(options.factor) - 1e-9)
    stages: list[float | None] = [options.r_start * options.factor**k for k in range(n)]
    return [*stages, final]


def with_sharpness(leg: Leg, sharpness: float | None) -> Leg:
    """``leg`` with its knee stop (and the limit stops that share its parameters) at ``r``
    (:func:`~swingleg_pin.models.leg_layers.with_knee_stop`)."""
    stop = leg.stop
    if stop is None or sharpness is None or sharpness == stop.params.sharpness:
        return leg
    return with_knee_stop(leg, dataclasses.replace(stop.params, sharpness=sharpness))


def _attempt(
    leg: Leg,
    task: SwingTask,
    kind: ProblemKind,
    weights: CostWeights,
    options: SolverOptions,
    warm: tuple[Sequence[np.ndarray], Sequence[np.ndarray]],
    callback: crocoddyl.CallbackAbstract | None,
) -> tuple[crocoddyl.SolverBoxFDDP, bool, float]:
    problem = shooting_problem(leg, task, kind, weights)
    solver = crocoddyl.SolverBoxFDDP(problem)
    solver.th_stop = options.threshold
    if callback is not None:
        solver.setCallbacks([callback])
    start = time.perf_counter()
    converged = solver.solve(
        [np.asarray(x) for x in warm[0]],
        [np.asarray(u) for u in warm[1]],
        options.max_iterations,
        False,
        options.regularization,
    )
    for node in [*problem.runningModels, problem.terminalModel]:
        failure = node.differential.failure
        if failure is not None:
            raise OptimalControlError(
                f"leg {leg.name!r}: the dynamics failed at a solver trial point: {failure}"
            ) from failure
    return solver, bool(converged), time.perf_counter() - start


def _better(
    a: tuple[crocoddyl.SolverBoxFDDP, bool], b: tuple[crocoddyl.SolverBoxFDDP, bool]
) -> bool:
    """Whether attempt ``a`` beats ``b``: converged first, then a lower (finite) cost."""
    (sa, ca), (sb, cb) = a, b
    if ca != cb:
        return ca
    cost_a = sa.cost if math.isfinite(sa.cost) else math.inf
    cost_b = sb.cost if math.isfinite(sb.cost) else math.inf
    return cost_a < cost_b


WarmStart = tuple[np.ndarray, np.ndarray]


def _checked_warm_start(task: SwingTask, nv: int, name: str, warm: WarmStart) -> WarmStart:
    xs, us = np.asarray(warm[0], float), np.asarray(warm[1], float)
    if xs.shape != (task.knots + 1, 2 * nv) or us.shape != (task.knots, nv):
        raise InvalidParameterError(
            f"warm start {name!r} must be xs ({task.knots + 1}, {2 * nv}) and us "
            f"({task.knots}, {nv}), got {xs.shape} and {us.shape}"
        )
    return xs, us


def solve_swing(
    leg: Leg,
    task: SwingTask,
    warm_start: WarmStart,
    kind: ProblemKind = "effort",
    weights: CostWeights | None = None,
    options: SolverOptions | None = None,
    progress: Progress | None = None,
    fallbacks: Sequence[tuple[str, WarmStart]] = (),
) -> SwingSolution:
    """Solve the task on ``leg`` by continuation in the stop's sharpness (module docstring).

    Args:
        leg: the leg at its own stop sharpness (the last stage's).
        task: the swing.
        warm_start: computed torque's ``(xs (N + 1, 2 nv), us (N, nv))``.
        kind, weights: the problem (:func:`~swingleg_pin.optimal.problems.shooting_problem`).
        options: the solver's.
        progress: called at every solver iteration.
        fallbacks: further named warm starts, tried in order at a stage whose other
            attempts did not converge.
    """
    weights = weights or CostWeights()
    options = options or SolverOptions()
    nv = leg.nv
    starts = [("computed_torque", _checked_warm_start(task, nv, "computed_torque", warm_start))]
    starts += [(name, _checked_warm_start(task, nv, name, w)) for name, w in fallbacks]
    named = [(name, (list(xs), list(us))) for name, (xs, us) in starts]
    final_r = None if leg.stop is None else leg.stop.params.sharpness
    stages: list[Stage] = []
    warm = named[0][1]
    total_iterations, total_time = 0, 0.0
    best: tuple[crocoddyl.SolverBoxFDDP, bool] | None = None
    stage_leg = leg
    for index, r in enumerate(sharpness_schedule(final_r, options)):
        stage_leg = with_sharpness(leg, r)
        callback = None if progress is None else _IterationCallback(progress, index)
        attempts = [("previous", warm)] + named if index else list(named)
        best = None
        records = []
        for name, start in attempts:
            solver, converged, elapsed = _attempt(
                stage_leg, task, kind, weights, options, start, callback
            )
            total_iterations += solver.iter
            total_time += elapsed
            records.append(Stage(r, name, int(solver.iter), float(solver.cost), converged, elapsed))
            if best is None or _better((solver, converged), best):
                best = (solver, converged)
                kept = len(records) - 1
            if converged:
                break
        assert best is not None
        records[kept] = dataclasses.replace(records[kept], kept=True)
        stages += records
        warm = (list(best[0].xs), list(best[0].us))
    assert best is not None
    solver, converged = best
    return SwingSolution(
        stage_leg,
        task,
        kind,
        np.array(solver.xs),
        np.array(solver.us),
        float(solver.cost),
        total_iterations,
        converged,
        total_time,
        tuple(stages),
    )
