#!/usr/bin/env bash
# Reproduces the claims-check record (repository root; ../shared present for check_scenes).
set -euo pipefail
cd "$(git rev-parse --show-toplevel)"
D=docs/results/2026-12-22-claims-check
mkdir -p $D/logs
.venv/bin/python $D/measure_hf_loss.py | tee $D/logs/hf_loss.log
.venv/bin/python $D/measure_golden_fp64.py | tail -1 | tee $D/logs/golden_fp64.log
.venv/bin/python scripts/check_scenes.py > $D/logs/check_scenes.log
.venv/bin/python -m pytest --collect-only -q tests/reliability | tail -1 | tee $D/logs/reliability_count.log
bash $D/mutate_golden.sh | tee $D/logs/mutate_golden.log   # edits and restores files: clean tree
