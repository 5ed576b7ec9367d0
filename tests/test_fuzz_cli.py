"""Property-based test of every subcommand at its edges (Hypothesis).

Generated bad and extreme values for every numeric option, and generated file
contents (binary, truncated, huge headers, NaN, a byte-order mark, empty) for
every file a command reads, all run through the real ``swingleg`` entry point
in a worker process limited to ``MEMORY_LIMIT`` bytes of address space
(``RLIMIT_AS``) and ``TIME_LIMIT_S`` per command. Every command must end with
exit code 0, 1 or 2, at most one line on stderr and never a traceback.

The default profile runs a bounded, derandomized set of examples for CI;
``HYPOTHESIS_PROFILE=slow python -m pytest tests/test_fuzz_cli.py`` runs ten
times more with fresh randomness.
"""

from __future__ import annotations

import io
import json
import os
import select
import subprocess
import sys
import zipfile
from itertools import count
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from swingleg_pin.models.urdf_files import urdf_directory

MEMORY_LIMIT = 3 * 2**30
TIME_LIMIT_S = 120.0
HERE = Path(__file__).parent

settings.register_profile(
    "ci",
    max_examples=100,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
settings.register_profile(
    "slow",
    max_examples=1000,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


class Worker:
    """The memory-limited process that runs the commands (tests/cli_worker.py)."""

    def __init__(self, cwd: Path) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, str(HERE / "cli_worker.py"), str(MEMORY_LIMIT)],
            cwd=cwd,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        assert self._answer(60.0) == {"ready": True}

    def _answer(self, timeout: float) -> dict:
        ready, _, _ = select.select([self.proc.stdout], [], [], timeout)
        if not ready:
            self.proc.kill()
            raise AssertionError(f"no answer within {timeout} s")
        line = self.proc.stdout.readline()
        if not line:
            raise AssertionError(f"the worker died: {self.proc.stderr.read()[-2000:]}")
        return json.loads(line)

    def run(self, argv: list[str]) -> dict:
        self.proc.stdin.write(json.dumps(argv) + "\n")
        self.proc.stdin.flush()
        return self._answer(TIME_LIMIT_S)

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait(timeout=30)
        self.proc.stdout.close()
        self.proc.stderr.close()


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


@pytest.fixture(scope="module")
def worker(workdir):
    w = Worker(workdir)
    yield w
    w.close()


@pytest.fixture(scope="module")
def valid_files(workdir, worker) -> dict[str, bytes]:
    """One valid file of each kind a command reads, as bytes."""
    t = np.arange(0.0, 1.2, 0.02)
    w = 2 * np.pi * t / 1.1
    rows = [
        f"{a:.6f},{20 * np.sin(b):.6f},{-30 + 25 * np.cos(b):.6f}"
        for a, b in zip(t, w, strict=True)
    ]
    gait = ("time,hip_flexion_r_deg,knee_angle_r_deg\n" + "\n".join(rows) + "\n").encode()
    out = workdir / "valid_run"
    assert worker.run(["track", "--no-figures", "--quiet", "--out", str(out)])["code"] == 0
    return {
        "urdf": (urdf_directory() / "fixed.urdf").read_bytes(),
        "csv": gait,
        "graph": json.dumps({"edges": [["leader", 0], [0, 1]]}).encode(),
        "npz": (out / "result.npz").read_bytes(),
    }


NUMBERS = st.one_of(
    st.sampled_from(
        ["nan", "NaN", "inf", "-inf", "-1", "0", "-0", "1e308", "1e-320", "1e400", "1e9", "-1e9"]
        + ["1e-9", "abc", "", " ", "1,5", "0x10", "1_000", "2", "0.5", "100", "7e3", "3e-4"]
    ),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-(10**15), 10**15).map(str),
)

#: Numeric options of each command, with the arguments a command needs around them.
NUMERIC = {
    "track": ["--strides", "--stride-s", "--speed", "--stop-deg", "--mismatch", "--omega"]
    + ["--zeta", "--torque-limit", "--r", "--rtol", "--atol", "--dt", "--hip-sign"]
    + ["--knee-sign", "--ankle-sign", "--pelvis-tilt-sign", "--max-samples", "--max-rhs"]
    + ["--fps", "--replay-speed", "--max-frames", "--smoothing-hz", "--stride-starts"],
    "demo": ["--strides", "--stop-deg", "--r", "--dt", "--max-samples"],
    "consensus": ["--alpha", "--beta", "--duration", "--control-period", "--torque-limit"]
    + ["--stop-deg", "--max-samples", "--max-rhs", "--fps", "--replay-speed"],
    "view": ["--fps", "--speed", "--max-frames", "--port", "--serve-s"],
    # the walking and optimal floors (issue 30): options whose every value is refused or
    # cheap (--period and --steps are bounded, but at their bounds a run takes minutes)
    "walk": ["--slope-deg", "--slope-rad", "--leg-length", "--hip-mass", "--leg-mass", "--a"]
    + ["--gravity", "--continue-to-deg", "--points", "--perturb", "--grid", "--max-steps"]
    + ["--basin-tolerance", "--replay-steps", "--serve-s", "--mass-ratio", "--thigh-mass"],
    "optimal": ["--torque-limit", "--knots", "--frequencies", "--stiffness-grid"],
}
_runs = count()


def base_argv(command: str, workdir: Path) -> list[str]:
    out = str(workdir / f"out{next(_runs)}")
    if command in ("track", "demo"):
        return [command, "--no-figures", "--quiet", "--out", out]
    if command == "consensus":
        return [command, "--mode", "linear", "--no-figures", "--out", out]
    if command == "walk":
        return [command, "--model", "compass", "--no-figures", "--out", out]
    if command == "optimal":
        return [command, "--case", "A", "--no-figures", "--out", out]
    return [command, "--leg", "fixed", "--html", out + ".html"]


def check(answer: dict, argv: list[str]) -> None:
    err = answer["stderr"]
    assert answer["code"] in (0, 1, 2), (argv, answer)
    assert "Traceback" not in err, (argv, err)
    errors = [line for line in err.splitlines() if not line.startswith("swingleg: warning:")]
    assert len(errors) <= 1, (argv, err)  # one error line (warnings about the fit may precede)


@given(
    command=st.sampled_from(sorted(NUMERIC)),
    data=st.data(),
    value=NUMBERS,
)
def test_numeric_options_at_their_edges(worker, workdir, command, data, value):
    option = data.draw(st.sampled_from(NUMERIC[command]))
    argv = base_argv(command, workdir) + [option, value]
    if command == "walk" and not option.startswith("--slope"):
        argv += ["--slope-deg", "3"]
    if option in ("--fps", "--replay-speed", "--max-frames") and command != "view":
        argv += ["--html", str(workdir / f"replay{next(_runs)}.html")]
    check(worker.run(argv), argv)


def damaged(kind: str, valid: bytes, draw) -> bytes:
    """Contents of a bad (or, for 'bom', a valid but unusual) file derived from ``valid``."""
    if kind == "binary":
        return draw(st.binary(min_size=1, max_size=4000))
    if kind == "truncated":
        return valid[: draw(st.integers(0, max(0, len(valid) - 1)))]
    if kind == "empty":
        return b""
    if kind == "bom":
        return b"\xef\xbb\xbf" + valid
    if kind == "nan":
        text = valid.decode("latin-1")
        for old, new in (('value="0.1"', 'value="nan"'), ("-30", "nan"), ("0]]", '"nan"]]')):
            text = text.replace(old, new, 1)
        return text.encode("latin-1")
    if kind == "huge_header":
        return b"time," + b"x," * 300_000 + b"y\n" + valid
    raise AssertionError(kind)


def huge_npz(valid: bytes) -> bytes:
    """A result whose 't' array declares 8 TB (the data is a few bytes)."""
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        header, {"descr": "<f8", "fortran_order": False, "shape": (10**12,)}
    )
    out = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(valid)) as src, zipfile.ZipFile(out, "w") as dst:
        for item in src.infolist():
            dst.writestr(
                item, header.getvalue() + b"\0" * 8 if item.filename == "t.npy" else src.read(item)
            )
    return out.getvalue()


#: Which option of which command reads each kind of file, and the file's suffixes.
FILE_USES = {
    "urdf": [(["track", "--no-figures", "--quiet"], "--leg", (".urdf", ".xml"))],
    "csv": [(["track", "--no-figures", "--quiet"], "--gait", (".csv", ".mot", ".sto", ".json"))],
    "graph": [(["consensus", "--mode", "linear", "--no-figures"], "--graph", (".json", ".txt"))],
    "npz": [(["view"], "--result", (".npz",))],
}


@given(
    target=st.sampled_from(sorted(FILE_USES)),
    kind=st.sampled_from(["binary", "truncated", "empty", "bom", "nan", "huge_header"]),
    data=st.data(),
)
def test_generated_files_at_their_edges(worker, workdir, valid_files, target, kind, data):
    prefix, option, suffixes = FILE_USES[target][0]
    suffix = data.draw(st.sampled_from(suffixes))
    n = next(_runs)
    path = workdir / f"input{n}{suffix}"
    valid = valid_files[target]
    contents = huge_npz(valid) if target == "npz" and kind == "huge_header" else None
    path.write_bytes(contents if contents is not None else damaged(kind, valid, data.draw))
    argv = [*prefix, option, str(path)]
    argv += (
        ["--html", str(workdir / f"r{n}.html")]
        if target == "npz"
        else ["--out", str(workdir / f"o{n}")]
    )
    check(worker.run(argv), argv)


def test_the_worker_enforces_its_memory_limit(worker, workdir):
    # a sanity check of the harness: a command that needs more memory than the limit
    # must not take the machine; it fails inside the worker, which then still answers
    answer = worker.run(["track", "--no-figures", "--quiet", "--dt", "1e-8", "--max-samples",
                         "2000000000", "--out", str(workdir / "big")])  # fmt: skip
    check(answer, ["track", "--dt", "1e-8"])
    assert answer["code"] in (1, 2) and "memory" in answer["stderr"].lower()


#: Keys of the walk, basin and optimal sweep kinds, fuzzed in generated specs.
SPEC_KEYS = {
    "walk": ["model", "slope_deg", "steps", "perturb", "leg_length", "hip_mass", "leg_mass", "a",
             "mass_ratio", "gravity", "largest_push", "push_off", "hip_spring", "no_such_key"],
    "basin": ["model", "slope_deg", "theta1", "theta1_dot", "theta2_dot", "max_steps",
              "tolerance", "mass_ratio"],
    "optimal": ["case", "problem", "gait", "knots", "torque_limit", "stop_stiffness",
                "stop_damping", "sharpness", "toe_off_fraction"],
}  # fmt: skip
TOML_VALUES = st.one_of(
    st.sampled_from(['"many"', "true", "false", "nan", "inf", "-inf", "0", "-1", "1e308", "[]",
                     '"compass"', '"simplest"', '"A"', "3.0", "-0.2", "1.5", "{}", '""']),
    st.floats(allow_nan=False, allow_infinity=False).map(repr),
    st.integers(-(10**6), 10**6).map(str),
)  # fmt: skip


@given(kind=st.sampled_from(sorted(SPEC_KEYS)), data=st.data(), value=TOML_VALUES)
def test_generated_walk_and_optimal_specs_are_refused_in_one_line(tmp_path_factory, kind, data,
                                                                  value):  # fmt: skip
    """A walk, basin or optimal spec with one generated value: read (and expanded) or refused
    as a SpecError / InvalidParameterError naming the spec, never another exception."""
    from swingleg_pin.errors import InvalidParameterError
    from swingleg_pin.sweep.spec import read_spec

    key = data.draw(st.sampled_from(SPEC_KEYS[kind]))
    section = data.draw(st.sampled_from(["base", "grid"]))
    shown = f"[{value}]" if section == "grid" and not value.startswith(("[", "{")) else value
    path = tmp_path_factory.mktemp("spec") / "spec.toml"
    path.write_text(f'kind = "{kind}"\n[{section}]\n{key} = {shown}\n')
    try:
        read_spec(path)
    except InvalidParameterError as exc:
        assert "\n" not in str(exc) and str(path) in str(exc), str(exc)
