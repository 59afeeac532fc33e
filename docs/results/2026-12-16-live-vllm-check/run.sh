#!/bin/bash
# The live-engine check, from the repository root (builds .venv-vllm, ~3.5 GB, on first use).
set -e
make check-vllm
