#!/bin/bash
# The scoring-mode table through the service, from the repository root (needs ../shared/data).
set -e
.venv/bin/python bench/eval_service_scoring.py --timing-requests 5 \
  --out docs/results/2026-12-22-room-scoring-modes "$@"
