#!/bin/bash
# LM forward paths, threads and int8, from the repository root (eval_int8 needs ../shared/data).
set -e
.venv/bin/python bench/bench_lm_paths.py --rounds 12 --profile
.venv/bin/python bench/bench_lm_paths.py --rounds 8 --no-int8 --threads 1
.venv/bin/python bench/eval_int8.py
.venv/bin/python bench/eval_int8.py --per-channel
