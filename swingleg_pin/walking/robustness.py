"""How robust a gait is: its gait sensitivity norm and the largest push it survives.

**Gait sensitivity norm** (Hobbelen & Wisse 2007): the 2-norm of the gait indicators'
response to a unit disturbance of one step, over all the steps after it, from the
linearized step-to-step map. Here the disturbance is a change ``e`` (rad) of the slope
for one step (gravity turned by ``e`` during that step's stance phase; the heel strike
is gravity-free), and the indicators are each step's period ``T_k`` (s) and length
``L_k = 2 l sin(-theta1_{k+1})`` (m, from the next section state): with ``dz_{k+1} = A
dz_k + B e_k``,

    GSN = sqrt( sum_k |g_k|^2 ),   g_0 = (dT/de, dL/dz B),   g_k = (dT/dz dz_k, dL/dz A dz_k),

``A`` the exact Jacobian of the map at the gait, ``dT/dz`` the step time's exact gradient
(the variational equations at the heel strike), ``B`` and ``dT/de`` central differences
of one step in the slope (step 1e-6 rad; the map's round-off, about 1e-11, over it: about
1e-5 relative). Units: ``sqrt(s^2 + m^2)`` per rad. An unstable gait's norm is infinite:
reported as None.

**Largest push survived**: a push is a change of the stance leg's rate just after heel
strike (rad/s; ``+`` = faster, as ``--perturb``); the gait survives it when the walker
takes ``steps`` steps without falling. Survival is not monotone in the push (the basin is
fractal-like), so the largest push is the first failure's lower bracket, scanning up
from 0: pushes on a grid of 32 between 0 and ``limit`` stepped together
(:meth:`~swingleg_pin.walking.walker.Walker.step_batch`), then the bracket of the first
failure refined the same way, to ``resolution``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from swingleg_pin.walking.walker import MapValue, Walker, step_map

#: The gait sensitivity norm's disturbance and indicators.
DISTURBANCE = "slope change of one step (rad)"
INDICATORS = ("step_period_s", "step_length_m")
GSN_UNITS = "sqrt(s^2 + m^2) per rad"
#: Central-difference step in the slope (rad).
SLOPE_STEP_RAD = 1e-6
#: Steps of the impulse response summed at most (it decays as max |multiplier|^k).
GSN_HORIZON = 10_000


def gait_sensitivity_norm(walker: Walker, z: np.ndarray, jacobian: np.ndarray,
                          here: MapValue | None = None) -> dict[str, Any]:  # fmt: skip
    """The gait sensitivity norm of the period-one gait at ``z`` (its map's Jacobian
    ``jacobian``): ``{value, disturbance, indicators, units}`` (module docstring). ``here``:
    the map with its Jacobian at ``z`` if known already (Newton's last evaluation, a
    :class:`~swingleg_pin.walking.cycles.Cycle`'s ``steps[0]``): it is not stepped again."""
    doc: dict[str, Any] = {"value": None, "disturbance": DISTURBANCE,
                           "indicators": list(INDICATORS), "units": GSN_UNITS}  # fmt: skip
    A = np.asarray(jacobian, dtype=float)
    if np.max(np.abs(np.linalg.eigvals(A))) >= 1.0:
        return doc  # unstable: the response does not decay
    if here is None or here.step.time_gradient is None:
        here = step_map(walker, z, jacobian=True)
    up = step_map(walker.on_slope(walker.slope + SLOPE_STEP_RAD), z)
    down = step_map(walker.on_slope(walker.slope - SLOPE_STEP_RAD), z)
    if here.z_plus is None or up.z_plus is None or down.z_plus is None:
        return doc
    assert here.step.time_gradient is not None
    dT_dz = here.step.time_gradient @ walker.embedding
    B = (up.z_plus - down.z_plus) / (2 * SLOPE_STEP_RAD)
    dT_de = (up.step.time - down.step.time) / (2 * SLOPE_STEP_RAD)
    length = walker.parameters.leg_length
    dL_dz = np.array([-2.0 * length * math.cos(-here.z_plus[0]), 0.0, 0.0])
    total = dT_de**2 + float(dL_dz @ B) ** 2
    d = B
    for _ in range(GSN_HORIZON):
        nxt = A @ d
        g = np.array([dT_dz @ d, dL_dz @ nxt])
        total += float(g @ g)
        d = nxt
        if float(np.max(np.abs(d))) < 1e-16 * max(1.0, float(np.max(np.abs(B)))):
            break
    doc["value"] = math.sqrt(total)
    return doc


def survives(walker: Walker, z: np.ndarray, pushes: np.ndarray, steps: int,
             threads: int = 1) -> np.ndarray:  # fmt: skip
    """For each push (rad/s, added to the stance rate just after the heel strike of the
    gait at ``z``): does the walker take ``steps`` steps without falling? (m,) booleans."""
    x = walker.embedding @ np.asarray(z, dtype=float)
    X = np.tile(x, (len(pushes), 1))
    X[:, x.size // 2] += pushes
    alive = np.ones(len(pushes), dtype=bool)
    for _ in range(steps):
        rows = np.flatnonzero(alive)
        if rows.size == 0:
            break
        result = walker.step_batch(X[rows], threads=threads)
        for r, j in enumerate(rows.tolist()):
            if result.outcome[r] == "step":
                X[j] = result.x_plus[r]
            else:
                alive[j] = False
    return alive


def largest_push(walker: Walker, z: np.ndarray, steps: int = 20, limit: float = 10.0,
                 resolution: float = 1e-3, threads: int = 1) -> dict[str, Any]:  # fmt: skip
    """The largest push each way that the gait at ``z`` survives (module docstring):
    ``{faster_rad_s, slower_rad_s, steps, resolution_rad_s, limit_rad_s}``, each way's
    first failing push found (``faster_first_failure_rad_s``, ...; None if none up to the
    limit) and whether the whole ``limit`` survived (``faster_survives_limit``, ...)."""
    doc: dict[str, Any] = {"steps": steps, "resolution_rad_s": resolution, "limit_rad_s": limit}
    for sign, key in ((1.0, "faster"), (-1.0, "slower")):
        lo, hi = 0.0, limit
        failure: float | None = None
        while hi - lo > resolution:
            grid = np.linspace(lo, hi, 33)[1:]
            ok = survives(walker, z, sign * grid, steps, threads)
            if ok.all():
                lo = hi
                break
            first = int(np.argmin(ok))
            lo, hi = (grid[first - 1] if first > 0 else lo), grid[first]
            failure = float(hi)
        doc[f"{key}_rad_s"] = float(lo)
        doc[f"{key}_first_failure_rad_s"] = failure
        doc[f"{key}_survives_limit"] = failure is None
    return doc
