"""fp64 against fp32: the reasoner golden cases (tests/room_reasoner/golden_cases.py)
answered with the tiny GPT-2 in fp64, compared with the fp32 recording. The largest
difference bounds what fp32 rounding (and so another CPU) can change; the tolerance of
test_reasoner_golden.py is set from it.

    .venv/bin/python docs/results/2026-12-22-claims-check/measure_golden_fp64.py
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "tests" / "room_reasoner"))

import golden_cases
import reasoner_fakes


def tiny_gpt2_fp64() -> Any:
    model, tokenizer = reasoner_fakes.make_tiny_gpt2()
    return model.double(), tokenizer


def largest_difference(got: Any, want: Any, where: str = "") -> tuple[float, str]:
    if isinstance(want, float) and isinstance(got, int | float):
        return abs(got - want), where
    pairs: list[tuple[Any, Any, str]] = []
    if isinstance(want, dict):
        pairs = [(got[k], want[k], f"{where}.{k}") for k in want]
    elif isinstance(want, list):
        pairs = [(g, w, f"{where}[{i}]") for i, (g, w) in enumerate(zip(got, want, strict=True))]
    return max((largest_difference(*p) for p in pairs), default=(0.0, where))


if __name__ == "__main__":
    golden_cases.make_tiny_gpt2 = tiny_gpt2_fp64
    recorded = json.loads(golden_cases.GOLDEN.read_text())
    worst, where = largest_difference(golden_cases.answers(), recorded)
    print(f"max |fp64 - recorded fp32|: {worst:.2e} at {where}")
