#!/usr/bin/env bash
# Mutation testing of the decision core with cosmic-ray (`make mutation`): each module of
# sessions.txt is mutated in a scratch copy of the working tree (never in the tree itself)
# and every mutant runs the fast tests listed for it; bit and shift operator swaps are left
# out (on float operands they only raise TypeError: killed by any test, they would inflate
# the score). Writes OUT/<name>.sqlite, OUT/<name>.txt (cr-report), OUT/<name>-survivors.txt
# (bench/mutation/survivors.py) and OUT/summary.txt (killed / survived / score per module).
#   bash bench/mutation/run.sh [OUT] [NAME...]      (default OUT: runs/mutation)
# MUTATION_SAMPLE=N runs a seeded random sample of N mutants per module (bench/mutation/
# sample.py) instead of all of them.
set -euo pipefail
REPO=$(cd "$(dirname "$0")/../.." && pwd)
OUT=$(mkdir -p "${1:-$REPO/runs/mutation}" && cd "${1:-$REPO/runs/mutation}" && pwd)
shift || true
ONLY="$*"
BIN=$REPO/.venv/bin
WORK=$(mktemp -d "${TMPDIR:-/tmp}/hro-mutation.XXXXXX")
trap 'rm -rf "$WORK"' EXIT INT TERM
(cd "$REPO" && git ls-files -co --exclude-standard -z | xargs -0 tar -cf - ) | tar -xf - -C "$WORK"
# The copy's packages shadow the editable installs of .venv (PYTHONPATH comes first).
export PYTHONPATH=$WORK/services/room_reasoner:$WORK/services/nav_agent
# No pytest plugin autoload (schemathesis, hypothesis): 1-2.5 s a mutant instead of 6 s.
export PYTEST_DISABLE_PLUGIN_AUTOLOAD=1
: > "$OUT/summary.txt"
grep -v '^#' "$REPO/bench/mutation/sessions.txt" | while IFS='|' read -r name module tests; do
  name=$(echo $name); module=$(echo $module); tests=$(echo $tests)
  if [ -n "$ONLY" ] && [[ " $ONLY " != *" $name "* ]]; then continue; fi
  cfg=$WORK/mutation-$name.toml
  cat > "$cfg" <<TOML
[cosmic-ray]
module-path = "$module"
timeout = 120.0
excluded-modules = []
test-command = "$BIN/python -m pytest -x -q -p no:cacheprovider $tests"

[cosmic-ray.distributor]
name = "local"

[cosmic-ray.filters.operators-filter]
exclude-operators = [
  "core/ReplaceBinaryOperator_.*_(BitAnd|BitOr|BitXor|LShift|RShift)$",
  "core/ReplaceBinaryOperator_(BitAnd|BitOr|BitXor|LShift|RShift)_.*",
]
TOML
  db=$OUT/$name.sqlite
  rm -f "$db"
  (cd "$WORK" && "$BIN/cosmic-ray" init "$cfg" "$db" && "$BIN/cr-filter-operators" "$db" "$cfg" \
     && { [ -z "${MUTATION_SAMPLE:-}" ] || "$BIN/python" "$REPO/bench/mutation/sample.py" "$db" "$MUTATION_SAMPLE"; } \
     && "$BIN/cosmic-ray" baseline "$cfg" && "$BIN/cosmic-ray" exec "$cfg" "$db")
  "$BIN/cr-report" --show-pending "$db" > "$OUT/$name.txt"
  "$BIN/python" "$REPO/bench/mutation/survivors.py" "$db" "$WORK/$module" > "$OUT/$name-survivors.txt"
  echo "$name ($module): $(head -1 "$OUT/$name-survivors.txt")" | tee -a "$OUT/summary.txt"
done
