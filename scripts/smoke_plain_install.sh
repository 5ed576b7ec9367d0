#!/usr/bin/env bash
# The README's plain install in a venv of its own (no [dev] extra): every example script,
# every subcommand's --help, and a small run of walk, optimal and sweep (a track spec
# --dry-run, a two-cell walk spec). Run by .ci/run; exits non-zero on the first failure.
set -euo pipefail
cd "$(dirname "$0")/.."
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
python -m venv "$work/venv"
"$work/venv/bin/python" -m pip install --quiet --upgrade pip >/dev/null 2>&1 || true
"$work/venv/bin/python" -m pip install --quiet . >"$work/install.log" 2>&1 || {
    cat "$work/install.log"; exit 1; }
sl="$work/venv/bin/swingleg"
repo="$(pwd)"
cd "$work"  # away from the checkout: the installed package, not the source tree
for script in "$repo"/examples/*.py; do  # each example as it is, on the plain install
    "$work/venv/bin/python" "$script" >"$work/example.log" 2>&1 || {
        echo "example $(basename "$script") failed on the plain install:"; cat "$work/example.log"; exit 1; }
done
"$sl" --help >/dev/null
# every subcommand's --help through the console script's own entry point, in one process (each
# process pays the imports, about 3 s)
"$work/venv/bin/python" - <<'PY'
from swingleg_pin.cli import main
for cmd in ("info track demo swing study consensus optimal walk sweep sweep-plot view figures "
            "seed001").split():
    try:
        code = main([cmd, "--help"])
    except SystemExit as done:  # argparse's --help exits 0 after printing
        code = done.code
    assert code in (0, None), (cmd, code)
PY
"$sl" walk --model compass --slope-deg 3 --steps 3 --no-figures --out "$work/walk" >/dev/null
"$sl" optimal --case A --problem effort --no-figures --out "$work/optimal" >/dev/null
cat > "$work/track.toml" <<'TOML'
kind = "track"
[base]
strides = 1
[grid]
stop_k = [10.0, 20.0]
TOML
"$sl" sweep "$work/track.toml" --dry-run >/dev/null
cat > "$work/walk.toml" <<'TOML'
kind = "walk"
[base]
model = "compass"
steps = 3
[grid]
slope_deg = [3.0, 3.5]
TOML
"$sl" sweep "$work/walk.toml" --out "$work/walk-sweep" --workers 1 >/dev/null
"$work/venv/bin/python" - "$work/walk-sweep" <<'PY'
import sys
import pyarrow.parquet as pq
rows = pq.read_table(f"{sys.argv[1]}/results.parquet").to_pylist()
assert len(rows) == 2 and all(r["status"] == "ok" for r in rows), rows
PY
echo "plain install: every example, every subcommand's --help, walk, optimal, sweep: ok"
