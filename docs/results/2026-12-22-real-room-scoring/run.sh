#!/usr/bin/env bash
# Reproduces results.json / results.md of this record (and the fitted numbers of
# services/room_reasoner/room_reasoner/domain/calibration.py with --fit). About 10 min on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/../../.."
# The label weights of the default: lambda chosen by building cross-validation on the tuning
# buildings, the fit shipped as room_reasoner/data/label_weights/all-mpnet-base-v2.json.
.venv/bin/python bench/fit_label_weights.py --write
.venv/bin/python bench/eval_real_rooms.py --fit --out docs/results/2026-12-22-real-room-scoring
# The cold / warm decision time of the default beside the previous default's:
.venv/bin/python bench/bench_default_decision.py --rounds 8
