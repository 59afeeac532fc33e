"""The reasoner still gives its recorded answers (golden_cases.py): every field of every
response, over HTTP and in-process, including the error envelopes of invalid requests."""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Iterator
from typing import Any

import pytest
from golden_cases import GOLDEN, answers, cases

# Every float of a response is a probability, a maximum of probabilities or a ratio of two of
# them, computed in fp32. Measured: the same cases computed in fp64 differ from the fp32
# recording by at most 8.6e-7 (docs/results/2026-12-22-claims-check), so two fp32 runs on
# different CPUs differ by at most ~1.7e-6. 1e-5 leaves a margin of 6 over that. A swap of
# two labels' values is caught wherever they differ by more than twice this, which
# test_swapping_two_labels_fails checks over every recorded distribution; the few recorded
# pairs closer than that (tiny random GPT-2, near-uniform distributions in room_loglik and
# object_nb) are ties no decision can tell apart.
FLOAT_TOLERANCE = 1e-5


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


def distributions(answer: Any) -> Iterator[list[float]]:
    """Every `distributions` row of a recorded answer."""
    if isinstance(answer, dict):
        for key, value in answer.items():
            if key == "distributions" and isinstance(value, list):
                yield from (row for row in value if isinstance(row, list))
            else:
                yield from distributions(value)
    elif isinstance(answer, list):
        for item in answer:
            yield from distributions(item)


def test_swapping_two_labels_fails(recorded) -> None:
    """For every recorded distribution and every pair of labels more than 2 * tolerance
    apart, the answer with the two values swapped fails the comparison."""
    checked = ties = 0
    for case_id, answer in recorded.items():
        for row in distributions(answer):
            for i, j in itertools.combinations(range(len(row)), 2):
                if row[i] == row[j]:  # equal by construction (a frontier without objects)
                    continue
                if abs(row[i] - row[j]) <= 2 * FLOAT_TOLERANCE:
                    ties += 1
                    continue
                swapped = list(row)
                swapped[i], swapped[j] = swapped[j], swapped[i]
                with pytest.raises(AssertionError):
                    assert_same(swapped, row, case_id)
                checked += 1
    print(f"swaps caught: {checked}; pairs within 2 * tolerance: {ties}")
    assert checked > 1000 and ties < checked / 20, (checked, ties)
