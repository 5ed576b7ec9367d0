"""Sweep specs: a base run and its axes, read from TOML, checked, expanded into cells.

A spec (see docs/sweeps.md)::

    kind = "track"                 # "track", "consensus" or "passive"
    repeat = 1                     # every cell this many times

    [base]                         # options of the matching command, by the same names
    case = "A"
    strides = 1

    [grid]                         # every combination of these
    stop_k = [20, 42, 80]
    stop_c = { linspace = [0.0, 10.0, 5] }
    impact_compensation = [true, false]

    [zip]                          # these vary together (equal lengths): one more grid axis
    stride_s = [1.0, 1.1, 1.2]
    speed = [1.2, 1.3, 1.4]

    [random]                       # `samples` draws, seeded: one more grid axis
    seed = 7
    samples = 20
    mismatch = { uniform = [-0.2, 0.2] }
    omega = { normal = [30.0, 3.0] }
    r = { loguniform = [1e3, 1e6] }

Names are a command's options (``stop-k`` or ``stop_k``) or its setup's fields
(``stop_stiffness``); both name the same field. Every value is checked, by
building every cell's setup, before anything runs: a bad one is refused
naming the spec file, the axis and the value.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import sys
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from swingleg_pin.errors import InvalidParameterError, SpecError, SwingLegError
from swingleg_pin.experiments.consensus import ConsensusSetup
from swingleg_pin.experiments.options import KIND_OPTIONS, sweep_aliases
from swingleg_pin.experiments.passive import PassiveSetup
from swingleg_pin.experiments.tracking import TrackingSetup
from swingleg_pin.limits import MAX_SPEC_BYTES
from swingleg_pin.optimal.setup import OptimalSetup
from swingleg_pin.simulation.records import IntegratorOptions
from swingleg_pin.validation import read_text_file
from swingleg_pin.walking.basin import BasinCell
from swingleg_pin.walking.run import WalkCell

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

Setup = TrackingSetup | ConsensusSetup | PassiveSetup | OptimalSetup | WalkCell | BasinCell
KINDS: dict[str, type] = {
    "track": TrackingSetup,
    "consensus": ConsensusSetup,
    "passive": PassiveSetup,
    # least-effort (or tracking) swings: keys are OptimalSetup's fields
    "optimal": OptimalSetup,
    # passive walkers: keys model, slope_deg, steps, perturb and every walker parameter
    "walk": WalkCell,
    # basins of attraction: keys model, slope_deg, theta1, theta1_dot, theta2_dot (the cell's
    # section state), max_steps, tolerance and every walker parameter
    "basin": BasinCell,
}

#: The command options of each kind, as sweep keys: option dest -> setup field
#: (``integrator.FIELD``, or ``!FIELD`` for a flag that clears it), from the option tables.
_ALIASES: dict[str, dict[str, str]] = {
    kind: sweep_aliases(options) for kind, options in KIND_OPTIONS.items()
}
#: The integrator's fields, by name, for the kinds that have an integrator.
_INTEGRATOR = {
    name: name
    for name in ("rtol", "atol", "output_dt", "max_samples", "max_rhs_evaluations", "method")
}
#: Fields a sweep does not set (structured values).
_EXCLUDED = {"integrator", "gait_columns", "weights", "solver"}
MAX_CELLS = 1_000_000
#: Units of swept setup fields (the axes' columns).
FIELD_UNITS = {
    "stop_stiffness": "N m/rad",
    "stop_damping": "N m s/rad",
    "sharpness": "1/rad",
    "stop_deg": "deg",
    "natural_frequency": "rad/s",
    "stride_s": "s",
    "speed": "m/s",
    "duration": "s",
    "control_period": "s",
    "torque_limit": "N m",
    "theta0": "rad",
    "thetadot0": "rad/s",
    "integrator.output_dt": "s",
    "subject_height": "m",
    "subject_mass": "kg",
    "slope_deg": "deg",
    "perturb": "rad/s",
    "leg_length": "m",
    "hip_mass": "kg",
    "leg_mass": "kg",
    "a": "m",
    "gravity": "m/s^2",
}


@dataclass(frozen=True)
class Axis:
    """One swept quantity: its name as written, the setup field, its values."""

    name: str
    field: str
    values: tuple[Any, ...]
    group: str  # "grid", "zip" or "random"


@dataclass(frozen=True)
class Cell:
    """One run of a sweep: its parameters (axis -> value), setup and key."""

    index: int
    params: dict[str, Any]
    setup: Setup
    key: str


@dataclass(frozen=True)
class SweepSpec:
    """A checked sweep spec.

    Attributes:
        path: the spec file; text: its contents; kind: the run kind.
        base: the base options (setup field -> value).
        axes: the axes, in order (grid, zip, random).
        repeat: how many times each combination runs.
        digest: a hash of the normalized spec (kind, base, axes, repeat).
    """

    path: Path
    text: str
    kind: str
    base: dict[str, Any]
    axes: tuple[Axis, ...]
    repeat: int
    digest: str
    _cells: list[Cell] = field(default_factory=list, repr=False, compare=False)

    @property
    def axis_names(self) -> list[str]:
        """The axes' names (columns of the results table)."""
        return [a.name for a in self.axes]

    @property
    def axis_units(self) -> dict[str, str]:
        """The axes' units (by name; unitless axes left out)."""
        return {a.name: FIELD_UNITS[a.field] for a in self.axes if a.field in FIELD_UNITS}

    def cells(self) -> list[Cell]:
        """Every cell, in order (built and checked when the spec was read)."""
        return self._cells


def _fail(path: Path, message: str) -> SpecError:
    return SpecError(f"{path}: {message}")


def _resolve(kind: str, name: str) -> str:
    """The setup field (or ``integrator.FIELD``) an option name sets; raises KeyError."""
    key = name.replace("-", "_")
    alias = _ALIASES.get(kind, {}).get(key)
    if alias is not None:
        return alias
    if key in _INTEGRATOR and "integrator" in {f.name for f in dataclasses.fields(KINDS[kind])}:
        return "integrator." + _INTEGRATOR[key]
    fields = {f.name for f in dataclasses.fields(KINDS[kind])} - _EXCLUDED
    if key in fields:
        return key
    raise KeyError(name)


def _plain(value: Any) -> Any:
    """A TOML value as a setup takes it (lists of numbers as tuples)."""
    if isinstance(value, list):
        return tuple(_plain(v) for v in value)
    return value


def _values(path: Path, group: str, name: str, spec: Any) -> list[Any]:
    """The values of a grid or zip axis: a list, or ``{linspace|logspace = [a, b, n]}``."""
    if isinstance(spec, list):
        values = [_plain(v) for v in spec]
    elif isinstance(spec, dict) and len(spec) == 1 and next(iter(spec)) in ("linspace", "logspace"):
        how, args = next(iter(spec.items()))
        if not (isinstance(args, list) and len(args) == 3):
            raise _fail(path, f"[{group}] {name}: {how} takes [start, stop, count], got {args!r}")
        start, stop, count = args
        if not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in args) or (
            not math.isfinite(start) or not math.isfinite(stop)
        ):
            raise _fail(path, f"[{group}] {name}: {how} needs finite numbers, got {args!r}")
        if int(count) != count or count < 1 or count > MAX_CELLS:
            raise _fail(path, f"[{group}] {name}: {how} count must be a whole number >= 1, "
                        f"got {count!r}")  # fmt: skip
        space = np.linspace if how == "linspace" else np.logspace
        values = [float(x) for x in space(start, stop, int(count))]
    else:
        raise _fail(
            path,
            f"[{group}] {name}: give a list of values or {{ linspace = [a, b, n] }} / "
            f"{{ logspace = [a, b, n] }}, got {spec!r}",
        )
    if not values:
        raise _fail(path, f"[{group}] {name}: the axis is empty")
    return values


def _random(path: Path, table: dict[str, Any]) -> list[tuple[str, list[Any]]]:
    """The random axes' draws: ``samples`` per axis from a seeded generator."""
    table = dict(table)
    seed = table.pop("seed", None)
    samples = table.pop("samples", None)
    if not isinstance(seed, int) or isinstance(seed, bool):
        raise _fail(path, f"[random] needs an integer seed, got {seed!r}")
    if not isinstance(samples, int) or isinstance(samples, bool) or not 1 <= samples <= MAX_CELLS:
        raise _fail(path, f"[random] needs samples = a whole number >= 1, got {samples!r}")
    if not table:
        raise _fail(path, "[random] has no axes")
    rng = np.random.default_rng(seed)
    out = []
    for name in sorted(table):  # sorted: the draws do not depend on the file's order
        dist = table[name]
        if not (isinstance(dist, dict) and len(dist) == 1):
            raise _fail(path, f"[random] {name}: give {{ uniform|normal|loguniform = [a, b] }}, "
                        f"got {dist!r}")  # fmt: skip
        how, args = next(iter(dist.items()))
        ok = (
            isinstance(args, list)
            and len(args) == 2
            and all(
                isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
                for x in args
            )
        )
        if not ok:
            raise _fail(path, f"[random] {name}: {how} takes two finite numbers, got {args!r}")
        a, b = float(args[0]), float(args[1])
        if how == "uniform":
            if not a < b:
                raise _fail(path, f"[random] {name}: uniform needs low < high, got {args!r}")
            draws = rng.uniform(a, b, samples)
        elif how == "normal":
            if not b > 0:
                raise _fail(path, f"[random] {name}: normal needs [mean, sd > 0], got {args!r}")
            draws = rng.normal(a, b, samples)
        elif how == "loguniform":
            if not 0 < a < b:
                raise _fail(path, f"[random] {name}: loguniform needs 0 < low < high, got {args!r}")
            draws = np.exp(rng.uniform(math.log(a), math.log(b), samples))
        else:
            raise _fail(path, f"[random] {name}: unknown distribution {how!r} "
                        "(uniform, normal, loguniform)")  # fmt: skip
        out.append((name, [float(x) for x in draws]))
    return out


def _build(kind: str, base: dict[str, Any], params: dict[str, Any]) -> Setup:
    """The setup of base options plus a cell's parameters (field -> value)."""
    fields: dict[str, Any] = {}
    integrator: dict[str, Any] = {}
    for fname, value in {**base, **params}.items():
        if fname.startswith("integrator."):
            integrator[fname.split(".", 1)[1]] = value
        elif fname.startswith("!"):
            fields[fname[1:]] = not value
        else:
            fields[fname] = value
    if integrator:
        _check_types(IntegratorOptions, integrator, "integrator.")
        fields["integrator"] = IntegratorOptions(**integrator)
    cls = KINDS[kind]
    _check_types(cls, fields)
    try:
        return cls(**fields)
    except (TypeError, ValueError) as exc:
        if isinstance(exc, SwingLegError):
            raise
        raise InvalidParameterError(f"{cls.__name__}: {exc}") from None


def _check_types(cls: type, fields: dict[str, Any], prefix: str = "") -> None:
    """Refuse a value of the wrong type for its field, naming both: a number where a number
    goes (a whole one for an integer; ``true`` is not a number), ``true``/``false`` for a
    flag, text for text (TOML would hand ``steps = "thirty"`` or ``steps = true`` on)."""
    hints = typing.get_type_hints(cls)
    for name, value in fields.items():
        hint = hints.get(name)
        if hint is None or value is None:
            continue
        union = typing.get_origin(hint) in (typing.Union, types.UnionType)
        allowed = set(typing.get_args(hint)) if union else {hint}
        allowed.discard(type(None))
        if bool in allowed:
            ok, what = isinstance(value, bool), "true or false"
        elif int in allowed and float not in allowed:
            ok, what = isinstance(value, int) and not isinstance(value, bool), "a whole number"
        elif float in allowed:
            ok = isinstance(value, int | float) and not isinstance(value, bool)
            what = "a number"
        elif str in allowed or any(typing.get_origin(a) is typing.Literal for a in allowed):
            ok, what = isinstance(value, str), "text"
        else:
            continue
        if not ok:
            shown = str(value).lower() if isinstance(value, bool) else repr(value)  # as TOML
            raise InvalidParameterError(f"{prefix}{name} = {shown}: must be {what}")


def setup_record(setup: Setup) -> dict[str, Any]:
    """A setup as JSON-ready data (nested dataclasses as dicts, tuples as lists)."""
    return json.loads(json.dumps(dataclasses.asdict(setup), default=str))


def cell_key(kind: str, setup: Setup, version: str, repetition: int) -> str:
    """The cell's key: a hash of its complete setup, the repetition and the package version."""
    doc = {"kind": kind, "setup": setup_record(setup), "version": version, "repeat": repetition}
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def read_spec(path: str | Path) -> SweepSpec:
    """Read, check and expand a sweep spec (raises :class:`SpecError` naming what is wrong)."""
    from swingleg_pin import __version__

    path = Path(path)
    text = read_text_file(path, "sweep spec", MAX_SPEC_BYTES)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise _fail(path, f"not valid TOML: {exc}") from None
    unknown = set(doc) - {"kind", "base", "grid", "zip", "random", "repeat"}
    if unknown:
        raise _fail(path, f"unknown table or key {sorted(unknown)[0]!r} (kind, repeat, base, "
                    "grid, zip, random)")  # fmt: skip
    kind = doc.get("kind")
    if kind not in KINDS:
        raise _fail(path, f"kind must be one of {sorted(KINDS)}, got {kind!r}")
    repeat = doc.get("repeat", 1)
    if not isinstance(repeat, int) or isinstance(repeat, bool) or not 1 <= repeat <= MAX_CELLS:
        raise _fail(path, f"repeat must be a whole number >= 1, got {repeat!r}")

    def field_of(section: str, name: str) -> str:
        try:
            return _resolve(kind, name)
        except KeyError:
            raise _fail(path, f"[{section}] {name}: not an option of '{kind}' runs") from None

    base_doc = doc.get("base", {})
    if not isinstance(base_doc, dict):
        raise _fail(path, "[base] must be a table")
    base = {field_of("base", k): _plain(v) for k, v in base_doc.items()}
    try:
        _build(kind, base, {})
        base_error = None
    except SwingLegError as exc:  # perhaps it needs an axis (a subject's height): see below
        base_error = exc

    axes: list[Axis] = []
    for group in ("grid", "zip"):
        table = doc.get(group, {})
        if not isinstance(table, dict):
            raise _fail(path, f"[{group}] must be a table")
        for name, spec in table.items():
            axes.append(Axis(name, field_of(group, name), tuple(_values(path, group, name, spec)),
                             group))  # fmt: skip
    zips = [a for a in axes if a.group == "zip"]
    if zips and len({len(a.values) for a in zips}) != 1:
        lengths = ", ".join(f"{a.name} {len(a.values)}" for a in zips)
        raise _fail(path, f"[zip] axes must have equal lengths, got {lengths}")
    if "random" in doc:
        if not isinstance(doc["random"], dict):
            raise _fail(path, "[random] must be a table")
        for name, draws in _random(path, doc["random"]):
            axes.append(Axis(name, field_of("random", name), tuple(draws), "random"))
    fields_seen: dict[str, str] = {}
    for a in axes:
        if a.field in fields_seen:
            raise _fail(path, f"axes {fields_seen[a.field]!r} and {a.name!r} set the same field")
        fields_seen[a.field] = a.name
    # the base with every axis at its first value; then each value on that: a refusal
    # names its axis and value
    first = {a.field: a.values[0] for a in axes if a.values}
    if base_error is not None:
        try:
            _build(kind, base, first)
        except SwingLegError:
            raise _fail(path, f"[base]: {base_error}") from None
    for a in axes:
        for value in a.values:
            try:
                _build(kind, base, first | {a.field: value})
            except SwingLegError as exc:
                raise _fail(path, f"[{a.group}] {a.name} = {value!r}: {exc}") from None

    grid = [a for a in axes if a.group == "grid"]
    dims: list[list[dict[str, Any]]] = [[{a.name: v} for v in a.values] for a in grid]
    if zips:
        dims.append([{a.name: a.values[i] for a in zips} for i in range(len(zips[0].values))])
    rand = [a for a in axes if a.group == "random"]
    if rand:
        dims.append([{a.name: a.values[i] for a in rand} for i in range(len(rand[0].values))])
    count = math.prod(len(d) for d in dims) * repeat
    if count > MAX_CELLS:
        raise _fail(path, f"{count} cells, more than the limit of {MAX_CELLS}")
    by_name = {a.name: a for a in axes}
    cells: list[Cell] = []
    for combo in itertools.product(*dims):
        params: dict[str, Any] = {}
        for part in combo:
            params.update(part)
        fields = {by_name[n].field: v for n, v in params.items()}
        try:
            setup = _build(kind, base, fields)
        except SwingLegError as exc:
            where = ", ".join(f"{n} = {v!r}" for n, v in params.items())
            raise _fail(path, f"cell ({where}): {exc}") from None
        for r in range(repeat):
            row = dict(params)
            if repeat > 1:
                row["repeat"] = r
            cells.append(Cell(len(cells), row, setup, cell_key(kind, setup, __version__, r)))
    norm = {
        "kind": kind,
        "base": base,
        "axes": [[a.name, a.field, list(a.values), a.group] for a in axes],
        "repeat": repeat,
    }
    digest = hashlib.sha256(json.dumps(norm, sort_keys=True, default=str).encode()).hexdigest()
    return SweepSpec(path, text, kind, base, tuple(axes), repeat, digest[:20], cells)
