#!/usr/bin/env bash
# The live check of the openai backend against vLLM on the CPU, default scoring mode only
# (make check-vllm checks every mode the openai backend serves).
set -euo pipefail
cd "$(dirname "$0")/../../.."
make vllm-env
.venv/bin/python scripts/check_vllm.py --vllm-python .venv-vllm/bin/python --scoring object_nb \
    --logs runs/check-vllm
