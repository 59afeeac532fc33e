#!/bin/bash
# LM-derived M(target) vs the knowledge base, from the repository root.
set -e
.venv/bin/python bench/eval_target_rooms.py --out docs/results/2026-12-17-lm-target-rooms "$@"
