"""Exact values of the scoring equations (written to kill the mutants that the behavioural
tests of test_reasoner_equations.py let live: docs/results/2026-12-22-mutation)."""

from __future__ import annotations

import math

import pytest

from room_reasoner.config import SCORING_MODES
from room_reasoner.domain.equations import (
    embedding_object_score,
    lm_score,
    log_softmax,
    needs_content_free,
    needs_totals,
    object_nb_prefix_score,
    object_nb_score,
    room_mean_score,
    sentence_mean_score,
    softmax,
    target_rooms_from_lm,
)
from room_reasoner.domain.prompts import PromptScore

# total -6 over 4 tokens, continuation -3 over 2 tokens: every mode gives another number.
SCORE = PromptScore(-6.0, 4, -3.0, 2)


def test_means_divide_by_the_token_counts_and_never_by_zero() -> None:
    assert sentence_mean_score(SCORE) == -1.5
    assert room_mean_score(SCORE) == -1.5 / 1
    assert room_mean_score(PromptScore(-6.0, 4, -3.0, 3)) == -1.0
    assert sentence_mean_score(PromptScore(-5.0, 0, -3.0, 0)) == -5.0
    assert room_mean_score(PromptScore(-5.0, 0, -3.0, 0)) == -3.0
    assert sentence_mean_score(PromptScore(-5.0, 2, -3.0, 1)) == -2.5  # true division
    with pytest.raises(ValueError, match="whole-sentence"):
        sentence_mean_score(PromptScore(math.nan, 4, -3.0, 2))


def test_lm_score_picks_the_modes_formula() -> None:
    score = PromptScore(-6.0, 4, -3.0, 3)
    assert lm_score(score, "sentence_mean") == -1.5
    assert lm_score(score, "room_mean") == -1.0
    assert lm_score(score, "room_loglik") == -3.0
    assert lm_score(score, "calibrated") == -3.0


def test_only_sentence_mean_needs_totals_and_only_calibrated_a_content_free_score() -> None:
    assert [m for m in SCORING_MODES if needs_totals(m)] == ["sentence_mean"]
    assert [m for m in SCORING_MODES if needs_content_free(m)] == ["calibrated"]
    assert needs_totals("sentence_mean") is True and needs_content_free("calibrated") is True


def test_log_softmax_and_softmax_values() -> None:
    values = [1.0, 2.0, 4.0]
    norm = math.log(sum(math.exp(v) for v in values))
    assert log_softmax(values) == pytest.approx([v - norm for v in values], abs=1e-12)
    assert softmax(values) == pytest.approx([math.exp(v - norm) for v in values], abs=1e-12)
    # shift invariant and stable far from 0
    assert log_softmax([1001.0, 1002.0, 1004.0]) == pytest.approx(log_softmax(values), abs=1e-9)
    assert softmax([-1000.0, -1000.0]) == [0.5, 0.5]
    for fn in (log_softmax, softmax):
        with pytest.raises(ValueError, match="non-finite"):
            fn([1.0, math.inf])
        with pytest.raises(ValueError, match="non-finite"):
            fn([1.0, math.nan])


def test_object_nb_is_the_scaled_sum_of_per_object_log_softmaxes() -> None:
    rows = [[-1.0, -2.0, -4.0], [-3.0, -1.0, -1.5]]
    expected = [
        2.5 * (a + b) for a, b in zip(log_softmax(rows[0]), log_softmax(rows[1]), strict=True)
    ]
    assert object_nb_score(rows, 2.5) == pytest.approx(expected, abs=1e-12)
    assert object_nb_prefix_score(rows, 2.5) == pytest.approx(expected, abs=1e-12)
    with pytest.raises(ValueError, match="at least one object"):
        object_nb_score([], 2.5)


def test_embedding_score_is_the_scaled_sum_of_cosines() -> None:
    cosines = [[0.2, 0.5], [0.4, -0.1]]
    assert embedding_object_score(cosines, 3.0) == pytest.approx([1.8, 1.2], abs=1e-12)
    with pytest.raises(ValueError, match="at least one object"):
        embedding_object_score([], 3.0)


def test_lm_target_rooms_keep_those_at_least_ratio_times_the_best() -> None:
    rooms = ["a", "b", "c", "d"]
    assert target_rooms_from_lm([0.5, 0.1, 0.09, 0.3], rooms, 0.2) == ("a", "b", "d")
    with pytest.raises(ValueError):
        target_rooms_from_lm([0.5, 0.1], rooms, 0.2)  # one probability per room
