#!/usr/bin/env bash
# Mutation testing with mutmut: every plausible slip in the code that computes a reported
# number (a 5 % band for 2 %, a count for a fraction, a flipped sign, a renamed key) must
# make a test fail.
#
#   scripts/mutation_test.sh [GROUP [MUTANT ...]]
#
# GROUP: metrics (default), older, optimal, walking; MUTANT: mutmut's names of the mutants to
# run (e.g. an earlier run's survivors, after new tests), all of the group's if none.
#
# A group ([tool.swingleg.mutation.GROUP] in pyproject.toml) names the modules mutated and
# the tests run against them. The run happens in a copy of the tracked tree (under
# ${MUTATION_DIR:-/tmp/swingleg-mutation}/GROUP) whose [tool.mutmut] section is the group's,
# so groups never share mutmut's state and the work tree is untouched. Slow (minutes to
# hours), so not part of CI. Prints the counts, the score and every mutant not killed, and
# writes them to mutation-GROUP.txt in the copy; docs/metrics.md keeps the latest results and
# says why each survivor is equivalent or out of a test's reach.
set -euo pipefail
cd "$(dirname "$0")/.."
group="${1:-metrics}"
shift || true
python -m pip install --quiet "mutmut>=3.3"
work="${MUTATION_DIR:-/tmp/swingleg-mutation}/$group"
rm -rf "$work"
mkdir -p "$work"
git ls-files -z | xargs -0 cp --parents -t "$work"
# the tests find the shared gait data two folders above their own (mutmut runs them in
# $work/mutants/tests)
if [ -d ../shared ]; then ln -sfn "$(realpath ../shared)" "$work/shared"; fi
python - "$group" "$work/pyproject.toml" <<'EOF'
import re, sys, tomllib
group, path = sys.argv[1], sys.argv[2]
text = open(path, encoding="utf-8").read()
groups = tomllib.loads(text)["tool"]["swingleg"]["mutation"]
if group not in groups:
    sys.exit(f"mutation_test.sh: no group {group!r}; groups: {', '.join(groups)}")
g = groups[group]
section = "\n".join([
    "[tool.mutmut]",
    'source_paths = ["swingleg_pin"]',
    'also_copy = ["tests", "urdf", "scripts", "docs"]',
    f"only_mutate = {g['only_mutate']!r}",
    f"pytest_add_cli_args_test_selection = {g['tests']!r}",
    # one process: mutmut maps tests to functions by tracing them (no xdist workers)
    'pytest_add_cli_args = ["-n", "0", "-p", "no:cacheprovider"]',
    "",
])
# the [tool.mutmut] table runs to the next table header
text = re.sub(r"\[tool\.mutmut\]\n.*?(?=^\[)", section + "\n", text, flags=re.S | re.M)
open(path, "w", encoding="utf-8").write(text)
EOF
cd "$work"
mutmut run --max-children "${JOBS:-2}" "$@" > /dev/null || true
# the mutants asked for (names or fnmatch patterns, as mutmut takes them), or all of them
printf '%s\n' "$@" > asked.txt
mutmut results --all true | python -c '
import collections, fnmatch, sys
asked = [a for a in open("asked.txt").read().split() if a]
rows = [line.strip().rsplit(": ", 1) for line in sys.stdin if ": " in line]
rows = [(n, s) for n, s in rows if not asked or any(fnmatch.fnmatch(n, a) for a in asked)]
counts = collections.Counter(status for _, status in rows)
killed = counts["killed"] + counts["timeout"]
tested = killed + counts["survived"]
print("mutants:", dict(counts))
print(f"score: {killed} of {tested} killed ({100 * killed / max(tested, 1):.1f} %)")
for name, status in rows:
    if status not in ("killed", "timeout"):
        print(f"  {status}: {name}")
' | tee "mutation-$group.txt"
