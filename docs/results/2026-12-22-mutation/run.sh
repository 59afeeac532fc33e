#!/usr/bin/env bash
# Reproduces the mutation record (repository root, after `make setup`): the full run of every
# module, then the stop rule's sample as in the record. ~30-60 min on 2 cores.
set -euo pipefail
cd "$(git rev-parse --show-toplevel)"
.venv/bin/python -m pip install -q -c requirements/constraints.txt -r requirements/mutation.txt
nice -n 10 bash bench/mutation/run.sh runs/mutation equations scoring policies
MUTATION_SAMPLE=130 nice -n 10 bash bench/mutation/run.sh runs/mutation-sample stop_rule
cat runs/mutation/summary.txt runs/mutation-sample/summary.txt
