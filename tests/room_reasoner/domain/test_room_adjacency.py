"""Room adjacency: its equations (exact numbers worked by hand), the adjacency prompt, and the
domain's RoomAdjacency over a fake scorer (caches, pooling, seen-room rule, normalisation)."""

from __future__ import annotations

import math
import re
from collections.abc import Sequence

import pytest

from room_reasoner.config import DEFAULT_ROOMS
from room_reasoner.domain import equations
from room_reasoner.domain.adjacency import RoomAdjacency
from room_reasoner.domain.classifier import ServedBy
from room_reasoner.domain.prompts import adjacency_prompt, adjacency_prompt_content_free
from room_reasoner.domain.schemas import RoomAdjacencyRequest
from room_reasoner.runtime.cache import LRUCache


def test_adjacency_scores_subtract_the_content_free_row_then_log_softmax() -> None:
    row = [-1.0, -2.0, -4.0]
    free = [-1.0, -3.0, -2.0]
    # differences 0, 1, -2; log-sum-exp = log(1 + e + e^-2)
    lse = math.log(1 + math.e + math.exp(-2))
    assert equations.adjacency_scores(row, free, scale=1.0) == pytest.approx(
        [0 - lse, 1 - lse, -2 - lse]
    )
    # the scale multiplies the log-probabilities (a temperature), after the normalisation
    assert equations.adjacency_scores(row, free, scale=2.0) == pytest.approx(
        [-2 * lse, 2 - 2 * lse, -4 - 2 * lse]
    )
    # a room the content-free prompt favours as much as the from-room's is not preferred
    flat = equations.adjacency_scores([-1.0, -5.0], [-1.0, -5.0], scale=1.0)
    assert flat == pytest.approx([math.log(0.5)] * 2)


def test_symmetric_adjacency_averages_the_two_directions() -> None:
    out = equations.symmetric_adjacency([[1.0, 2.0, 0.0], [4.0, 3.0, -2.0], [6.0, 0.0, 5.0]])
    assert out == [[1.0, 3.0, 3.0], [3.0, 3.0, -1.0], [3.0, -1.0, 5.0]]
    with pytest.raises(ValueError, match="square"):
        equations.symmetric_adjacency([[1.0, 2.0]])


def test_default_scale_is_the_fitted_one() -> None:
    assert equations.ADJACENCY_SCALE == 0.55
    row, free = [-1.0, -2.0], [-1.5, -1.5]
    expected = [0.55 * x for x in equations.debiased_row(row, free)]
    assert equations.adjacency_scores(row, free) == pytest.approx(expected)


def test_seen_room_scores_add_log_weight_to_seen_rooms_only() -> None:
    out = equations.seen_room_scores([0.5, -1.0, 2.0], [False, True, True], weight=0.25)
    assert out == pytest.approx([0.5, -1.0 + math.log(0.25), 2.0 + math.log(0.25)])
    assert equations.seen_room_scores([1.0, 2.0], [False, False]) == [1.0, 2.0]
    with pytest.raises(ValueError, match=r"\(0, 1\]"):
        equations.seen_room_scores([1.0], [True], weight=0.0)
    with pytest.raises(ValueError):
        equations.seen_room_scores([1.0, 2.0], [True])  # one flag per label


def test_seen_weight_halves_a_seen_rooms_odds() -> None:
    assert equations.SEEN_ROOM_WEIGHT == 0.5
    p = equations.adjacency_posterior(equations.seen_room_scores([0.0, 0.0], [True, False]))
    assert p == pytest.approx([1 / 3, 2 / 3])


def test_adjacency_posterior_is_the_softmax() -> None:
    p = equations.adjacency_posterior([0.0, math.log(3.0)])
    assert p == pytest.approx([0.25, 0.75])
    assert sum(p) == pytest.approx(1.0)


def test_restricted_distribution_renormalises_over_the_kept_labels() -> None:
    out = equations.restricted_distribution([0.1, 0.2, 0.3, 0.4], [True, False, True, False])
    assert out == pytest.approx([0.25, 0.0, 0.75, 0.0])
    with pytest.raises(ValueError, match="no probability"):
        equations.restricted_distribution([0.0, 1.0], [True, False])


def test_adjacency_prompt_splits_before_the_to_room() -> None:
    p = adjacency_prompt("kitchen", "dining room")
    assert p.prefix == "In a floor plan, the kitchen is connected to the"
    assert p.continuation == " dining room."
    free = adjacency_prompt_content_free("hallway")
    assert free.text == "In a floor plan, the room is connected to the hallway."
    other = adjacency_prompt("a", "b", "From the {a} to the {b}.")
    assert (other.prefix, other.continuation) == ("From the a to the", " b.")


class FakeScorer:
    """score(b | a) = -|index(a) - index(b)| (+ 0.1 * len(b) to break ties), counted."""

    def __init__(self) -> None:
        self.calls: list[tuple[list[str], tuple[str, ...]]] = []

    @property
    def served_by(self) -> ServedBy:
        return ServedBy("fake", "fake-lm", "lm-prompt-debiased-symmetric")

    def adjacency_scores(
        self, from_rooms: Sequence[str], rooms: Sequence[str]
    ) -> list[list[float]]:
        self.calls.append((list(from_rooms), tuple(rooms)))
        return [
            [-abs(rooms.index(a) - i) + 0.1 * len(b) for i, b in enumerate(rooms)]
            for a in from_rooms
        ]

    def close(self) -> None:
        pass


def make() -> tuple[RoomAdjacency, FakeScorer, list[tuple[str, bool]]]:
    scorer = FakeScorer()
    lookups: list[tuple[str, bool]] = []
    adj = RoomAdjacency(scorer, memo=LRUCache(64), count_lookup=lambda c, h: lookups.append((c, h)))
    return adj, scorer, lookups


def test_answer_is_the_softmax_of_the_scorer_row_with_the_seen_rule() -> None:
    adj, scorer, _ = make()
    req = RoomAdjacencyRequest(
        from_rooms=["Kitchen", "living_room"], rooms=["kitchen", "Living Room", "hallway"]
    )
    out = adj.answer(req)
    assert out.rooms == ["kitchen", "living room", "hallway"]
    assert out.from_rooms == ["kitchen", "living room"] and out.seen_rooms == []
    pooled = equations.symmetric_adjacency(scorer.adjacency_scores(out.rooms, out.rooms))
    rows = [pooled[0], pooled[1]]
    for dist, row in zip(out.distributions, rows, strict=True):
        assert dist == pytest.approx(equations.softmax(row))
    assert pooled[0] != scorer.adjacency_scores(["kitchen"], out.rooms)[0]  # pooling matters
    seen = adj.answer(req.model_copy(update={"seen_rooms": ["HALLWAY", "hallway"]}))
    assert seen.seen_rooms == ["hallway"]
    expected = equations.softmax(equations.seen_room_scores(rows[0], [False, False, True]))
    assert seen.distributions[0] == pytest.approx(expected)
    assert seen.distributions[0][2] < out.distributions[0][2]
    assert (out.model, out.backend, out.scoring) == (
        "fake-lm",
        "fake",
        "lm-prompt-debiased-symmetric",
    )


def test_defaults_and_the_two_caches() -> None:
    adj, scorer, lookups = make()
    first = adj.answer(RoomAdjacencyRequest(from_rooms=["kitchen", "bedroom", "kitchen"]))
    assert first.rooms == list(DEFAULT_ROOMS)
    assert first.distributions[0] == first.distributions[2]
    assert scorer.calls == [(list(DEFAULT_ROOMS), DEFAULT_ROOMS)]  # the whole list, one call
    again = adj.answer(RoomAdjacencyRequest(from_rooms=["bedroom", "office"]))
    assert again.distributions[0] == first.distributions[1] and len(scorer.calls) == 1
    # bedroom's distribution is cached; office's is new, from the cached pooled scores
    assert lookups[-2:] == [("adjacency", True), ("adjacency", False)]
    # another seen set: a new distribution, but the LM scores come from the cache
    adj.answer(RoomAdjacencyRequest(from_rooms=["bedroom"], seen_rooms=["kitchen"]))
    assert len(scorer.calls) == 1 and lookups[-1] == ("adjacency", False)
    # another room list: scored again
    adj.answer(RoomAdjacencyRequest(from_rooms=["bedroom"], rooms=["bedroom", "kitchen"]))
    assert scorer.calls[-1] == (["bedroom", "kitchen"], ("bedroom", "kitchen"))


@pytest.mark.parametrize(
    ("body", "named"),
    [
        ({"from_rooms": ["garage"]}, "from_rooms[0] 'garage'"),
        ({"from_rooms": ["kitchen", "attic"]}, "from_rooms[1] 'attic'"),
        ({"from_rooms": ["kitchen"], "seen_rooms": ["kitchen", "pool"]}, "seen_rooms[1] 'pool'"),
        ({"from_rooms": ["kitchen"], "rooms": ["attic", "garage"]}, "from_rooms[0] 'kitchen'"),
    ],
)
def test_rooms_outside_the_list_are_refused_by_name(body, named) -> None:
    with pytest.raises(ValueError, match=re.escape(named)):
        RoomAdjacencyRequest.model_validate(body)


def test_a_room_of_an_override_list_is_accepted_after_normalisation() -> None:
    req = RoomAdjacencyRequest.model_validate(
        {"from_rooms": ["Attic"], "rooms": ["attic", "Garage"], "seen_rooms": ["garage"]}
    )
    assert req.from_rooms == ["Attic"]
