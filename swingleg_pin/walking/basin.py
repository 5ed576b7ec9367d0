"""Basins of attraction of a gait: a 2-D slice of the Poincare section stepped cell by cell.

The slice spans two of the section's coordinates ``z = (theta1, theta1', theta2')``
(:data:`AXES`; by default the stance angle and the stance rate), the third held at the
gait's value. Every cell is a state just after heel strike; all cells step together
(:meth:`~swingleg_pin.walking.walker.Walker.step_batch`: the stance phases in lockstep on
Pinocchio's batched calls) until each one

- **converges**: its section state within ``tolerance`` of the gait's (max norm, rad and
  rad/s), after ``k`` steps (0: the cell starts there);
- **falls**: the step's outcome (``fell_backward``, ``hip_below_ground``,
  ``no_heel_strike``, ``impact_needs_pull``, ``heel_strike_before_knee_lock``);
- or reaches ``max_steps`` without either (``max_steps``: still walking, not converged;
  another attractor, say a period-two gait, or a slow approach).

The ``area_fraction`` is the converged cells' share of the slice (Schwab & Wisse 2001
found the simplest walker's basin small and thin, Obayashi et al. 2016 its boundary
fractal-like: the fraction depends on the slice and its ranges, which a summary states).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from swingleg_pin.errors import InvalidParameterError
from swingleg_pin.limits import BASIN_MAX_CELLS_PER_SIDE
from swingleg_pin.walking.walker import Walker

#: The section's coordinates by name (units: rad, rad/s, rad/s).
AXES = {"theta1": 0, "theta1_dot": 1, "theta2_dot": 2}
AXIS_UNITS = {"theta1": "rad", "theta1_dot": "rad/s", "theta2_dot": "rad/s"}
#: Every outcome of a cell, in the order of their codes.
OUTCOMES = ("converged", "fell_backward", "hip_below_ground", "no_heel_strike",
            "impact_needs_pull", "heel_strike_before_knee_lock", "max_steps")  # fmt: skip
#: The default half-width of each axis's range: this share of the gait's value there,
#: but at least the floor (rad or rad/s).
DEFAULT_SPAN, DEFAULT_SPAN_FLOOR = 0.5, 0.05


@dataclass(frozen=True)
class BasinSpec:
    """A basin slice (every default here).

    Attributes:
        axes: two of :data:`AXES`' names.
        grid: cells a side (>= 2).
        ranges: ``((lo, hi), (lo, hi))`` of the axes (rad, rad/s), or None: the gait's
            value +- half its size (at least 0.05).
        max_steps: steps at most per cell (>= 1).
        tolerance: converged within this distance of the gait (max norm; rad, rad/s).
        rtol, atol: the batched integrator's tolerances.
    """

    axes: tuple[str, str] = ("theta1", "theta1_dot")
    grid: int = 51
    ranges: tuple[tuple[float, float], tuple[float, float]] | None = None
    max_steps: int = 30
    tolerance: float = 1e-4
    rtol: float = 1e-8
    atol: float = 1e-10

    def __post_init__(self) -> None:
        if len(self.axes) != 2 or len(set(self.axes)) != 2:
            raise InvalidParameterError(f"--basin needs two different axes, got {self.axes!r}")
        for a in self.axes:
            if a not in AXES:
                raise InvalidParameterError(
                    f"--basin: unknown axis {a!r}: one of {', '.join(AXES)}"
                )
        if int(self.grid) != self.grid or not 2 <= self.grid <= BASIN_MAX_CELLS_PER_SIDE:
            raise InvalidParameterError(
                f"--grid must be a whole number from 2 to {BASIN_MAX_CELLS_PER_SIDE} cells a "
                f"side, got {self.grid!r}"
            )
        if int(self.max_steps) != self.max_steps or not 1 <= self.max_steps <= 1000:
            raise InvalidParameterError(
                f"--max-steps must be a whole number from 1 to 1000, got {self.max_steps!r}"
            )
        if not (math.isfinite(self.tolerance) and self.tolerance > 0):
            raise InvalidParameterError(f"basin tolerance must be > 0, got {self.tolerance!r}")
        if self.ranges is not None:
            for name, r in zip(self.axes, self.ranges, strict=True):
                lo, hi = r
                unit = AXIS_UNITS[name]
                if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                    raise InvalidParameterError(
                        f"--range of {name}: need finite lo < hi ({unit}), got {lo!r}, {hi!r}"
                    )
                if name == "theta1" and not (-math.pi / 2 < lo and hi < 0.0):
                    raise InvalidParameterError(
                        f"--range of theta1 ({lo:g}, {hi:g}) rad is outside the section: just "
                        "after heel strike the stance leg is behind the hip, -pi/2 < theta1 < 0"
                    )


def axis_ranges(spec: BasinSpec, z_fixed: np.ndarray) -> list[tuple[float, float]]:
    """The slice's ranges: the spec's, or the default about the gait ``z_fixed``."""
    if spec.ranges is not None:
        return [(float(lo), float(hi)) for lo, hi in spec.ranges]
    out = []
    for name in spec.axes:
        c = float(z_fixed[AXES[name]])
        half = max(DEFAULT_SPAN * abs(c), DEFAULT_SPAN_FLOOR)
        lo, hi = c - half, c + half
        if name == "theta1":  # inside the section
            lo, hi = max(lo, -0.5 * math.pi + 1e-3), min(hi, -1e-3)
        out.append((lo, hi))
    return out


@dataclass
class BasinResult:
    """A computed slice.

    Attributes:
        axes: the two axes' names; values: their cell centres, each (grid,).
        z_fixed: the gait's section state (3,).
        outcome: each cell's outcome code into :data:`OUTCOMES`, (grid, grid), indexed
            ``[i, j]`` = ``(axes[0] = values[0][i], axes[1] = values[1][j])``.
        steps: steps taken by each cell (to converge, to fall, or ``max_steps``), (grid, grid).
        spec: the slice's spec; wall_s: the computation's wall time (s).
    """

    axes: tuple[str, str]
    values: tuple[np.ndarray, np.ndarray]
    z_fixed: np.ndarray
    outcome: np.ndarray
    steps: np.ndarray
    spec: BasinSpec
    wall_s: float = 0.0
    counts: dict[str, int] = field(default_factory=dict)

    @property
    def area_fraction(self) -> float:
        """The converged cells' share of the slice."""
        return float(np.mean(self.outcome == 0))

    def summary(self) -> dict[str, Any]:
        """The summary's ``basin`` section (docs/walking.md)."""
        units = [AXIS_UNITS[a] for a in self.axes]
        return {
            "area_fraction": self.area_fraction,
            "axes": list(self.axes),
            "units": units,
            "ranges": [[float(v[0]), float(v[-1])] for v in self.values],
            "grid": int(self.spec.grid),
            "cells": int(self.outcome.size),
            "counts": {name: int(np.sum(self.outcome == k)) for k, name in enumerate(OUTCOMES)},
            "max_steps": int(self.spec.max_steps),
            "tolerance": float(self.spec.tolerance),
            "fixed_point": [float(v) for v in self.z_fixed],
            "fixed_point_names": ["theta1_rad", "theta1_dot_rad_s", "theta2_dot_rad_s"],
            "wall_s": self.wall_s,
        }


def cell_states(spec: BasinSpec, z_fixed: np.ndarray) -> tuple[tuple[np.ndarray, np.ndarray],
                                                                 np.ndarray]:  # fmt: skip
    """The axes' cell centres and every cell's section state, (grid * grid, 3), row-major
    over ``[i, j]``."""
    (lo0, hi0), (lo1, hi1) = axis_ranges(spec, z_fixed)
    v0, v1 = np.linspace(lo0, hi0, spec.grid), np.linspace(lo1, hi1, spec.grid)
    Z = np.tile(np.asarray(z_fixed, dtype=float), (spec.grid * spec.grid, 1))
    a, b = (AXES[name] for name in spec.axes)
    Z[:, a] = np.repeat(v0, spec.grid)
    Z[:, b] = np.tile(v1, spec.grid)
    return (v0, v1), Z


def step_cells(walker: Walker, Z: np.ndarray, z_fixed: np.ndarray, spec: BasinSpec,
               threads: int = 1) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Step the section states ``Z`` (m, 3) together: each cell's outcome code and steps."""
    m = Z.shape[0]
    X = Z @ walker.embedding.T
    outcome = np.full(m, OUTCOMES.index("max_steps"), dtype=np.int8)
    steps = np.full(m, spec.max_steps, dtype=np.int32)
    near = np.max(np.abs(Z - z_fixed), axis=1) < spec.tolerance
    outcome[near], steps[near] = 0, 0
    active = np.flatnonzero(~near)
    for k in range(1, spec.max_steps + 1):
        if active.size == 0:
            break
        result = walker.step_batch(X[active], threads=threads, rtol=spec.rtol, atol=spec.atol)
        still = []
        for r, j in enumerate(active.tolist()):
            name = result.outcome[r]
            if name != "step":
                outcome[j], steps[j] = OUTCOMES.index(name), k
                continue
            x = result.x_plus[r]
            X[j] = x
            if np.max(np.abs(walker.selection @ x - z_fixed)) < spec.tolerance:
                outcome[j], steps[j] = 0, k
            else:
                still.append(j)
        active = np.array(still, dtype=np.intp)
    return outcome, steps


def basin(walker: Walker, z_fixed: np.ndarray, spec: BasinSpec, threads: int = 1) -> BasinResult:
    """The basin slice of the gait at ``z_fixed`` (see the module docstring)."""
    import time

    start = time.perf_counter()
    values, Z = cell_states(spec, z_fixed)
    outcome, steps = step_cells(walker, Z, np.asarray(z_fixed, dtype=float), spec, threads)
    g = spec.grid
    result = BasinResult(spec.axes, values, np.asarray(z_fixed, dtype=float),
                         outcome.reshape(g, g), steps.reshape(g, g), spec)  # fmt: skip
    result.wall_s = time.perf_counter() - start
    return result


def save_basin(result: BasinResult, out_dir: Any) -> list[Any]:
    """Write ``basin.npz`` (the axes' values, each cell's outcome code and steps, the
    outcomes' names, the gait) and ``basin.parquet`` (one row a cell: the two axes' values
    with their units in the column names, ``outcome``, ``steps``); their paths."""
    from pathlib import Path

    import pyarrow as pa
    import pyarrow.parquet as pq

    from swingleg_pin.writing import atomic_write, save_npz

    out = Path(out_dir)
    a, b = result.axes
    names = [f"{a}_{AXIS_UNITS[a].replace('/', '_')}", f"{b}_{AXIS_UNITS[b].replace('/', '_')}"]
    npz = save_npz(out / "basin.npz", axes=np.array(names), values_0=result.values[0],
                   values_1=result.values[1], outcome=result.outcome, steps=result.steps,
                   outcomes=np.array(OUTCOMES), fixed_point=result.z_fixed)  # fmt: skip
    g0, g1 = np.meshgrid(result.values[0], result.values[1], indexing="ij")
    table = pa.table({
        names[0]: g0.ravel(),
        names[1]: g1.ravel(),
        "outcome": [OUTCOMES[k] for k in result.outcome.ravel()],
        "steps": result.steps.ravel().astype(np.int32),
    })  # fmt: skip
    parquet = atomic_write(out / "basin.parquet", lambda f: pq.write_table(table, f))
    return [npz, parquet]


# ------------------------------------------------------------ the basin on the sweep engine
@dataclass(frozen=True)
class BasinCell:
    """One cell of a ``kind = "basin"`` sweep: a walker, its slope (deg) and one section
    state (rad, rad/s) stepped until it converges to the walker's stable period-one gait,
    falls or reaches ``max_steps`` (every default here; a coordinate left None is the
    gait's own). A sweep's grid over ``theta1`` and ``theta1_dot`` is a basin slice as
    large as the Dask engine can hold, resumable (docs/sweeps.md)."""

    model: str = "compass"
    slope_deg: float = 3.0
    theta1: float | None = None
    theta1_dot: float | None = None
    theta2_dot: float | None = None
    max_steps: int = 30
    tolerance: float = 1e-4
    leg_length: float = 1.0
    hip_mass: float | None = None
    leg_mass: float = 5.0
    a: float | None = None
    mass_ratio: float = 1e-6
    gravity: float = 9.81

    def __post_init__(self) -> None:
        BasinSpec(max_steps=self.max_steps, tolerance=self.tolerance)  # refused with the cell
        if self.theta1 is not None and not (-math.pi / 2 < self.theta1 < 0.0):
            raise InvalidParameterError(
                f"theta1 = {self.theta1!r} rad is outside the section: just after heel strike "
                "-pi/2 < theta1 < 0"
            )
        for name in ("theta1_dot", "theta2_dot"):
            value = getattr(self, name)
            if value is not None and not math.isfinite(value):
                raise InvalidParameterError(f"{name} must be finite (rad/s), got {value!r}")
        self.walker_key()  # the walker's parameters checked

    def walker_key(self) -> tuple:
        """What defines the walker and its gait (cells that share it share one batch)."""
        from swingleg_pin.walking.run import WalkCell

        cell = WalkCell(self.model, self.slope_deg, 1, 0.0, self.leg_length, self.hip_mass,
                        self.leg_mass, self.a, self.mass_ratio, self.gravity)  # fmt: skip
        return (cell.parameters(), math.radians(self.slope_deg))


@dataclass
class BasinCellRun:
    """A basin cell's result: its outcome (:data:`OUTCOMES`, or ``"no_gait"``) and steps."""

    cell: BasinCell
    outcome: str
    steps: int
    summary: dict[str, Any] = field(default_factory=dict)

    def row(self) -> dict[str, Any]:
        """The sweep's columns: ``outcome``, ``steps``, ``converged``."""
        return {"outcome": self.outcome, "steps": self.steps,
                "converged": self.outcome == "converged"}  # fmt: skip

    def save(self, out_dir: Any) -> None:
        """Write ``summary.json`` (a sweep's ``keep_runs``)."""
        from pathlib import Path

        from swingleg_pin.writing import write_json  # it makes the directory

        write_json(Path(out_dir) / "summary.json", self.row() | {"cell": self.summary})


def run_basin_cells(cells: list[BasinCell], threads: int = 1) -> list[BasinCellRun]:
    """Cells of one walker, stepped together; the walker's gait found once (no stable
    period-one gait: every cell's outcome is ``"no_gait"``)."""
    from swingleg_pin.walking.cycles import find_cycles
    from swingleg_pin.walking.walkers import models_for

    parameters, slope = cells[0].walker_key()
    walker = models_for(parameters, slope)
    stable = [c for c in find_cycles(walker) if c.stable and c.period == 1]
    if not stable:
        return [BasinCellRun(c, "no_gait", 0) for c in cells]
    z = stable[0].z
    Z = np.tile(z, (len(cells), 1))
    for i, c in enumerate(cells):
        for name, k in AXES.items():
            value = getattr(c, name)
            if value is not None:
                Z[i, k] = value
    out: list[BasinCellRun] = []
    # cells of one max_steps and tolerance step together
    groups: dict[tuple[int, float], list[int]] = {}
    for i, c in enumerate(cells):
        groups.setdefault((c.max_steps, c.tolerance), []).append(i)
    results: dict[int, BasinCellRun] = {}
    for (max_steps, tolerance), rows in groups.items():
        spec = BasinSpec(max_steps=max_steps, tolerance=tolerance)
        outcome, steps = step_cells(walker, Z[rows], z, spec, threads)
        for r, i in enumerate(rows):
            results[i] = BasinCellRun(cells[i], OUTCOMES[outcome[r]], int(steps[r]),
                                      {"fixed_point": [float(v) for v in z]})  # fmt: skip
    out = [results[i] for i in range(len(cells))]
    return out
