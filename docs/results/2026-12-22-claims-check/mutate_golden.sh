#!/usr/bin/env bash
# Apply each listed wrong decision to the code for a moment, run the golden replay, restore.
# Usage (repository root, clean tree): bash docs/results/2026-12-22-claims-check/mutate_golden.sh
set -u
cd "$(git rev-parse --show-toplevel)"
PY=.venv/bin/python
CFG=services/nav_agent/nav_agent/config.py
POL=services/nav_agent/nav_agent/policies.py
HAR=services/nav_agent/nav_agent/eval/harness.py
declare -A FILE=(
  [ratio]=$CFG [weight0]=$CFG [constant]=$POL [inverted]=$POL
  [drop0.4]=$HAR [confuse0]=$HAR [invent0]=$HAR
)
declare -A EDIT=(
  [ratio]='s/decision_rule: DecisionRule = "prior"/decision_rule: DecisionRule = "ratio"/'
  [weight0]='s/    affinity_weight: float = 0.2$/    affinity_weight: float = 0.0/'
  [constant]='s/\[float(a) for a in response\["affinities"\]\]/[0.5 for a in response["affinities"]]/'
  [inverted]='s/\[float(a) for a in response\["affinities"\]\]/[1.0 - float(a) for a in response["affinities"]]/'
  [drop0.4]='s/"drop_rate": 0.2, "confuse_rate"/"drop_rate": 0.4, "confuse_rate"/'
  [confuse0]='s/"confuse_rate": 0.1,/"confuse_rate": 0.0,/'
  [invent0]='s/"invent_rate": 0.2}/"invent_rate": 0.0}/'
)
for name in ratio weight0 constant inverted drop0.4 confuse0 invent0; do
  file=${FILE[$name]}
  sed -i "${EDIT[$name]}" "$file"
  if git diff --quiet -- "$file"; then echo "$name: EDIT DID NOT APPLY"; continue; fi
  out=$(nice -n 10 $PY -m pytest tests/nav_agent/test_golden_replay.py -q -x -p no:cacheprovider -k "not explain" 2>&1)
  git checkout -q -- "$file"
  failed=$(echo "$out" | grep -o "FAILED [^ ]*" | head -1)
  echo "$name: ${failed:-NOT CAUGHT} | $(echo "$out" | tail -1)"
done
