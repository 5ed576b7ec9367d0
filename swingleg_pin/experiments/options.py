"""The options of the runs: one declaration per option, read by the command line and the sweeps.

Each :class:`Option` says how an option is written (``--stop-k``), what it
takes (a number in a range, a choice, a flag, ...), its help text, and the
field it sets: of the run's setup (:class:`~swingleg_pin.experiments.tracking.TrackingSetup`,
:class:`~swingleg_pin.experiments.passive.PassiveSetup`,
:class:`~swingleg_pin.experiments.consensus.ConsensusSetup`), of its integrator
(:class:`~swingleg_pin.simulation.IntegratorOptions`) or of its gait file's columns
(:class:`~swingleg_pin.reference.GaitColumns`). Defaults are not written here:
they are the dataclasses' own, quoted into the help (``{default}``) when the
parser is built, so ``--help``, a setup built from options and a sweep cell
all read one default. The command line (:mod:`swingleg_pin.cli.options`) turns
these tables into argparse options; the sweep specs (:mod:`swingleg_pin.sweep.spec`)
take the same names as keys (:func:`sweep_aliases`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from swingleg_pin import limits
from swingleg_pin.models.anthropometry import HEIGHT_RANGE_M, MASS_RANGE_KG, SEXES, TABLES

#: What an option takes: free text, a number (see the bounds), a flag, one of ``choices``,
#: comma-separated increasing times (s), comma-separated numbers, ``urdf`` or a number.
ValueKind = Literal["text", "number", "flag", "choice", "times", "numbers", "torque_limit"]
#: The record an option's field belongs to.
Record = Literal["setup", "integrator", "columns"]


@dataclass(frozen=True)
class Option:
    """One option of a command.

    Attributes:
        flag: as written (``"--stop-k"``); dest: its attribute name (default: the flag's).
        help: help text; ``{default}`` is replaced by the field's default when the
            parser is built (format specs such as ``{default:g}`` work).
        field: the field the option sets (``None``: the command's own option).
        record: the record of the field (the setup, its integrator or its gait columns).
        kind: what the option takes (:data:`ValueKind`).
        bounds, positive, integer, nonzero: checks of a number.
        choices: the accepted words of a choice.
        metavar: the help's name of the value.
        sets: for a flag, the field's value when the flag is given (default True);
            for a choice, a map from each word to the field's value (default the word).
        group: the help's group title (``None``: the command's options).
        default: the parsed default of a command's own option (setup options have
            none: an option not given leaves the setup's field at its default).
    """

    flag: str
    help: str
    field: str | None = None
    record: Record = "setup"
    kind: ValueKind = "text"
    bounds: tuple[float, float] | None = None
    positive: bool = False
    integer: bool = False
    nonzero: bool = False
    choices: tuple[str, ...] | None = None
    metavar: str | None = None
    sets: object = True
    group: str | None = None
    default: object = None
    dest_name: str | None = None

    @property
    def dest(self) -> str:
        """The option's attribute name (``--stop-k`` -> ``stop_k``)."""
        return self.dest_name or self.flag.removeprefix("--").replace("-", "_")

    def value_of(self, parsed: object) -> object:
        """The field's value for the option's parsed value."""
        if self.kind == "flag":
            return self.sets
        if self.kind == "choice" and isinstance(self.sets, dict):
            return self.sets[parsed]
        return parsed


def table(*options: Option) -> dict[str, Option]:
    """Options by dest, in order (a dest declared twice is a mistake)."""
    out: dict[str, Option] = {}
    for o in options:
        if o.dest in out:
            raise ValueError(f"option {o.flag} declared twice")
        out[o.dest] = o
    return out


def fields_of(options: dict[str, Option], record: Record = "setup") -> dict[str, str]:
    """``dest -> field`` of the options that set a field of ``record``."""
    return {d: o.field for d, o in options.items() if o.field is not None and o.record == record}


def sweep_aliases(options: dict[str, Option]) -> dict[str, str]:
    """The sweep keys of a kind's options: ``dest -> field`` (``"integrator.FIELD"`` for the
    integrator's, ``"!FIELD"`` for a flag that clears a field). Gait-column options and flags
    that set another value (``--leg-stop``) are not sweep keys."""
    out = {}
    for d, o in options.items():
        if o.field is None or o.record == "columns":
            continue
        if o.kind == "flag":
            if o.sets is False:
                out[d] = "!" + o.field
            elif o.sets is True:
                out[d] = o.field
            continue
        out[d] = ("integrator." if o.record == "integrator" else "") + o.field
    return out


# --------------------------------------------------------------- shared options
SUBJECT = "subject (--leg anthropometric)"
CHAIN = "leg joints (--leg URDF or robot)"
SUBJECT_OPTIONS = table(
    Option("--height", "the subject's height (m)", "subject_height", kind="number",
           bounds=HEIGHT_RANGE_M, group=SUBJECT),
    Option("--mass", "the subject's body mass (kg)", "subject_mass", kind="number",
           bounds=MASS_RANGE_KG, group=SUBJECT),
    Option("--sex", "male (default) or female", "subject_sex", kind="choice", choices=SEXES,
           group=SUBJECT),
    Option("--table", "anthropometric table: de_leva (1996, default) or winter (2009)",
           "subject_table", kind="choice", choices=TABLES, group=SUBJECT),
    Option("--hip", "the hip joint (reduces a full model)", "hip_joint", metavar="JOINT",
           group=CHAIN),
    Option("--knee", "the knee joint", "knee_joint", metavar="JOINT", group=CHAIN),
)  # fmt: skip

GAIT_FILE_OPTIONS = table(
    Option("--hip-column", "gait file: hip flexion column ({default})", "hip_flexion",
           "columns"),
    Option("--knee-column", "gait file: knee angle column ({default})", "knee", "columns"),
    Option("--time-column", "gait file: time column (default: time, time_s or %%)", "time",
           "columns"),
    Option("--hip-sign", "hip flexion = sign x column (default {default:g})", "hip_sign",
           "columns", kind="number", nonzero=True),
    Option("--knee-sign",
           "knee flexion = sign x column (default {default:g}: OpenSim's knee_angle)",
           "knee_sign", "columns", kind="number", nonzero=True),
    Option("--angle-unit", "gait file angles (default: from the file)", "degrees", "columns",
           kind="choice", choices=("deg", "rad"), sets={"deg": True, "rad": False}),
    Option("--pelvis-tilt-column",
           "gait file: pelvis tilt column, added to the thigh angle (default: pelvis upright)",
           "pelvis_tilt", "columns", metavar="NAME"),
    Option("--pelvis-tilt-sign", "posterior tilt = sign x column (default {default:g}: OpenSim's)",
           "pelvis_tilt_sign", "columns", kind="number", nonzero=True),
    Option("--pelvis-forward-column",
           "gait file: pelvis forward position (m): case B's hip speed and oscillation",
           "pelvis_forward", "columns", metavar="NAME"),
    Option("--pelvis-up-column",
           "gait file: pelvis height (m), its oscillation moves the hip in case B", "pelvis_up",
           "columns", metavar="NAME"),
    Option("--ankle-column",
           "gait file: ankle angle column for a leg with an ankle (with --ankle for human)",
           "ankle", "columns", metavar="NAME"),
    Option("--ankle-sign",
           "dorsiflexion = sign x column (default {default:g}: OpenSim's ankle_angle)",
           "ankle_sign", "columns", kind="number", nonzero=True),
    Option("--follow",
           "a gait file: its mean cycle over all strides (default), or the trial itself",
           "follow", kind="choice", choices=("cycle", "trial")),
    Option("--stride-starts",
           "a gait file: stride start times (s), instead of detecting the strides",
           "stride_starts", kind="times", metavar="T1,T2,..."),
    Option("--accept-poor-fit",
           f"run even if the reference misses the file by > {limits.RESIDUAL_REFUSE_DEG:g} deg",
           "accept_poor_fit", kind="flag"),
    Option("--smoothing-hz", "--follow trial: smoothing spline cutoff (default {default:g} Hz)",
           "smoothing_hz", kind="number", positive=True),
    Option("--format", "read a gait file of another extension (.txt, .dat, ...) as this format",
           "gait_format", kind="choice", choices=("csv", "mot", "sto"), dest_name="gait_format"),
)  # fmt: skip

STOP_OPTIONS = table(
    Option("--r", "stop sharpness r, 1/rad (default {default:g})", "sharpness", kind="number",
           bounds=limits.SHARPNESS_RANGE),
    Option("--stop-k", "stop stiffness k, N m/rad (default {default:g}, Table 1)",
           "stop_stiffness", kind="number", bounds=limits.STOP_STIFFNESS_RANGE),
    Option("--stop-c", "stop damping c, N m s/rad (default {default:g}, Table 1)",
           "stop_damping", kind="number", bounds=limits.STOP_DAMPING_RANGE),
    Option("--switch", "", "switch", kind="choice", choices=("smooth", "exact")),
)  # fmt: skip

INTEGRATOR_OPTIONS = table(
    Option("--rtol", "integrator rtol (default {default:g})", "rtol", "integrator",
           kind="number", bounds=limits.RTOL_RANGE),
    Option("--atol", "integrator atol (default {default:g})", "atol", "integrator",
           kind="number", bounds=limits.ATOL_RANGE),
    Option("--dt", "output sample spacing, s (default {default:g})", "output_dt", "integrator",
           kind="number", positive=True),
)  # fmt: skip


def limit_options(record: Record) -> dict[str, Option]:
    """``--max-samples`` and ``--max-rhs``, fields of ``record`` (the integrator, or a
    consensus setup's own)."""
    return table(
        Option("--max-samples",
               f"refuse runs with more output samples (default {limits.MAX_SAMPLES})",
               "max_samples", record, kind="number", positive=True, integer=True),
        Option("--max-rhs",
               f"end a run after this many right-hand sides (default {limits.RHS_BUDGET_BASE} "
               f"+ {limits.RHS_BUDGET_PER_S} per simulated second)",
               "max_rhs_evaluations", record, kind="number", positive=True, integer=True),
    )  # fmt: skip


STOP_DEG = Option(
    "--stop-deg", "knee flexion (deg) at which the stop engages (default {default:g})",
    "stop_deg", kind="number", bounds=limits.STOP_FLEXION_RANGE_DEG,
)  # fmt: skip

# ------------------------------------------------------------------ tracking
TRACKING_OPTIONS = table(
    Option("--leg", "leg (default: fixed for A, movable for B)", "leg", metavar="NAME|URDF"),
    Option("--gait", "gait: normal, .mot/.sto/.csv, .json (default {default})", "gait",
           metavar="normal|FILE"),
    *GAIT_FILE_OPTIONS.values(),
    Option("--ankle", "human, anthropometric or Talos leg: keep its ankle joint", "ankle",
           kind="flag"),
    *SUBJECT_OPTIONS.values(),
    Option("--strides", "strides to simulate (default 1; not with --follow trial)", "strides",
           kind="number", positive=True),
    Option("--stride-s", "stride duration in s (default: the gait's, else 1.1); refits a gait file",
           "stride_s", kind="number", bounds=limits.STRIDE_RANGE_S),
    Option("--speed", "hip-origin speed, case B (m/s; default: the slope of "
           "--pelvis-forward-column, else 1.3)", "speed", kind="number",
           bounds=limits.SPEED_RANGE),
    STOP_DEG,
    Option("--leg-stop", "keep the leg's own stop angle (straight knee)", "stop_deg",
           kind="flag", sets=None, dest_name="leg_stop"),
    Option("--no-impact-compensation", "leave the knee stop out of the controller's model",
           "impact_compensation", kind="flag", sets=False, dest_name="no_impact_compensation"),
    Option("--mismatch", "controller model masses and lengths off by this fraction (e.g. 0.1)",
           "mismatch", kind="number", bounds=(-0.89, 9.99)),
    Option("--omega", "error dynamics natural frequency, rad/s (default {default:g})",
           "natural_frequency", kind="number", bounds=limits.NATURAL_FREQUENCY_RANGE),
    Option("--zeta", "error dynamics damping ratio (default {default:g})", "damping_ratio",
           kind="number", bounds=limits.DAMPING_RATIO_RANGE),
    Option("--torque-limit", "'urdf' or a limit in N m (and N)", "torque_limit",
           kind="torque_limit"),
    *STOP_OPTIONS.values(),
    *INTEGRATOR_OPTIONS.values(),
    *limit_options("integrator").values(),
)  # fmt: skip

# ------------------------------------------------------------------- passive
PASSIVE_OPTIONS = table(
    Option("--leg", "a fixed-hip leg (default {default})", "leg", metavar="NAME|URDF"),
    Option("--theta0", "initial absolute angles, rad, from the downward vertical (seed 000's "
           "theta; default {default_csv})", "theta0", kind="numbers", metavar="A,B"),
    Option("--thetadot0", "initial absolute angular rates, rad/s (default 0)", "thetadot0",
           kind="numbers", metavar="A,B"),
    Option("--duration", "simulated time, s (default {default:g})", "duration", kind="number",
           positive=True),
    Option("--stop-deg",
           "knee flexion (deg) at which the stop engages (default: the leg's, a straight knee)",
           "stop_deg", kind="number", bounds=limits.STOP_FLEXION_RANGE_DEG),
    *SUBJECT_OPTIONS.values(),
    *STOP_OPTIONS.values(),
    *INTEGRATOR_OPTIONS.values(),
    *limit_options("integrator").values(),
)  # fmt: skip

# ----------------------------------------------------------------- consensus
CONSENSUS_OPTIONS = table(
    Option("--leg", "(default {default})", "leg", metavar="NAME|URDF"),
    Option("--graph", "(default {default})", "graph", metavar="path|complete|FILE"),
    Option("--alpha", "velocity coupling ({default:g})", "alpha", kind="number",
           bounds=limits.CONSENSUS_ALPHA_RANGE),
    Option("--beta", "Laplacian scale ({default:g})", "beta", kind="number",
           bounds=limits.CONSENSUS_BETA_RANGE),
    Option("--scenario", "", "scenario", kind="choice", choices=("step", "sine", "gait")),
    Option("--mode", "", "mode", kind="choice", choices=("linear", "relinearize", "exact")),
    Option("--duration", "s (default 5, or one stride for gait)", "duration", kind="number",
           positive=True),
    Option("--initial", "start at the default point, or seed 001's initial condition 1",
           "initial", kind="choice", choices=("rest", "offset")),
    Option("--agents", "", "agents", kind="choice", choices=("absolute", "joint")),
    Option("--control-period", "s (default {default:g})", "control_period", kind="number",
           bounds=limits.CONTROL_PERIOD_RANGE_S),
    Option("--torque-limit", "symmetric limit, N m", "torque_limit", kind="number",
           positive=True),
    Option("--ankle", "human, anthropometric or Talos leg: keep the ankle (3 agents)", "ankle",
           kind="flag"),
    Option("--stop-deg", "knee stop flexion, gait (deg; default {default:g})", "stop_deg",
           kind="number", bounds=limits.STOP_FLEXION_RANGE_DEG),
    *SUBJECT_OPTIONS.values(),
    *limit_options("setup").values(),
)  # fmt: skip

#: Each run kind's options (the sweep kinds' names).
KIND_OPTIONS = {
    "track": TRACKING_OPTIONS,
    "passive": PASSIVE_OPTIONS,
    "consensus": CONSENSUS_OPTIONS,
}
