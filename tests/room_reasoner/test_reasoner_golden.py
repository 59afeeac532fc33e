"""The reasoner still gives its recorded answers (golden_cases.py): every field of every
response, over HTTP and in-process, including the error envelopes of invalid requests."""

from __future__ import annotations

import json
import math
from typing import Any

import pytest
from golden_cases import GOLDEN, answers, cases

# Every float of a response is a probability, a maximum of probabilities or a ratio of two of
# them. The tiny GPT-2's label scores are fp32 sums over at most ~20 tokens; on another x86
# CPU (other BLAS kernels, other summation order) each token's log-probability moves by at
# most ~1e-6, so a score by <= 2e-5 (call it d). A softmax entry then moves by
# <= p * 2d <= 4e-5 and a ratio a / max(a) by <= 4d = 8e-5. 5e-4 leaves a margin of 6 over
# that bound and is still far below what a wrong formula, label order or mode changes here
# (the recorded distributions differ between labels and modes by >= 1e-3).
FLOAT_TOLERANCE = 5e-4


def assert_same(got: Any, want: Any, where: str) -> None:
    if isinstance(want, float) and isinstance(got, int | float) and not isinstance(got, bool):
        assert math.isclose(got, want, rel_tol=0, abs_tol=FLOAT_TOLERANCE), (where, got, want)
    elif isinstance(want, dict):
        assert isinstance(got, dict) and sorted(got) == sorted(want), (where, got, want)
        for key in want:
            assert_same(got[key], want[key], f"{where}.{key}")
    elif isinstance(want, list):
        assert isinstance(got, list) and len(got) == len(want), (where, got, want)
        for i, (g, w) in enumerate(zip(got, want, strict=True)):
            assert_same(g, w, f"{where}[{i}]")
    else:
        assert got == want and type(got) is type(want), (where, got, want)


@pytest.fixture(scope="module")
def recorded() -> dict[str, Any]:
    assert GOLDEN.is_file(), f"{GOLDEN} missing: see golden_cases.py"
    return json.loads(GOLDEN.read_text())


@pytest.fixture(scope="module")
def current() -> dict[str, Any]:
    return answers()


def test_every_case_is_recorded(recorded) -> None:
    assert sorted(recorded) == sorted(case_id for case_id, *_ in cases())


@pytest.mark.parametrize("case_id", [case_id for case_id, *_ in cases()])
def test_answers_match_the_recording(recorded, current, case_id) -> None:
    assert_same(current[case_id], recorded[case_id], case_id)
