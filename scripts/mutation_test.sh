#!/usr/bin/env bash
# Mutation testing of the metric and summary modules with mutmut ([tool.mutmut] in
# pyproject.toml): every plausible slip in the code that computes a reported number (a 5 %
# band for 2 %, a count for a fraction, a flipped sign, a renamed key) must make a test fail.
# Slow (minutes), so not part of CI. Prints the counts, the score and every mutant not killed;
# docs/metrics.md keeps the latest result and says why each survivor is equivalent.
set -euo pipefail
cd "$(dirname "$0")/.."
python -m pip install --quiet "mutmut>=3.3"
rm -rf mutants
mutmut run --max-children "${JOBS:-2}" > /dev/null || true
mutmut results --all true | python -c '
import collections, sys
rows = [line.strip().rsplit(": ", 1) for line in sys.stdin if ": " in line]
counts = collections.Counter(status for _, status in rows)
tested = counts["killed"] + counts["survived"] + counts["timeout"]
print("mutants:", dict(counts))
print(f"score: {counts[\"killed\"] + counts[\"timeout\"]} of {tested} killed "
      f"({100 * (counts[\"killed\"] + counts[\"timeout\"]) / max(tested, 1):.1f} %)")
for name, status in rows:
    if status not in ("killed", "timeout"):
        print(f"  {status}: {name}")
'
