"""The layout: one home for each default, experiments without matplotlib, no compatibility
modules, no module over 800 lines, few and explained type ignores."""

from __future__ import annotations

import dataclasses
import importlib
import re
import subprocess
import sys
from pathlib import Path

import pytest

import swingleg_pin
from swingleg_pin.cli import build_parser
from swingleg_pin.cli.options import (
    COLUMN_FIELDS,
    CONSENSUS_FIELDS,
    INTEGRATOR_FIELDS,
    TRACKING_FIELDS,
    consensus_setup,
    tracking_setup,
)
from swingleg_pin.experiments.consensus import ConsensusSetup
from swingleg_pin.experiments.tracking import TrackingSetup
from swingleg_pin.reference.files import GaitColumns
from swingleg_pin.simulation import IntegratorOptions


@pytest.mark.parametrize("command, case", [("track", "A"), ("demo", "A"), ("demo", "B")])
def test_tracking_commands_default_to_the_dataclasses(command, case):
    args = build_parser().parse_args([command])
    setup = tracking_setup(args, case)
    assert setup == TrackingSetup(case=case)
    assert setup.integrator == IntegratorOptions()  # one integrator default (was 1e-8 on the CLI)
    assert setup.gait_columns == GaitColumns()  # its own defaults


def test_setups_take_the_knee_stop_defaults_from_one_place():
    from swingleg_pin.experiments.passive import PassiveSetup
    from swingleg_pin.forces import DEFAULT_STOP, SelfImpactParameters

    assert SelfImpactParameters() == DEFAULT_STOP  # the default-constructed stop
    for setup in (TrackingSetup(), PassiveSetup(theta0=(0.3, -0.6))):
        assert setup.stop_parameters == DEFAULT_STOP


def test_demo_banner_quotes_the_stop_the_user_chose(monkeypatch, capsys):
    from swingleg_pin.cli import tracking as tracking_commands

    monkeypatch.setattr(tracking_commands, "run_cases", lambda args, cases, label: 0)
    args = build_parser().parse_args(["demo", "--stop-k", "100", "--stop-c", "0.5", "--r", "1e5"])
    assert tracking_commands.demo(args) == 0
    banner = capsys.readouterr().out
    assert "k = 100 N m/rad, c = 0.5 N m s/rad, r = 100000 1/rad" in banner


def test_track_case_b_defaults():
    args = build_parser().parse_args(["track", "--case", "B"])
    assert tracking_setup(args, args.case) == TrackingSetup(case="B")


def test_consensus_command_defaults_to_the_dataclass():
    args = build_parser().parse_args(["consensus"])
    assert consensus_setup(args) == ConsensusSetup()


def test_every_option_reaches_its_field():
    args = build_parser().parse_args(
        ["track", "--omega", "12", "--zeta", "0.7", "--r", "1e5", "--rtol", "1e-7", "--dt", "0.002",
         "--hip-sign", "-1", "--knee-column", "k", "--angle-unit", "deg", "--max-rhs", "5000",
         "--follow", "cycle", "--smoothing-hz", "8", "--no-impact-compensation", "--leg-stop"]
    )  # fmt: skip
    s = tracking_setup(args, "A")
    assert (s.natural_frequency, s.damping_ratio, s.sharpness) == (12.0, 0.7, 1e5)
    assert s.integrator == IntegratorOptions(rtol=1e-7, output_dt=0.002, max_rhs_evaluations=5000)
    assert s.gait_columns == GaitColumns(hip_sign=-1.0, knee="k", degrees=True)
    assert not s.impact_compensation and s.stop_deg is None and s.smoothing_hz == 8.0


def test_the_option_tables_name_real_fields():
    for table, cls in (
        (TRACKING_FIELDS, TrackingSetup),
        (INTEGRATOR_FIELDS, IntegratorOptions),
        (COLUMN_FIELDS, GaitColumns),
        (CONSENSUS_FIELDS, ConsensusSetup),
    ):
        names = {f.name for f in dataclasses.fields(cls)}
        assert set(table.values()) <= names, set(table.values()) - names


def test_help_quotes_the_dataclass_defaults():
    track = build_parser()._subparsers._group_actions[0].choices["track"]  # noqa: SLF001
    helps = {a.dest: a.help or "" for a in track._actions}  # noqa: SLF001
    assert f"default {TrackingSetup.natural_frequency:g}" in helps["omega"]
    assert f"default {IntegratorOptions.rtol:g}" in helps["rtol"]
    assert f"default {TrackingSetup.sharpness:g}" in helps["r"]


def test_experiments_and_results_import_without_matplotlib():
    code = """
import sys
sys.modules["matplotlib"] = None  # any import of matplotlib now fails
from swingleg_pin.experiments import run_consensus, run_tracking
from swingleg_pin.experiments import seed001, studies
from swingleg_pin import results
run = run_tracking(strides=0.2)
loaded = sys.modules.get("matplotlib") is not None
print(run.summary["duration_s"], loaded)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    duration, loaded = out.stdout.split()
    assert float(duration) == pytest.approx(0.22) and loaded == "False"


def test_the_top_level_names_load_on_first_use():
    import swingleg_pin as sl
    from swingleg_pin.experiments import tracking

    assert sl.run_tracking is tracking.run_tracking and callable(sl.load_run)
    assert callable(sl.simulate) and callable(sl.run_consensus)


@pytest.mark.parametrize(
    "module", ["tracking", "plots", "plots_consensus", "tables", "studies", "consensus_runs"]
)
def test_no_compatibility_modules_are_left(module):
    with pytest.raises(ModuleNotFoundError):
        importlib.import_module(f"swingleg_pin.{module}")


PACKAGE = Path(swingleg_pin.__file__).parent


def test_no_module_holds_more_than_800_lines():
    sizes = {p.relative_to(PACKAGE): len(p.read_text().splitlines()) for p in PACKAGE.rglob("*.py")}
    assert max(sizes.values()) <= 800, {p: n for p, n in sizes.items() if n > 800}


def test_at_most_ten_type_ignores_each_with_its_reason():
    ignores = [
        (p.relative_to(PACKAGE), n, line)
        for p in PACKAGE.rglob("*.py")
        for n, line in enumerate(p.read_text().splitlines(), 1)
        if "# type: ignore" in line
    ]
    assert len(ignores) <= 10, ignores
    # a reason follows on the line: "# type: ignore[code]  # why"
    unexplained = [i for i in ignores if not re.search(r"# type: ignore\[[\w-]+\]\s+#\s*\S", i[2])]
    assert not unexplained, unexplained


def test_commands_load_crocoddyl_only_where_a_solve_runs(tmp_path):
    """``swingleg --help``, every other command's help and a track sweep's dry run never
    import Crocoddyl (a plain install has it, but a track sweep should not pay for it);
    the optimal floor does (issue 30)."""
    spec = tmp_path / "track.toml"
    spec.write_text('kind = "track"\n[base]\nstrides = 1\n[grid]\nstop_k = [10.0, 20.0]\n')
    code = f"""
import contextlib, io, sys
sys.modules["crocoddyl"] = None  # any import of crocoddyl now fails
from swingleg_pin.cli import main
with contextlib.redirect_stdout(io.StringIO()):
    for args in (["--help"], ["walk", "--help"], ["sweep", "--help"], ["optimal", "--help"]):
        try:
            main(args)
        except SystemExit:
            pass
    assert main(["sweep", {str(spec)!r}, "--dry-run"]) == 0
from swingleg_pin.optimal import setup  # plain data, no solver
print("ok")
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr[-2000:]
    solver = "import swingleg_pin.optimal.swing, sys; print('crocoddyl' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", solver], capture_output=True, text=True,
                         timeout=120)  # fmt: skip
    assert out.stdout.strip() == "True", out.stderr[-2000:]
