"""The paper's equations (domain/equations.py) on hand-computed numbers."""

from __future__ import annotations

import math

import pytest

from room_reasoner.domain.equations import (
    calibrated_score,
    label_posterior,
    lm_score,
    no_evidence_posterior,
    normalized_affinities,
    object_affinity,
    room_affinity,
    softmax,
    target_rooms_from_kb,
    target_rooms_from_lm,
)
from room_reasoner.domain.prompts import PromptScore

ROOMS = ("living room", "bedroom", "bathroom")


def test_mode_values() -> None:
    s = PromptScore(total_logprob=-20.0, total_tokens=10, cont_logprob=-3.0, cont_tokens=2)
    assert lm_score(s, "sentence_mean") == -2.0
    assert lm_score(s, "room_loglik") == -3.0
    assert lm_score(s, "room_mean") == -1.5
    assert lm_score(s, "calibrated") == -3.0


def test_calibration_subtracts_the_content_free_score() -> None:
    s = PromptScore(total_logprob=-20.0, total_tokens=10, cont_logprob=-3.0, cont_tokens=2)
    free = PromptScore(total_logprob=-9.0, total_tokens=6, cont_logprob=-4.5, cont_tokens=2)
    assert calibrated_score(s, free) == 1.5


def test_softmax_sums_to_one_and_is_stable() -> None:
    p = softmax([-1000.0, -1001.0, -999.0])
    assert math.isclose(sum(p), 1.0) and p[2] > p[0] > p[1]
    with pytest.raises(ValueError):
        softmax([0.0, float("nan")])


def test_label_posterior_is_eq_4() -> None:
    scores = [-2.0, -1.0, -3.5]
    z = sum(math.exp(s) for s in scores)
    # float64 exp and sums of three terms: rounding is ~1e-16, far below 1e-12
    assert label_posterior(scores) == pytest.approx([math.exp(s) / z for s in scores], abs=1e-12)
    # only score differences matter (eq. 4 is shift invariant)
    shifted = label_posterior([s + 40.0 for s in scores])
    assert shifted == pytest.approx(label_posterior(scores), abs=1e-12)


def test_no_evidence_is_uniform() -> None:
    assert no_evidence_posterior(4) == [0.25] * 4


def test_target_rooms_from_kb_keep_the_candidate_order() -> None:
    assert target_rooms_from_kb({"bathroom", "bedroom"}, ROOMS) == ("bedroom", "bathroom")
    assert target_rooms_from_kb({"garage"}, ROOMS) == ()


def test_target_rooms_from_lm_keep_rooms_near_the_best() -> None:
    # ratio 0.5 of the best 0.5: 0.25 is kept (boundary included), 0.2499 is not
    assert target_rooms_from_lm([0.5, 0.25, 0.25], ROOMS, ratio=0.5) == ROOMS
    assert target_rooms_from_lm([0.5002, 0.2499, 0.2499], ROOMS, ratio=0.5) == ("living room",)
    # the default KB_FALLBACK_RATIO = 0.2 (bench/eval_target_rooms.py): 0.1 of 0.5 is kept
    assert target_rooms_from_lm([0.5, 0.4, 0.1], ROOMS) == ROOMS
    assert target_rooms_from_lm([0.5, 0.4001, 0.0999], ROOMS) == ROOMS[:2]
    assert target_rooms_from_lm([0.2, 0.5, 0.3], ROOMS, ratio=0.6) == ("bedroom", "bathroom")


def test_room_affinity_is_the_best_target_room() -> None:
    posterior = [0.2, 0.5, 0.3]
    assert room_affinity(posterior, ROOMS, ("bathroom",)) == 0.3
    assert room_affinity(posterior, ROOMS, ("living room", "bathroom")) == 0.3
    assert room_affinity(posterior, ROOMS, ("bathroom", "bedroom")) == 0.5
    assert object_affinity([0.1, 0.9], ("bed", "sofa"), "sofa") == 0.9


def test_normalized_affinities_divide_by_the_best_frontier() -> None:
    assert normalized_affinities([0.2, 0.4, 0.1]) == [0.5, 1.0, 0.25]
    assert normalized_affinities([0.0, 0.0]) == [0.0, 0.0]
