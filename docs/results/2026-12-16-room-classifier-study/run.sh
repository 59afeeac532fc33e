#!/bin/bash
# The room-classifier study, from the repository root (needs ../shared/data).
set -e
.venv/bin/python bench/eval_room_classifiers.py --out docs/results/2026-12-16-room-classifier-study "$@"
