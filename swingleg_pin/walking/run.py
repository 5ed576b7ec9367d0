"""A walking run: the gaits at a slope, their continuation, a simulated walk; its summary.

:func:`run_walk` is what ``swingleg walk`` computes (docs/walking.md gives the contract).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from swingleg_pin.errors import InvalidParameterError, NoGaitError, SwingLegError
from swingleg_pin.reference.gait import DEFAULT_STRIDE_S, TOE_OFF_FRACTION
from swingleg_pin.walking.biped import (
    BIPED_OPTIONS,
    DEFAULT_ALPHA,
    DEFAULT_BETA,
    DEFAULT_DAMPING_RATIO,
    DEFAULT_NATURAL_FREQUENCY,
    DEFAULT_REFERENCE_SLOPE_DEG,
    PASSIVE_REFERENCE,
    BipedParameters,
)
from swingleg_pin.walking.cycles import (
    Cycle,
    around_fold,
    continuation,
    find_cycles,
    kicked_attractor,
    newton,
    parameter_continuation,
    stability_boundary,
    stable_period_k,
    starting_guesses,
)
from swingleg_pin.walking.kneed import KneedParameters
from swingleg_pin.walking.models import (
    DEFAULT_HIP_MASS_KG,
    WalkerKind,
    WalkerParameters,
    check_walk_slope,
)
from swingleg_pin.walking.powered import PoweredParameters
from swingleg_pin.walking.robustness import gait_sensitivity_norm, largest_push
from swingleg_pin.walking.walker import Walker, section_state
from swingleg_pin.walking.walkers import Parameters, models_for

#: Longest stance phase searched for a heel strike (s).
STEP_TIME_LIMIT_S = 10.0


@dataclass(frozen=True)
class WalkSetup:
    """A walking run (every default here).

    Attributes:
        parameters: the walker.
        slope_rad: the slope (rad).
        period: k of the period-k gaits sought (>= 1).
        continue_to_deg: continue the period-1 gait to this slope (deg), or None.
        points: continuation slopes (>= 2, ``linspace`` in degrees).
        steps: simulate this many steps from the period-one gait, or None.
        perturb: change of the stance leg's rate just after heel strike (rad/s, + = faster).
        largest_push: find the largest push each way that the period-one gait survives
            (:func:`~swingleg_pin.walking.robustness.largest_push`).
    """

    parameters: Parameters
    slope_rad: float
    period: int = 1
    continue_to_deg: float | None = None
    points: int = 21
    steps: int | None = None
    perturb: float = 0.0
    largest_push: bool = False
    continue_gain: str | None = None
    gain_to: float | None = None

    def __post_init__(self) -> None:
        check_walk_slope(self.parameters, self.slope_rad)
        if (self.continue_gain is None) != (self.gain_to is None):
            raise InvalidParameterError("--continue-gain and --gain-to go together")
        if self.continue_gain is not None:
            names = GAIN_PARAMETERS.get(self.parameters.walker_kind, ())
            if self.continue_gain not in names:
                raise InvalidParameterError(
                    f"--continue-gain must be one of {', '.join(names) or '(none)'} for this "
                    f"walker, got {self.continue_gain!r}"
                )
            start = getattr(self.parameters, self.continue_gain)
            assert self.gain_to is not None
            if not math.isfinite(self.gain_to) or self.gain_to == start:
                raise InvalidParameterError(
                    f"--gain-to must be finite and differ from {self.continue_gain} = {start:g}, "
                    f"got {self.gain_to!r}"
                )
            parameters: Any = self.parameters
            dataclasses.replace(parameters, **{self.continue_gain: self.gain_to})  # checked
        if int(self.period) != self.period or self.period < 1:
            raise InvalidParameterError(f"--period must be a whole number >= 1, got {self.period}")
        if int(self.points) != self.points or self.points < 2:
            raise InvalidParameterError(f"--points must be a whole number >= 2, got {self.points}")
        if self.continue_to_deg is not None and not (
            math.isfinite(self.continue_to_deg) and abs(self.continue_to_deg) < 90
        ):
            raise InvalidParameterError(
                f"--continue-to-deg must be finite, within 90 deg, got {self.continue_to_deg!r}"
            )
        if self.continue_to_deg is not None and abs(
            self.continue_to_deg - math.degrees(self.slope_rad)
        ) < 1e-9:
            raise InvalidParameterError(
                f"--continue-to-deg {self.continue_to_deg:g} is the starting slope: nothing to "
                "continue over"
            )
        if self.steps is not None and (int(self.steps) != self.steps or self.steps < 1):
            raise InvalidParameterError(f"--steps must be a whole number >= 1, got {self.steps!r}")
        if not math.isfinite(self.perturb):
            raise InvalidParameterError(f"--perturb must be finite (rad/s), got {self.perturb!r}")


def walk(models: Walker, cycle: Cycle, steps: int, perturb: float) -> dict[str, Any]:
    """``steps`` steps from the gait's post-heel-strike state, the stance rate changed by
    ``perturb`` (rad/s): the summary's ``simulation`` section."""
    start = time.perf_counter()
    x = section_state(models, cycle.z)
    x[x.size // 2] += perturb  # the stance rate
    periods: list[float] = []
    elapsed = 0.0
    fall = None
    for _ in range(steps):
        result = models.step(x, STEP_TIME_LIMIT_S)
        if result.outcome != "step" or result.impact is None:
            fall = {"kind": result.outcome, "time_s": elapsed + result.time}
            break
        periods.append(result.time)
        elapsed += result.time
        x = result.impact.x_plus
    return {
        "steps_taken": len(periods),
        "outcome": "walking" if fall is None else "fell",
        "fall": fall,
        "step_periods_s": periods,
        "wall_s": time.perf_counter() - start,
    }


#: The parameters a gait can be continued in (``--continue-gain``), by walker kind.
GAIN_PARAMETERS = {
    "simplest-powered": ("push_off", "hip_spring"),
    "biped": ("alpha", "beta", "natural_frequency", "damping_ratio", "push_off", "stride_s"),
}


def gain_continuation(setup: WalkSetup, start: Cycle) -> dict[str, Any]:
    """The period-one gait followed over ``setup.continue_gain`` from its value to
    ``setup.gain_to`` (``setup.points`` values, linear): the summary's ``gain_continuation``
    (:func:`~swingleg_pin.walking.cycles.parameter_continuation`)."""
    name, p = setup.continue_gain, cast(Any, setup.parameters)
    assert name is not None and setup.gain_to is not None
    clock = time.perf_counter()
    values = np.linspace(getattr(p, name), setup.gain_to, setup.points)

    def build(value: float) -> Walker:
        return models_for(dataclasses.replace(p, **{name: float(value)}), setup.slope_rad)

    points, boundary = parameter_continuation(build, values.tolist(), start.z)
    rows: list[dict[str, Any]] = []
    for value, c in points:
        if c is None:
            rows.append({"value": value, "found": False})
            continue
        rows.append({"value": value, "step_period_s": c.step_periods_s[0],
                     "half_interleg_angle_rad": c.half_interleg_angle(),
                     "max_abs_multiplier": c.max_abs_multiplier, "stable": c.stable})  # fmt: skip
    return {"parameter": name, "points": rows, "stability_boundary": boundary,
            "time_s": time.perf_counter() - clock}  # fmt: skip


#: Slopes past a period doubling at which the period-two branch is sought (at most).
PERIOD_TWO_SLOPES = 6


def period_two_branch(
    walker: Walker, points: list, boundary: dict[str, Any]
) -> list[dict[str, Any]]:
    """Stable period-two gaits at up to ``PERIOD_TWO_SLOPES`` continuation slopes past a
    period doubling, for the bifurcation diagram: at the first, Newton from the continued
    period-one gait kicked along its multiplier near -1 and left to settle
    (:func:`~swingleg_pin.walking.cycles.kicked_attractor`); at the next, from the last
    period-two gait; where that Newton finds the branch unstable (its own period
    doubling, toward period four) or loses it, the stable branch has ended there and the
    search stops."""
    past = [pt for pt in points if pt.slope_rad > boundary["slope_rad"]]
    if not past:
        return []
    pick = np.unique(np.linspace(0, len(past) - 1, min(PERIOD_TWO_SLOPES, len(past))).astype(int))
    out = []
    previous: np.ndarray | None = None
    for i in pick:
        pt = past[int(i)]
        models = walker.on_slope(pt.slope_rad)
        if previous is not None:
            c = newton(models, previous, 2)
            if c is None or not c.stable or _lower_period(c):
                break  # the stable period-two branch ended
        else:
            c = stable_period_k(models, 2, kicked_attractor(models, pt.cycle)) if pt.cycle else None
        if c is None:
            continue
        previous = c.z
        angles = [c.half_interleg_angle()]
        angles += [abs(float(st.z_plus[0])) for st in c.steps[:-1] if st.z_plus is not None]
        out.append({"slope_rad": pt.slope_rad, "half_interleg_angles_rad": angles,
                    "step_periods_s": c.step_periods_s,
                    "max_abs_multiplier": c.max_abs_multiplier})  # fmt: skip
    return out


def _lower_period(c: Cycle) -> bool:
    """A period-two fixed point that is the period-one gait repeated."""
    z1 = c.steps[0].z_plus
    return z1 is not None and float(np.max(np.abs(z1 - c.z))) < 1e-6


def _first_step_outcome(models: Walker, z: np.ndarray) -> str:
    """How one step from the first starting guess ends, for a no-gait message: a fall, or
    the integrator's own error (a closed loop too stiff for its budget); "" for a step."""
    try:
        step = models.step(section_state(models, z))
    except SwingLegError as exc:
        return f"; a step from the first guess fails: {exc}"
    return "" if step.outcome == "step" else f"; a step from the first guess: {step.outcome}"


def run_walk(setup: WalkSetup) -> dict[str, Any]:
    """The summary of a walking run (raises :class:`NoGaitError` when no gait is found)."""
    p = setup.parameters
    models = models_for(p, setup.slope_rad)
    guesses = starting_guesses(models)
    cycles = find_cycles(models, setup.period, guesses)
    if not cycles:
        raise NoGaitError(
            f"no period-{setup.period} gait found from {len(guesses)} starting guesses at slope "
            f"{setup.slope_rad:.6g} rad ({math.degrees(setup.slope_rad):.4g} deg)"
            + _first_step_outcome(models, guesses[0])
        )
    summary: dict[str, Any] = {
        "model": p.kind,
        "parameters": p.as_dict(),
        "slope_rad": setup.slope_rad,
        "slope_deg": math.degrees(setup.slope_rad),
        "period": setup.period,
        "cycle": cycles[0].as_dict(models),
        "cycles": [c.as_dict(models) for c in cycles],
        "starting_guesses": len(guesses),
        **models.report(cycles[0].z),
    }
    if setup.continue_to_deg is not None:
        start = time.perf_counter()
        ones = cycles if setup.period == 1 else find_cycles(models, 1)
        one = ones[0] if ones else None
        rows: list[dict[str, Any]] = []
        boundary = None
        if one is not None:
            slopes = np.radians(
                np.linspace(math.degrees(setup.slope_rad), setup.continue_to_deg, setup.points)
            )
            points = continuation(models, one, slopes)
            for pt in points:
                if pt.cycle is None:
                    rows.append({"slope_rad": pt.slope_rad, "found": False})
                    continue
                c = pt.cycle
                rows.append({
                    "slope_rad": pt.slope_rad,
                    "step_period_s": c.step_periods_s[0],
                    "half_interleg_angle_rad": c.half_interleg_angle(),
                    "max_abs_multiplier": c.max_abs_multiplier,
                    "stable": c.stable,
                })  # fmt: skip
            boundary = stability_boundary(models, points)
            history = [(pt.slope_rad, pt.cycle.z) for pt in points if pt.cycle is not None]
            if points[-1].cycle is None and len(history) >= 2:
                # the branch ended inside the range: through the fold, if it is one
                fold = around_fold(models, history, slopes)
                summary["fold"] = fold
                if fold is not None and boundary is None and history:
                    last = points[len(history) - 1].cycle
                    if last is not None and last.stable:
                        boundary = {"slope_rad": fold["slope_rad"], "kind": "fold",
                                    "multiplier": fold["multiplier"]}  # fmt: skip
            if boundary is not None and boundary["kind"] == "period-doubling":
                summary["period_two_branch"] = period_two_branch(models, points, boundary)
        summary["continuation"] = rows
        summary["stability_boundary"] = boundary
        summary["continuation_time_s"] = time.perf_counter() - start
    one = cycles[0] if setup.period == 1 else (find_cycles(models, 1) or [cycles[0]])[0]
    if one.jacobian is not None and one.period == 1:
        here = one.steps[0] if len(one.steps) == 1 else None  # Newton's last map at one.z
        summary["gait_sensitivity_norm"] = gait_sensitivity_norm(models, one.z, one.jacobian,
                                                                 here)  # fmt: skip
    if setup.largest_push:
        summary["largest_push_survived"] = largest_push(models, one.z)
    if setup.continue_gain is not None:
        summary["gain_continuation"] = gain_continuation(setup, one)
    if setup.steps is not None:
        summary["simulation"] = walk(models, one, setup.steps, setup.perturb)
    return summary


@dataclass(frozen=True)
class WalkCell:
    """One cell of a ``kind = "walk"`` sweep: a walker, a slope (deg) and a walk from its
    period-one gait (flat fields, so that each is a sweep key; every default here).

    ``hip_mass`` None: 10 kg (compass) or 1 kg (simplest); ``a`` None: half the leg.
    """

    model: str = "compass"
    slope_deg: float = 3.0
    steps: int = 20
    perturb: float = 0.0
    leg_length: float = 1.0
    hip_mass: float | None = None
    leg_mass: float = 5.0
    a: float | None = None
    mass_ratio: float = 1e-6
    gravity: float = 9.81
    largest_push: bool = False
    push_off: float = 0.0
    hip_spring: float = 0.0
    leg: str | None = None
    controller: str = "computed-torque"
    alpha: float = DEFAULT_ALPHA
    beta: float = DEFAULT_BETA
    natural_frequency: float = DEFAULT_NATURAL_FREQUENCY
    damping_ratio: float = DEFAULT_DAMPING_RATIO
    graph: str = "path"
    torque_limit: float | None = None
    reference_slope_deg: float = DEFAULT_REFERENCE_SLOPE_DEG
    reference: str = PASSIVE_REFERENCE
    toe_off_fraction: float = TOE_OFF_FRACTION
    clock: str = "phase"
    stride_s: float = DEFAULT_STRIDE_S
    stance_knee: str = "controller"

    def __post_init__(self) -> None:
        self.setup()  # refused with the cell

    def parameters(self) -> WalkerParameters | PoweredParameters | BipedParameters:
        """The walker (the powered simplest walker when a push-off or a hip spring is set;
        the biped of the default kneed legs or of ``leg``)."""
        default = DEFAULT_HIP_MASS_KG.get(self.model, DEFAULT_HIP_MASS_KG["compass"])
        hip = self.hip_mass if self.hip_mass is not None else default
        if self.model == "biped":
            return self._biped(hip)
        if self.model == "simplest" and (self.push_off or self.hip_spring):
            return PoweredParameters(self.push_off, self.hip_spring, self.leg_length, hip,
                                     self.mass_ratio, self.gravity)  # fmt: skip
        a = self.a if self.a is not None else self.leg_length / 2
        kind = cast(WalkerKind, self.model)  # checked by WalkerParameters
        return WalkerParameters(kind, self.leg_length, hip, self.leg_mass, a, self.mass_ratio,
                                self.gravity)  # fmt: skip

    def _biped(self, hip: float) -> BipedParameters:
        options = {name: getattr(self, name) for name in _BIPED_KEYS}
        if self.leg is None:
            return BipedParameters(hip_mass=hip, gravity=self.gravity, **options)
        from swingleg_pin.models.loader import load_leg
        from swingleg_pin.walking.kneed import kneed_from_leg

        legs = kneed_from_leg(load_leg(self.leg), hip, self.gravity, knee="stop")
        own = {f.name: getattr(legs, f.name) for f in dataclasses.fields(KneedParameters)}
        return BipedParameters(**{**own, "kind": "biped"}, **options)

    def setup(self) -> WalkSetup:
        """The walking run of the cell."""
        defaults = {f.name: f.default for f in dataclasses.fields(WalkCell)}
        biped = ("biped",)
        only_biped = [(key, biped) for key in _BIPED_KEYS if key != "push_off"]
        for name, kinds in (("mass_ratio", ("simplest",)), ("leg_mass", ("compass",)),
                            ("a", ("compass",)), ("push_off", ("simplest", "biped")),
                            ("hip_spring", ("simplest",)), ("leg", biped),
                            *only_biped):  # fmt: skip
            if self.model not in kinds and getattr(self, name) != defaults[name]:
                raise InvalidParameterError(
                    f"{name} applies to model {' or '.join(kinds)}, not {self.model!r}: it "
                    "would change nothing"
                )

        parameters = self.parameters()
        if not (math.isfinite(self.slope_deg) and abs(self.slope_deg) < 90.0) or (
            self.slope_deg < 0.0 or self.slope_deg == 0.0 and not parameters.powered
        ):
            raise InvalidParameterError(
                f"slope_deg must be in (0, 90) deg, downhill (a passive walker has no gait on "
                f"level ground or uphill; with a push_off, [0, 90)), got {self.slope_deg!r}"
            )
        return WalkSetup(parameters, math.radians(self.slope_deg), steps=self.steps,
                         perturb=self.perturb, largest_push=self.largest_push)  # fmt: skip


#: The biped's keys a walk cell has (all of :data:`BIPED_OPTIONS` but ``compensate_impact``).
_BIPED_KEYS = tuple(
    name for name in BIPED_OPTIONS if name in {f.name for f in dataclasses.fields(WalkCell)}
)


@dataclass
class WalkCellRun:
    """A walk cell's result: its summary (None when no gait was found) and its row."""

    cell: WalkCell
    summary: dict[str, Any]

    def row(self) -> dict[str, Any]:
        """The sweep's columns: ``outcome`` ("walking", "fell" or "no_gait"), ``steps_taken``,
        ``last_step_period_s``, ``max_abs_multiplier`` (of the period-one gait),
        ``gait_sensitivity_norm`` (None when unstable), ``largest_push_faster_rad_s`` and
        ``largest_push_slower_rad_s`` (None unless the cell's ``largest_push``),
        ``cost_of_transport`` (None without a gait) and ``consensus_max_real_eigenvalue``
        (:meth:`consensus_condition`)."""
        s = self.summary
        push = s.get("largest_push_survived") or {}
        robust = {
            "gait_sensitivity_norm": (s.get("gait_sensitivity_norm") or {}).get("value"),
            "largest_push_faster_rad_s": push.get("faster_rad_s"),
            "largest_push_slower_rad_s": push.get("slower_rad_s"),
            "cost_of_transport": (s.get("cycle") or {}).get("cost_of_transport"),
            "consensus_max_real_eigenvalue": self.consensus_condition(),
        }
        if "cycle" not in s:
            return {"outcome": "no_gait", "steps_taken": 0, "last_step_period_s": None,
                    "max_abs_multiplier": None, **robust}  # fmt: skip
        sim = s["simulation"]
        periods = sim["step_periods_s"]
        return {
            "outcome": sim["outcome"],
            "steps_taken": int(sim["steps_taken"]),
            "last_step_period_s": float(periods[-1]) if periods else None,
            "max_abs_multiplier": float(s["cycle"]["max_abs_multiplier"]),
            **robust,
        }

    def consensus_condition(self) -> float | None:
        """Seed 001's consensus condition on the cell's gains: the largest real part of the
        eigenvalues of ``H = [[0, I], [-F, -alpha F]]`` (eq. 18; < 0: the followers reach
        consensus with the leader), or None unless the cell's controller is consensus."""
        cell = self.cell
        if cell.model != "biped" or cell.controller != "consensus":
            return None
        from swingleg_pin.control.consensus import consensus_matrices
        from swingleg_pin.control.graphs import make_graph

        F = make_graph(cell.graph, ("theta_thigh", "theta_shank")).grounded(cell.beta)
        H, _ = consensus_matrices(F, cell.alpha)
        return float(np.max(np.linalg.eigvals(H).real))

    def save(self, out_dir: Any) -> None:
        """Write ``summary.json`` (a sweep's ``keep_runs``)."""
        from pathlib import Path

        from swingleg_pin.writing import write_json  # it makes the directory

        write_json(Path(out_dir) / "summary.json", self.summary)


def run_walk_cell(cell: WalkCell) -> WalkCellRun:
    """Run a sweep cell: no gait is an outcome (a row), not an error."""
    try:
        return WalkCellRun(cell, run_walk(cell.setup()))
    except NoGaitError as exc:
        return WalkCellRun(cell, {"no_gait": str(exc)})
