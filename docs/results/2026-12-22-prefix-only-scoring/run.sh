#!/bin/bash
# Prefix-only vs full-path object_nb, from the repository root (needs ../shared/data).
set -e
.venv/bin/python bench/eval_prefix_only.py --out docs/results/2026-12-22-prefix-only-scoring "$@"
