"""Limit cycles of a passive walker: fixed points of the (k-fold) step map, their
multipliers, and continuation in slope with the stability boundary.

Newton on ``P^k(z) - z = 0`` with the exact Jacobian of :func:`~swingleg_pin.walking.step.step_map`
(the chain rule over the k steps); converged when ``|P^k(z) - z|_inf < NEWTON_TOL`` (the
stance phase is integrated at rtol 1e-11, so the residual floors near 1e-11). Several
starting guesses; the distinct gaits found (their section states more than 1e-6 apart) are
all reported, the stable one (every multiplier inside the unit circle) first.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np

from swingleg_pin.errors import SwingLegError
from swingleg_pin.walking.walker import MapValue, StepResult, Walker, section_state
from swingleg_pin.walking.walker import step_map as _step_map
from swingleg_pin.walking.walkers import Parameters, models_for

Models = Walker

__all__ = ["Models", "Parameters", "models_for", "one_step", "section_state", "step_map"]


def step_map(models: Walker, z: np.ndarray, jacobian: bool = False) -> MapValue:
    """The step map of any walker (:func:`swingleg_pin.walking.walker.step_map`)."""
    return _step_map(models, z, jacobian)


def one_step(models: Walker, x: np.ndarray, max_time: float, dense: bool = False) -> StepResult:
    """One step from the full state ``x`` just after heel strike (``dense``: with the
    stance phases' samples)."""
    return models.step(x, max_time, dense=dense)


#: Newton's convergence tolerance on the map residual (rad, rad/s).
NEWTON_TOL = 1e-9
#: Newton's tolerance on a walker's coarse copy (:meth:`Walker.coarse`), before polishing.
COARSE_NEWTON_TOL = 1e-7
#: Newton iterations per starting guess.
NEWTON_ITERATIONS = 25
#: A fixed point with a smaller half inter-leg angle (rad) is standing still, not a gait
#: (a hip spring makes the legs-together rest state a fixed point of the map).
MIN_HALF_ANGLE = 1e-6
#: A parameter continuation's fixed point this far (max norm, rad and rad/s) from the last
#: gait is on another branch.
BRANCH_JUMP = 0.1
#: Gaits closer than this (rad, rad/s) are the same.
DISTINCT = 1e-6

CONVENTION = (
    "Poincare section just after heel strike; z = (theta1, theta1', theta2') of the stance "
    "model: theta1 the stance leg's angle from the slope normal (rad, positive = hip ahead "
    "of the stance foot, downhill), theta2 the swing leg's angle relative to the stance leg "
    "(rad; theta2 = -2 theta1 on the section); rates in rad/s; slope frame x downhill, z "
    "normal; Garcia et al. 1998's theta = -theta1, phi = theta2"
)


@dataclass
class Cycle:
    """A period-k gait: its section state, steps, multipliers and timing."""

    z: np.ndarray
    period: int
    step_periods_s: list[float]
    multipliers: np.ndarray
    map_residual: float
    solve_time_s: float
    steps: list[MapValue] = field(default_factory=list, repr=False)
    #: ``dP^k/dz`` (3, 3) at the fixed point.
    jacobian: np.ndarray | None = field(default=None, repr=False)

    @property
    def max_abs_multiplier(self) -> float:
        """The largest multiplier's modulus."""
        return float(np.max(np.abs(self.multipliers)))

    @property
    def stable(self) -> bool:
        """Every multiplier inside the unit circle."""
        return self.max_abs_multiplier < 1.0

    def half_interleg_angle(self) -> float:
        """Half the angle between the legs at heel strike (rad, positive)."""
        return float(abs(self.z[0]))

    def energy_per_step(self) -> tuple[dict[str, float], dict[str, float]]:
        """The work put in (J, by source) and the energy lost (J, by event), each the mean
        over the cycle's steps (:attr:`StepResult.work`, :attr:`StepResult.energy_lost`)."""
        work: dict[str, float] = {}
        lost: dict[str, float] = {}
        for st in self.steps:
            for total, part in ((work, st.step.work), (lost, st.step.energy_lost)):
                for key, value in part.items():
                    total[key] = total.get(key, 0.0) + float(value) / self.period
        return work, lost

    def travel(self, walker: Walker) -> float:
        """The distance the cycle's steps cover along the slope (m): each step's
        ``2 l sin(alpha)`` at its heel strike."""
        visited = [self.z] + [st.z_plus for st in self.steps[:-1] if st.z_plus is not None]
        length = walker.parameters.leg_length
        return float(sum(2.0 * length * math.sin(abs(float(z[0]))) for z in visited))

    def cost_of_transport(self, walker: Walker) -> float:
        """Mechanical cost of transport: the positive work put in over the cycle (push-off,
        actuators) over the walker's weight times the distance covered (dimensionless; 0
        for a passive walker, whose energy comes from the slope)."""
        work = sum(sum(st.step.work.values()) for st in self.steps)
        p = walker.parameters
        return float(work / (p.total_mass * p.gravity * self.travel(walker)))

    def as_dict(self, walker: Walker) -> dict[str, object]:
        """The summary's row (the issue's contract; docs/walking.md)."""
        alpha = self.half_interleg_angle()
        step_length = 2.0 * walker.parameters.leg_length * math.sin(alpha)
        period = float(sum(self.step_periods_s))
        x = section_state(walker, self.z)
        names = list(walker.state_names)
        work, lost = self.energy_per_step()
        return {
            "step_period_s": float(self.step_periods_s[0]) if self.period == 1 else period,
            "step_periods_s": [float(t) for t in self.step_periods_s],
            "half_interleg_angle_rad": alpha,
            "step_length_m": step_length,
            "speed_m_s": self.period * step_length / period,
            "multipliers": [[float(m.real), float(m.imag)] for m in self.multipliers],
            "max_abs_multiplier": self.max_abs_multiplier,
            "stable": self.stable,
            "work_per_step_J": work,
            "energy_lost_per_step_J": lost,
            "cost_of_transport": self.cost_of_transport(walker),
            "map_residual": self.map_residual,
            "solve_time_s": self.solve_time_s,
            "state_after_heel_strike": {
                "names": names,
                "values": [float(v) for v in x],
            },
            "convention": CONVENTION,
        }


def k_fold_map(models: Models, z: np.ndarray, k: int, jacobian: bool = True):
    """``(P^k(z), dP^k/dz, [steps])``; ``(None, None, steps)`` after a fall."""
    jac = np.eye(3)
    steps = []
    for _ in range(k):
        value = step_map(models, z, jacobian=jacobian)
        steps.append(value)
        if value.z_plus is None:
            return None, None, steps
        if jacobian:
            assert value.jacobian is not None
            jac = value.jacobian @ jac
        z = value.z_plus
    return z, jac, steps


def newton(models: Models, z0: np.ndarray, k: int = 1,
           jacobian_guess: np.ndarray | None = None,
           tolerance: float = NEWTON_TOL) -> Cycle | None:  # fmt: skip
    """A fixed point of ``P^k`` from ``z0`` by Newton, or None (a fall or no convergence):
    ``|P^k(z) - z|`` (max norm) below ``tolerance`` (rad, rad/s; the integration's own
    error, ~1e-12, bounds how far it can go).

    With ``jacobian_guess`` (a nearby gait's ``dP^k/dz``, as in a continuation) the first
    iterations are chord steps with it, on the map alone (a third of the cost); the
    fixed point is confirmed, and its multipliers taken, with the exact Jacobian there.
    """
    start = time.perf_counter()
    z = np.asarray(z0, dtype=float)
    chord = jacobian_guess
    for _ in range(NEWTON_ITERATIONS):
        try:
            zk, jac, steps = k_fold_map(models, z, k, jacobian=chord is None)
        except SwingLegError:  # a wild trial state (a non-finite acceleration): no gait here
            return None
        if zk is None:
            return None
        r = zk - z
        res = float(np.max(np.abs(r)))
        if chord is not None:
            if res < tolerance:  # converged on the chord: now the exact Jacobian
                chord = None
                continue
            jac = chord
        elif res < tolerance:
            assert jac is not None
            if abs(z[0]) < MIN_HALF_ANGLE:
                return None  # legs together at rest: standing, not a gait
            return Cycle(z, k, [s.step.time for s in steps], np.linalg.eigvals(jac), res,
                         time.perf_counter() - start, steps, jac)  # fmt: skip
        assert jac is not None
        try:
            dz = np.linalg.solve(jac - np.eye(3), r)
        except np.linalg.LinAlgError:
            return None
        # a damped step: no more than 0.1 rad (rad/s) at once
        scale = max(1.0, float(np.max(np.abs(dz))) / 0.1)
        if chord is not None and scale > 1.0:
            chord = None  # far off: the chord's Jacobian is no guide, go on with Newton's
        z = z - dz / scale
        if not np.all(np.isfinite(z)) or abs(z[0]) > 1.2 or z[0] >= 0.0:
            return None
    return None


def starting_guesses(walker: Walker) -> list[np.ndarray]:
    """Section states to start Newton from (each walker's own grid)."""
    return walker.starting_guesses()


def kicked_attractor(models: Models, one: Cycle, steps: int = 80) -> Iterator[np.ndarray]:
    """Period-k starting guesses from the period-1 gait ``one``, cheapest first: the gait
    kicked along the eigenvector of its multiplier nearest -1 (amplitudes 1e-3, 1e-2,
    3e-2, both signs), then, where the walker does not fall, each kick ``steps`` steps later
    (a stable period-k gait attracts it)."""
    jac = k_fold_map(models, one.z, 1)[1]
    if jac is None:
        return
    lam, vec = np.linalg.eig(jac)
    i = int(np.argmin(np.abs(lam + 1.0)))
    direction = np.real(vec[:, i])
    direction /= max(float(np.max(np.abs(direction))), 1e-300)
    kicks = [one.z + sign * amplitude * direction for amplitude in (1e-3, 1e-2, 3e-2)
             for sign in (1.0, -1.0)]  # fmt: skip
    yield from (z.copy() for z in kicks)
    for z in kicks:
        for _ in range(steps):
            nxt = step_map(models, z).z_plus
            if nxt is None:
                break
            z = nxt
        else:
            yield z


def attractor_guesses(models: Models, steps: int = 80) -> list[np.ndarray]:
    """:func:`kicked_attractor` of each period-1 gait found."""
    return [z for one in find_cycles(models, 1) for z in kicked_attractor(models, one, steps)]


def stable_period_k(models: Models, k: int, guesses: Iterable[np.ndarray]) -> Cycle | None:
    """The first stable period-k gait (not a period-1 gait repeated) that Newton reaches
    from ``guesses`` (tried lazily, in order), or None."""
    for z0 in guesses:
        cycle = newton(models, z0, k)
        if cycle is not None and cycle.stable and not _is_lower_period(models, cycle):
            return cycle
    return None


def find_gait(models: Models, z0: np.ndarray, k: int = 1,
              coarse: Models | None = None) -> Cycle | None:  # fmt: skip
    """A period-k gait from ``z0``: Newton on the walker's coarse copy
    (:meth:`~swingleg_pin.walking.walker.Walker.coarse`, ``coarse`` if given) to
    ``COARSE_NEWTON_TOL``, then on the walker itself (one step when the copy is itself)."""
    coarse = models.coarse() if coarse is None else coarse
    if coarse is not models:
        rough = newton(coarse, z0, k, tolerance=COARSE_NEWTON_TOL)
        if rough is None:
            return None
        z0 = rough.z
    return newton(models, z0, k)


def find_cycles(models: Models, k: int = 1, guesses: list[np.ndarray] | None = None) -> list[Cycle]:
    """Every distinct period-k gait found from the starting guesses (default
    :func:`starting_guesses`; for k > 1 also from :func:`attractor_guesses`), the stable
    ones first."""
    found: list[Cycle] = []
    starts = list(starting_guesses(models) if guesses is None else guesses)
    if k > 1:
        starts = attractor_guesses(models) + starts
    coarse = models.coarse()
    for z0 in starts:
        cycle = find_gait(models, z0, k, coarse)
        if cycle is None:
            continue
        if k > 1 and _is_lower_period(models, cycle):
            continue
        # a period-k gait visits k section states: the same gait from another of them
        visited = [cycle.z] + [st.z_plus for st in cycle.steps[:-1] if st.z_plus is not None]
        if all(min(float(np.max(np.abs(v - c.z))) for v in visited) > DISTINCT for c in found):
            found.append(cycle)
    found.sort(key=lambda c: (not c.stable, c.max_abs_multiplier))
    return found


def _is_lower_period(models: Models, cycle: Cycle) -> bool:
    """A period-k fixed point that is a period-1 gait repeated."""
    z1 = cycle.steps[0].z_plus
    return z1 is not None and float(np.max(np.abs(z1 - cycle.z))) < 1e-6


@dataclass(frozen=True)
class ContinuationPoint:
    """One slope of the continuation."""

    slope_rad: float
    cycle: Cycle | None


def continuation(walker: Walker, start: Cycle, slopes_rad: np.ndarray) -> list[ContinuationPoint]:
    """The period-1 gait followed over ``slopes_rad`` (natural-parameter continuation: each
    Newton starts from the polynomial through the last three points, or two, and takes its
    first steps with the last gait's Jacobian: :func:`newton`'s chord steps)."""
    points: list[ContinuationPoint] = []
    history: list[tuple[float, np.ndarray]] = []
    z, jac = start.z, start.jacobian
    for s in slopes_rad:
        guess = _extrapolate(history[-3:], float(s)) if len(history) >= 2 else z
        cycle = newton(walker.on_slope(float(s)), guess, jacobian_guess=jac)
        if cycle is None and len(history) >= 1:
            cycle = newton(walker.on_slope(float(s)), history[-1][1])
        points.append(ContinuationPoint(float(s), cycle))
        if cycle is None:
            break
        history.append((float(s), cycle.z))
        z, jac = cycle.z, cycle.jacobian
    return points


def _extrapolate(history: list[tuple[float, np.ndarray]], s: float) -> np.ndarray:
    """The Lagrange polynomial through ``history``'s ``(slope, z)`` points, at ``s``."""
    out = np.zeros_like(history[0][1])
    for i, (si, zi) in enumerate(history):
        weight = 1.0
        for j, (sj, _) in enumerate(history):
            if j != i:
                weight *= (s - sj) / (si - sj)
        out += weight * zi
    return out


#: Weight of the slope (rad) against the section state in the arclength norm.
SLOPE_WEIGHT = 10.0
#: Arclength steps and their size (in the weighted norm) when following a fold.
ARCLENGTH_STEPS, ARCLENGTH_STEP = 60, 0.004
#: Step of the map's slope derivative (rad, central differences).
SLOPE_FD_STEP = 1e-6


def _residual(walker: Walker, y: np.ndarray, jacobian: bool):
    """``F(z, slope) = P(z; slope) - z`` and, with ``jacobian``, ``[dP/dz - I, dP/dslope]``
    (3, 4; the slope's column by central differences)."""
    z, slope = y[:3], float(y[3])
    value = step_map(walker.on_slope(slope), z, jacobian)
    if value.z_plus is None:
        return None, None, value
    r = value.z_plus - z
    if not jacobian:
        return r, None, value
    assert value.jacobian is not None
    up = step_map(walker.on_slope(slope + SLOPE_FD_STEP), z).z_plus
    down = step_map(walker.on_slope(slope - SLOPE_FD_STEP), z).z_plus
    if up is None or down is None:
        return None, None, value
    d_slope = (up - down) / (2 * SLOPE_FD_STEP)
    return r, np.column_stack([value.jacobian - np.eye(3), d_slope]), value


def _tangent(jac: np.ndarray, previous: np.ndarray | None) -> np.ndarray:
    """The unit null vector of ``jac`` (3, 4) in the weighted norm, along ``previous``."""
    scale = np.array([1.0, 1.0, 1.0, SLOPE_WEIGHT])
    _, _, vt = np.linalg.svd(jac / scale)
    t = vt[-1] / scale
    t /= np.linalg.norm(t * scale)
    if previous is not None and t @ (previous * scale**2) < 0:
        t = -t
    return t


def _arclength_corrector(walker: Walker, y_pred: np.ndarray, t: np.ndarray):
    """Newton on ``F(y) = 0, t . (y - y_pred) = 0`` from ``y_pred``; ``(y, jac, value)`` or None."""
    y = y_pred.copy()
    scale2 = np.array([1.0, 1.0, 1.0, SLOPE_WEIGHT**2])
    for _ in range(NEWTON_ITERATIONS):
        try:
            r, jac, value = _residual(walker, y, True)
        except SwingLegError:
            return None
        if r is None or jac is None:
            return None
        g = float((t * scale2) @ (y - y_pred))
        if float(np.max(np.abs(r))) < NEWTON_TOL and abs(g) < 1e-12:
            return y, jac, value
        system = np.vstack([jac, t * scale2])
        try:
            y = y - np.linalg.solve(system, np.concatenate([r, [g]]))
        except np.linalg.LinAlgError:
            return None
    return None


def around_fold(
    walker: Walker, history: list[tuple[float, np.ndarray]], slopes_rad: np.ndarray
) -> dict[str, object] | None:
    """Follow the branch past the last continuation point by pseudo-arclength continuation:
    locate the fold (the slope's turning point) and come back on the other branch. Returns
    ``{slope_rad, half_interleg_angle_rad, multiplier, other_branch}`` (the other branch's
    gaits at the continuation slopes passed on the way back), or None (no fold found)."""
    (s0, z0), (s1, z1) = history[-2], history[-1]
    y = np.concatenate([z1, [s1]])
    previous = np.concatenate([z1 - z0, [s1 - s0]])
    direction = math.copysign(1.0, s1 - s0)
    fold = None
    path: list[tuple[np.ndarray, object]] = []
    for _ in range(ARCLENGTH_STEPS):
        try:
            r, jac, _ = _residual(walker, y, True)
        except SwingLegError:
            return None
        if jac is None:
            return None
        t = _tangent(jac, previous)
        done = _arclength_corrector(walker, y + ARCLENGTH_STEP * t, t)
        if done is None:
            return None
        y_new, jac_new, value = done
        if fold is None and (y_new[3] - y[3]) * direction < 0:
            # the slope turned back: the fold lies between y and y_new; take the extreme
            best = y if (y[3] - y_new[3]) * direction > 0 else y_new
            lam = np.linalg.eigvals(jac_new[:, :3] + np.eye(3))
            fold = {"slope_rad": float(best[3]),
                    "half_interleg_angle_rad": float(abs(best[0])),
                    "multiplier": [float(np.real(lam[np.argmin(np.abs(lam - 1))])),
                                   float(np.imag(lam[np.argmin(np.abs(lam - 1))]))]}  # fmt: skip
        path.append((y_new, value))
        previous, y = t, y_new
        if fold is not None and (y[3] - s0) * direction <= 0:
            break  # back past where the branch came from
    if fold is None:
        return None
    # the other branch at the continuation slopes between the fold and the start
    passed = [s for s in slopes_rad if (s - fold["slope_rad"]) * direction <= 0
              and (s - float(slopes_rad[0])) * direction >= 0]  # fmt: skip
    other = []
    lo = [pt for pt, _ in path]
    for s in passed:
        nearest = min(lo, key=lambda yy: abs(yy[3] - s))
        cycle = newton(walker.on_slope(float(s)), nearest[:3])
        if cycle is not None and cycle.half_interleg_angle() != 0:
            other.append({"slope_rad": float(s),
                          "half_interleg_angle_rad": cycle.half_interleg_angle(),
                          "step_period_s": cycle.step_periods_s[0],
                          "max_abs_multiplier": cycle.max_abs_multiplier,
                          "stable": cycle.stable})  # fmt: skip
    fold["other_branch"] = other
    return fold


def stability_boundary(
    walker: Walker, points: list[ContinuationPoint], tol: float = 1e-7
) -> dict[str, object] | None:
    """Where a multiplier of the continued gait leaves the unit circle: the slope (by
    bisection on ``max |lambda| = 1``), the kind (``"period-doubling"`` at -1, ``"fold"``
    at +1, ``"neimark-sacker"`` for a complex pair) and the multiplier there."""
    solved = [pt for pt in points if pt.cycle is not None]
    for a, b in zip(solved, solved[1:], strict=False):
        assert a.cycle is not None and b.cycle is not None
        if a.cycle.stable == b.cycle.stable:
            continue
        lo, hi = a, b
        while hi.slope_rad - lo.slope_rad > tol:
            mid = 0.5 * (lo.slope_rad + hi.slope_rad)
            assert lo.cycle is not None
            cycle = newton(walker.on_slope(mid), lo.cycle.z, jacobian_guess=lo.cycle.jacobian)
            if cycle is None:
                break
            pt = ContinuationPoint(mid, cycle)
            if cycle.stable == a.cycle.stable:
                lo = pt
            else:
                hi = pt
        assert hi.cycle is not None
        kind, lam = boundary_kind(hi.cycle)
        return {
            "slope_rad": 0.5 * (lo.slope_rad + hi.slope_rad),
            "kind": kind,
            "multiplier": [float(lam.real), float(lam.imag)],
        }
    return None


def boundary_kind(cycle: Cycle) -> tuple[str, complex]:
    """The kind of stability boundary at a gait just past it, from its largest multiplier:
    ``"neimark-sacker"`` (a complex pair), ``"period-doubling"`` (-1) or ``"fold"`` (+1)."""
    lam = complex(cycle.multipliers[int(np.argmax(np.abs(cycle.multipliers)))])
    if abs(lam.imag) > 1e-6:
        return "neimark-sacker", lam
    return ("period-doubling" if lam.real < 0 else "fold"), lam


def parameter_continuation(
    build: Callable[[float], Walker], values: Sequence[float], z0: np.ndarray,
    tol: float = 1e-6,
) -> tuple[list[tuple[float, Cycle | None]], dict[str, object] | None]:  # fmt: skip
    """The gait followed over a walker parameter: ``build(value)`` the walker at each of
    ``values`` (in order), Newton from the last gait found (its Jacobian as the chord's
    guess); a fixed point farther than ``BRANCH_JUMP`` from the last is another branch's
    (a hip spring's walker has many), so the branch counts as lost there (None). The
    points ``(value, cycle or None)`` and the stability boundary between the first pair
    that differ in stability: bisected to ``tol`` in the parameter (``bisected`` False if
    Newton lost the gait inside the bracket), its kind and multiplier as
    :func:`stability_boundary`'s and the ``bracket``; or None."""

    def follow(value: float, z: np.ndarray, jac: np.ndarray | None) -> Cycle | None:
        """Newton at ``value`` from the last gait; None where it lands on another branch."""
        cycle = newton(build(value), z, jacobian_guess=jac)
        if cycle is None or float(np.max(np.abs(cycle.z - z))) > BRANCH_JUMP:
            return None
        return cycle

    points: list[tuple[float, Cycle | None]] = []
    z, jac = np.asarray(z0, dtype=float), None
    for value in values:
        cycle = follow(value, z, jac)
        points.append((float(value), cycle))
        if cycle is not None:
            z, jac = cycle.z, cycle.jacobian
    solved = [(v, c) for v, c in points if c is not None]
    for (va, a), (vb, b) in zip(solved, solved[1:], strict=False):
        assert a is not None and b is not None
        if a.stable == b.stable:
            continue
        lo, hi = (va, a), (vb, b)
        bisected = True
        while abs(hi[0] - lo[0]) > tol:
            mid = 0.5 * (lo[0] + hi[0])
            cycle = follow(mid, lo[1].z, lo[1].jacobian)
            if cycle is None:
                bisected = False
                break
            if cycle.stable == a.stable:
                lo = (mid, cycle)
            else:
                hi = (mid, cycle)
        kind, lam = boundary_kind(hi[1])
        return points, {"value": 0.5 * (lo[0] + hi[0]), "kind": kind,
                        "multiplier": [lam.real, lam.imag], "bracket": [lo[0], hi[0]],
                        "bisected": bisected}  # fmt: skip
    return points, None
