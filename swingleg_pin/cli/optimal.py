"""The ``optimal`` command: least-effort, tracking, frequency and co-design swings.

``swingleg optimal --case A|B --problem effort|track|frequency|codesign [--knots N]
[--torque-limit T] [--gait FILE] --out DIR`` writes ``DIR/summary.json`` (the
contract: docs/optimal.md), ``DIR/result.npz`` (the replay of the optimal torques in
``simulate``, for ``swingleg view --result``) and the figures in ``DIR/figures``.

Exit codes: 0 converged and replayed within 0.05 of the target (or
``--accept-unconverged``); 1 the solver stopped without converging, or the replay of its
torques ends farther (the summary is written, ``success: false`` and ``failure`` says
why); 2 bad input or a swing the torque limit cannot reach (one line, nothing written).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from pathlib import Path
from typing import Any

from swingleg_pin.cli.options import number, out_dir

PROBLEMS = ("effort", "track", "frequency", "codesign")
#: The co-design grid's defaults: stop stiffness (N m/rad) and damping (N m s/rad).
DEFAULT_STIFFNESS_GRID = (10.0, 42.0, 150.0)
DEFAULT_DAMPING_GRID = (0.5, 2.4, 8.0)


def _numbers(text: str) -> tuple[float, ...]:
    """An argparse type: comma-separated positive finite numbers."""
    parse = number(positive=True)
    try:
        values = tuple(parse(part) for part in text.split(","))
    except argparse.ArgumentTypeError as exc:
        raise argparse.ArgumentTypeError(f"positive numbers separated by commas: {exc}") from None
    if len(values) < 2:
        raise argparse.ArgumentTypeError(f"at least 2 values, got {text!r}")
    return values


def add_optimal_options(p: argparse.ArgumentParser) -> None:
    """The ``optimal`` command's options."""
    p.add_argument("--case", choices=("A", "B"), default="A", help="seed 000's case (default A)")
    p.add_argument("--problem", choices=PROBLEMS, default="effort",
                   help="effort (least effort), track, frequency (0.4-1.2 Hz sweep) or "
                   "codesign (stop k x c grid on Dask); default effort")  # fmt: skip
    p.add_argument("--knots", type=number(positive=True, integer=True), default=None,
                   help="knot intervals over the swing (default: one per 10 ms; at most 5000)",
                   )  # fmt: skip
    p.add_argument("--torque-limit", type=number(positive=True), default=None,
                   help="symmetric limit on every torque (N m; N on the hip origin)")  # fmt: skip
    p.add_argument("--gait", default="normal",
                   help="'normal', a gait file (.mot, .sto, .csv) or a coefficient file "
                   "(.json, as the package ships)")  # fmt: skip
    p.add_argument("--max-iterations", type=number(positive=True, integer=True), default=None,
                   help="solver iterations per stage (default 200)")  # fmt: skip
    p.add_argument("--frequencies", type=_numbers, default=None,
                   help="--problem frequency: swing frequencies in Hz (0.05 to 10), "
                   "comma-separated (default 0.4,0.5,...,1.2)")  # fmt: skip
    p.add_argument("--stiffness-grid", type=_numbers, default=None,
                   help="--problem codesign: stop stiffness values k (N m/rad), comma-separated "
                   "(default 10,42,150)")  # fmt: skip
    p.add_argument("--damping-grid", type=_numbers, default=None,
                   help="--problem codesign: stop damping values c (N m s/rad), comma-separated "
                   "(default 0.5,2.4,8)")  # fmt: skip
    p.add_argument("--workers", type=number(positive=True, integer=True), default=None,
                   help="--problem codesign: local Dask worker processes (default: the cores)",
                   )  # fmt: skip
    p.add_argument("--accept-unconverged", action="store_true",
                   help="exit 0 even when the solver stops without converging or its replay "
                   "ends more than 0.05 (rad, rad/s) from the target")  # fmt: skip
    p.add_argument("--verbose", action="store_true", help="a line per solver iteration")
    p.add_argument("--no-figures", action="store_true", help="write no figures")
    p.add_argument("--out", type=out_dir, required=True, help="output directory")


def check_optimal_args(args: argparse.Namespace) -> None:
    """Refuse options the problem does not use, and values past their bounds (one line)."""
    from swingleg_pin.errors import InvalidParameterError
    from swingleg_pin.limits import OPTIMAL_MAX_KNOTS, SWING_FREQUENCY_RANGE_HZ

    for name, problem in (("frequencies", "frequency"), ("stiffness_grid", "codesign"),
                          ("damping_grid", "codesign"), ("workers", "codesign")):  # fmt: skip
        if getattr(args, name) is not None and args.problem != problem:
            raise InvalidParameterError(
                f"--{name.replace('_', '-')} needs --problem {problem} (got --problem "
                f"{args.problem})"
            )
    if args.knots is not None and args.knots > OPTIMAL_MAX_KNOTS:
        raise InvalidParameterError(
            f"--knots must be at most {OPTIMAL_MAX_KNOTS}, got {args.knots:g}"
        )
    lo, hi = SWING_FREQUENCY_RANGE_HZ
    for f in args.frequencies or ():
        if not lo <= f <= hi:
            raise InvalidParameterError(
                f"--frequencies: {f:g} Hz is outside {lo:g} to {hi:g} Hz (a swing of "
                f"{1 / f:.3g} s)"
            )


def _setup(args: argparse.Namespace, problem: str) -> Any:
    from swingleg_pin.optimal.solve import SolverOptions
    from swingleg_pin.optimal.swing import OptimalSetup

    solver = SolverOptions()
    if args.max_iterations is not None:
        solver = dataclasses.replace(solver, max_iterations=args.max_iterations)
    return OptimalSetup(
        case=args.case,
        problem="track" if problem == "track" else "effort",
        gait=args.gait,
        knots=args.knots,
        torque_limit=args.torque_limit,
        solver=solver,
    )


def _progress(stage: int, iteration: int, cost: float, stop: float, step: float) -> None:
    print(
        f"stage {stage} iteration {iteration:4d}  cost {cost:.9g}  "
        f"stop {stop:.3e}  step {step:.3g}",
        flush=True,
    )


def _stiffness(args: argparse.Namespace) -> tuple[float, ...]:
    return args.stiffness_grid or DEFAULT_STIFFNESS_GRID


def _damping(args: argparse.Namespace) -> tuple[float, ...]:
    return args.damping_grid or DEFAULT_DAMPING_GRID


def _codesign(args: argparse.Namespace, setup: Any, out: Path) -> dict[str, Any]:
    """The stop's k x c grid as a sweep of kind ``optimal`` on Dask; the grid and its optimum."""
    import numpy as np

    from swingleg_pin.sweep.execute import run_sweep
    from swingleg_pin.sweep.spec import read_spec
    from swingleg_pin.sweep.table import load

    base = {"case": setup.case, "problem": "effort", "gait": setup.gait}
    if setup.knots is not None:
        base["knots"] = setup.knots
    if setup.torque_limit is not None:
        base["torque_limit"] = setup.torque_limit
    lines = ['kind = "optimal"', "", "[base]"]
    lines += [f"{k} = {v!r}" if not isinstance(v, str) else f'{k} = "{v}"' for k, v in base.items()]
    lines += ["", "[grid]"]
    lines.append(f"stop_stiffness = {list(_stiffness(args))!r}")
    lines.append(f"stop_damping = {list(_damping(args))!r}")
    spec_path = out / "codesign_sweep.toml"
    out.mkdir(parents=True, exist_ok=True)
    spec_path.write_text("\n".join(lines) + "\n")
    spec = read_spec(spec_path)
    run_sweep(spec, out / "codesign_sweep", workers=args.workers, progress=False)
    df = load(out / "codesign_sweep")
    k_values, c_values = list(_stiffness(args)), list(_damping(args))
    effort = np.full((len(k_values), len(c_values)), np.nan)
    rows = []
    for rec in df.to_dict("records"):
        i, j = k_values.index(rec["stop_stiffness"]), c_values.index(rec["stop_damping"])
        ok = rec["status"] == "ok" and bool(rec.get("converged"))
        if ok:
            effort[i, j] = rec["effort_optimal"]
        rows.append(
            {
                "stop_stiffness": rec["stop_stiffness"],
                "stop_damping": rec["stop_damping"],
                "status": rec["status"],
                "error": rec.get("error"),
                "converged": bool(rec.get("converged")) if rec["status"] == "ok" else False,
                "effort": None if rec["status"] != "ok" else float(rec["effort_optimal"]),
                "cost": None if rec["status"] != "ok" else float(rec["cost"]),
            }
        )
    optimum = None
    if np.isfinite(effort).any():
        best_k, best_c = (int(n) for n in np.unravel_index(np.nanargmin(effort), effort.shape))
        optimum = {
            "stop_stiffness": k_values[best_k],
            "stop_damping": c_values[best_c],
            "effort": float(effort[best_k, best_c]),
        }
    return {
        "stop_stiffness": k_values,
        "stop_damping": c_values,
        "effort": [[None if math.isnan(e) else float(e) for e in row] for row in effort],
        "rows": rows,
        "optimum": optimum,
        "sweep": str(out / "codesign_sweep"),
        "units": {"stop_stiffness": "N m/rad", "stop_damping": "N m s/rad", "effort": "N^2 m^2 s"},
    }


def optimal(args: argparse.Namespace) -> int:
    """Run ``swingleg optimal`` (see the module docstring)."""
    from swingleg_pin.limits import REPLAY_TOLERANCE
    from swingleg_pin.optimal.swing import plan_swing, run_optimal_swing
    from swingleg_pin.results import RunDirectory

    check_optimal_args(args)
    problem = args.problem
    base_problem = "track" if problem == "track" else "effort"
    setup = _setup(args, base_problem)
    plan_swing(setup)  # refuses an unreachable swing before anything is written
    out = Path(args.out)
    progress = _progress if args.verbose else None
    with RunDirectory(out, "optimal"):
        extra: dict[str, Any] = {}
        figures: list[Path] = []
        if problem == "codesign":
            grid = _codesign(args, setup, out)
            extra["codesign"] = grid
            if grid["optimum"] is not None:  # the swing of the optimum, solved here again
                setup = dataclasses.replace(
                    setup,
                    stop_stiffness=grid["optimum"]["stop_stiffness"],
                    stop_damping=grid["optimum"]["stop_damping"],
                )
        run = run_optimal_swing(setup, progress)
        if problem == "frequency":
            from swingleg_pin.optimal.frequency import DEFAULT_FREQUENCIES_HZ, frequency_sweep

            rows, _ = frequency_sweep(setup, args.frequencies or DEFAULT_FREQUENCIES_HZ)
            # all rows under "frequency"; the contract's at the top level too, the peak
            # torques per frequency beside the reference swing's (docs/optimal.md)
            extra["frequency"] = rows
            for key in ("frequency_hz", "work_rate", "exponents", "natural_frequency_hz"):
                extra[key] = rows[key]
        if not args.no_figures:
            from swingleg_pin.figures.optimal import (
                codesign_figure,
                frequency_figure,
                swing_figures,
            )

            fig_dir = out / "figures"
            figures += swing_figures(run, fig_dir)
            if problem == "frequency":
                figures += frequency_figure(extra["frequency"], fig_dir)
            if problem == "codesign":
                figures += codesign_figure(extra["codesign"], fig_dir)
        run.summary["problem"] = problem
        run.summary.update(extra)
        if problem == "frequency":
            run.summary["peak_torque"]["by_frequency"] = extra["frequency"]["peak_torque"]
        run.summary["figures"] = [str(p.relative_to(out)) for p in figures]
        replayed = run.summary["replay_terminal_error"]
        run.summary["replay_tolerance"] = REPLAY_TOLERANCE
        run.summary["success"] = bool(run.summary["converged"]) and replayed <= REPLAY_TOLERANCE
        run.summary["failure"] = (
            None if run.summary["success"]
            else "the solver stopped without converging" if not run.summary["converged"]
            else f"the replay of the optimal torques in simulate ends {replayed:.3g} from the "
            f"target (max |error|, rad and rad/s; more than {REPLAY_TOLERANCE:g}): the "
            "solution holds only at the knots"
        )  # fmt: skip
        paths = run.save(out)
    s = run.summary
    effort, peak = s["effort"], s["peak_torque"]
    print(
        f"{problem} case {s['case']}: cost {s['cost']:.6g} in {s['iterations']} iterations "
        f"({s['solve_time_s']:.2f} s), converged {s['converged']}; effort "
        f"{effort['optimal']:.4g} (computed torque {effort['computed_torque']:.4g}) N^2 m^2 s; "
        f"peak torque {peak['optimal']:.4g} (computed torque {peak['computed_torque']:.4g}) N m; "
        f"terminal error {s['terminal_error']:.2e}, replayed {s['replay_terminal_error']:.2e}"
    )
    print(f"summary in {paths['summary']}, result in {paths['result']}")
    if not s["success"] and not args.accept_unconverged:
        print(
            f"swingleg: error: {s['failure']} (summary written with success: false; "
            "--accept-unconverged to exit 0)",
            file=sys.stderr,
        )
        return 1
    return 0
