"""The command line's options, built from the option tables, and setups built from options.

The options that set a run's fields are declared once, in
:mod:`swingleg_pin.experiments.options` (flag, value, range, help, field); the
command line's own options (output, replay, viewer) are declared here the same
way. :func:`add_options` turns a table into argparse options: a setup option
has ``default=argparse.SUPPRESS`` and its help quotes the dataclass's default,
and a setup is built from the options given only (:func:`tracking_setup`,
:func:`passive_setup`, :func:`consensus_setup`), so every default lives in one
place, the setup dataclasses. Every numeric option is checked when it is
parsed (:func:`number`).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, NoReturn

from swingleg_pin import limits
from swingleg_pin.experiments.consensus import ConsensusSetup
from swingleg_pin.experiments.legs import leg_shape_options
from swingleg_pin.experiments.options import (
    CONSENSUS_OPTIONS,
    PASSIVE_OPTIONS,
    SUBJECT_OPTIONS,
    TRACKING_OPTIONS,
    Option,
    fields_of,
    table,
)
from swingleg_pin.experiments.passive import PassiveSetup
from swingleg_pin.experiments.tracking import Case, TrackingSetup
from swingleg_pin.reference.files import GaitColumns
from swingleg_pin.simulation.records import IntegratorOptions

SUPPRESS = argparse.SUPPRESS

#: Options that set a TrackingSetup field: option dest -> field.
TRACKING_FIELDS = fields_of(TRACKING_OPTIONS)
#: Options that set a PassiveSetup field.
PASSIVE_FIELDS = fields_of(PASSIVE_OPTIONS)
#: Options that set an IntegratorOptions field (tracking and passive runs).
INTEGRATOR_FIELDS = fields_of(TRACKING_OPTIONS, "integrator")
#: Options that set a GaitColumns field.
COLUMN_FIELDS = fields_of(TRACKING_OPTIONS, "columns")
#: Options that set a ConsensusSetup field.
CONSENSUS_FIELDS = fields_of(CONSENSUS_OPTIONS)


def default(cls: type, name: str) -> Any:
    """The default of field ``name`` of dataclass ``cls``."""
    field = {f.name: f for f in dataclasses.fields(cls)}[name]
    if field.default_factory is not dataclasses.MISSING:
        return field.default_factory()
    return field.default


# ------------------------------------------------------------------ types
def number(
    bounds: tuple[float, float] | None = None,
    *,
    positive: bool = False,
    integer: bool = False,
    nonzero: bool = False,
) -> Callable[[str], float]:
    """An argparse type: a finite number (within ``bounds``, > 0, or != 0), checked at parse."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
        if integer:
            if value != int(value):
                raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}")
            value = int(value)
        if positive and value <= 0:
            raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
        if nonzero and value == 0:
            raise argparse.ArgumentTypeError(f"must not be 0, got {text!r}")
        if bounds is not None and not bounds[0] <= value <= bounds[1]:
            raise argparse.ArgumentTypeError(
                f"must be in [{bounds[0]:g}, {bounds[1]:g}], got {text!r}"
            )
        return value

    parse.__name__ = "number"
    return parse


def times(text: str) -> tuple[float, ...]:
    """An argparse type: comma-separated increasing finite times (s)."""
    parse = number()
    try:
        values = tuple(parse(part) for part in text.split(","))
    except argparse.ArgumentTypeError as exc:
        raise argparse.ArgumentTypeError(f"times in s separated by commas: {exc}") from None
    if len(values) < 2 or any(b <= a for a, b in zip(values, values[1:], strict=False)):
        raise argparse.ArgumentTypeError(f"at least 2 increasing times (s), got {text!r}")
    return values


def out_dir(text: str) -> str:
    """An argparse type for ``--out``: a non-empty path."""
    if not text.strip():
        raise argparse.ArgumentTypeError("must name a directory, got an empty string")
    return text


def html_path(text: str) -> str:
    """An argparse type for ``--html``: a file path that can be written (checked at parse)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("must name a file, got an empty string")
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text} is a directory, not a file")
    parent = next((p for p in [path.parent, *path.parent.parents] if p.exists()), Path("."))
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f"cannot write {text}: {parent} is not writable")
    if path.exists() and not os.access(path, os.W_OK):
        raise argparse.ArgumentTypeError(f"cannot write {text}: the file is read-only")
    return text


def torque_limit(text: str) -> str | float:
    """An argparse type: ``urdf`` or a limit > 0 (N m, and N for prismatic joints)."""
    if text == "urdf":
        return text
    try:
        return number(positive=True)(text)
    except argparse.ArgumentTypeError as exc:
        raise argparse.ArgumentTypeError(f"not 'urdf' or a limit: {exc}") from None


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (no usage dump)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def angles(text: str) -> tuple[float, ...]:
    """An argparse type: comma-separated finite numbers (angles in rad, or rates in rad/s)."""
    parse = number()
    try:
        return tuple(parse(part) for part in text.split(","))
    except argparse.ArgumentTypeError as exc:
        raise argparse.ArgumentTypeError(f"numbers separated by commas: {exc}") from None


# ------------------------------------------------------- the command's own
def run_output_options(out_default: str) -> dict[str, Option]:
    """Where a run goes (``--out``, ``--no-figures``) and its replay (``--play``, ``--html``)."""
    return table(
        Option("--out", "output directory", kind="text", metavar="DIR", default=out_default),
        Option("--no-figures", "skip the figures", kind="flag", default=False),
        Option("--play", "replay the run in the meshcat viewer", kind="flag", default=False),
        Option("--html", "also write the replay as offline HTML", metavar="FILE"),
        *view_options("--replay-speed").values(),
    )


def view_options(speed_flag: str = "--speed") -> dict[str, Option]:
    """Replay and serving options."""
    return table(
        Option(speed_flag, "replay speed (1 = real time)", kind="number", default=1.0,
               bounds=limits.REPLAY_SPEED_RANGE, dest_name="replay_speed"),
        Option("--fps", "animation frames per second", kind="number", bounds=limits.FPS_RANGE,
               default=30.0),
        Option("--max-frames", f"refuse replays with more frames (default {limits.MAX_FRAMES})",
               kind="number", positive=True, integer=True, default=limits.MAX_FRAMES),
        Option("--port", "HTTP port of the viewer (default: first free >= 7000)", kind="number",
               bounds=(1, 65535), integer=True),
        Option("--keep-serving", "serve until Ctrl-C", kind="flag", default=False),
        Option("--serve-s", "seconds to serve (default: the replay + 2 s)", kind="number",
               bounds=limits.SERVE_RANGE_S),
    )  # fmt: skip


FIGURE_OPTIONS = table(
    Option("--svg", "also write SVG figures", kind="flag", default=False),
)
TRACKING_COMMAND_OPTIONS = table(
    Option("--quiet", "no progress bar", kind="flag", default=False),
)


# ------------------------------------------------------------ the builder
def _argparse_type(o: Option) -> Callable[[str], Any] | None:
    if o.kind == "number":
        return number(o.bounds, positive=o.positive, integer=o.integer, nonzero=o.nonzero)
    if o.kind == "times":
        return times
    if o.kind == "numbers":
        return angles
    if o.kind == "torque_limit":
        return torque_limit
    if o.flag == "--out":
        return out_dir
    if o.flag == "--html":
        return html_path
    return None


def _help(o: Option, records: dict[str, type]) -> str | None:
    if o.field is None or "{" not in o.help:
        return o.help or None
    value = default(records[o.record], o.field)
    csv = ",".join(f"{x:g}" for x in value) if isinstance(value, tuple) else ""
    return o.help.format(default=value, default_csv=csv)


def add_options(p: argparse.ArgumentParser, options: dict[str, Option], setup: type) -> None:
    """Add a table's options to ``p``; help quotes the defaults of ``setup`` (and of its
    integrator and gait columns)."""
    records = {"setup": setup, "integrator": IntegratorOptions, "columns": GaitColumns}
    groups: dict[str, Any] = {}
    for o in options.values():
        target: Any = p
        if o.group is not None:
            if o.group not in groups:
                groups[o.group] = p.add_argument_group(o.group)
            target = groups[o.group]
        kw: dict[str, Any] = {"help": _help(o, records)}
        kw["default"] = SUPPRESS if o.field is not None else o.default
        if o.dest != o.flag.removeprefix("--").replace("-", "_"):
            kw["dest"] = o.dest
        if o.kind == "flag":
            target.add_argument(o.flag, action="store_true", **kw)
            continue
        if o.choices is not None:
            kw["choices"] = o.choices
        if o.metavar is not None:
            kw["metavar"] = o.metavar
        kind = _argparse_type(o)
        if kind is not None:
            kw["type"] = kind
        target.add_argument(o.flag, **kw)


def add_subject_options(p: argparse.ArgumentParser) -> None:
    """The subject of ``--leg anthropometric`` (height, mass, sex and table), and the hip
    and knee joints of a ``--leg`` URDF file or robot (``--hip``, ``--knee``)."""
    add_options(p, SUBJECT_OPTIONS, TrackingSetup)


def add_tracking_options(p: argparse.ArgumentParser, out_default: str) -> None:
    """Every option of a tracking run (``track`` and ``demo``)."""
    add_options(p, TRACKING_OPTIONS, TrackingSetup)
    add_options(p, run_output_options(out_default), TrackingSetup)
    add_options(p, FIGURE_OPTIONS | TRACKING_COMMAND_OPTIONS, TrackingSetup)


def add_passive_options(p: argparse.ArgumentParser) -> None:
    """Every option of a passive swing (``swing``)."""
    add_options(p, PASSIVE_OPTIONS, PassiveSetup)
    add_options(p, run_output_options("runs/swing") | FIGURE_OPTIONS, PassiveSetup)


def add_consensus_options(p: argparse.ArgumentParser) -> None:
    """Every option of a consensus run."""
    add_options(p, CONSENSUS_OPTIONS, ConsensusSetup)
    add_options(p, run_output_options("runs/consensus"), ConsensusSetup)


def add_view_options(p: argparse.ArgumentParser, speed_flag: str = "--speed") -> None:
    """Replay and serving options."""
    add_options(p, view_options(speed_flag), TrackingSetup)


# ------------------------------------------------------------------ setups
def _given(args: argparse.Namespace, options: dict[str, Option], record: str) -> dict[str, Any]:
    """``field -> value`` of the options of ``record`` given on the command line."""
    out: dict[str, Any] = {}
    for dest, o in options.items():
        if o.field is not None and o.record == record and hasattr(args, dest):
            out[o.field] = o.value_of(getattr(args, dest))
    return out


def _with_records(args: argparse.Namespace, options: dict[str, Option]) -> dict[str, Any]:
    """The setup fields given, with the integrator and gait columns given as records."""
    fields = _given(args, options, "setup")
    columns = _given(args, options, "columns")
    if columns:
        fields["gait_columns"] = GaitColumns(**columns)
    integrator = _given(args, options, "integrator")
    if integrator:
        fields["integrator"] = IntegratorOptions(**integrator)
    return fields


def tracking_setup(args: argparse.Namespace, case: Case) -> TrackingSetup:
    """The :class:`TrackingSetup` of the options given (every other field its default)."""
    return TrackingSetup(case=case, **_with_records(args, TRACKING_OPTIONS))


def passive_setup(args: argparse.Namespace) -> PassiveSetup:
    """The :class:`PassiveSetup` of the options given (every other field its default)."""
    return PassiveSetup(**_with_records(args, PASSIVE_OPTIONS))


def consensus_setup(args: argparse.Namespace) -> ConsensusSetup:
    """The :class:`ConsensusSetup` of the options given (every other field its default)."""
    return ConsensusSetup(**_given(args, CONSENSUS_OPTIONS, "setup"))


def subject_fields(args: argparse.Namespace) -> dict[str, Any]:
    """The setup fields of the subject and leg-joint options given."""
    return _given(args, SUBJECT_OPTIONS, "setup")


def leg_load_options(args: argparse.Namespace, leg: str) -> dict[str, Any]:
    """``load_leg`` options of leg ``leg`` from the subject options given (``info``, ``view``);
    refused for a leg that is not ``anthropometric``."""
    return leg_shape_options(leg, subject_fields(args))
