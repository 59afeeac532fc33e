"""The reasoner over a room classifier that is not an LM (the classifier seam: an embedding
or ensemble classifier plugs in the same way): posteriors are eq. 4 of its scores, frontiers
without objects are uniform, results are cached, and M(target) / the object baseline use the
classifier's "target" / "object" queries."""

from __future__ import annotations

import math
from collections.abc import Sequence

import pytest

from room_reasoner.config import DEFAULT_GOALS, DEFAULT_ROOMS
from room_reasoner.domain.classifier import Query, RoomClassifier, ServedBy, Subject
from room_reasoner.domain.equations import target_rooms_from_lm
from room_reasoner.domain.knowledge_base import load_default_kb
from room_reasoner.domain.reasoner import Reasoner
from room_reasoner.domain.schemas import AffinityRequest, RoomDistributionRequest
from room_reasoner.runtime.cache import LRUCache


class WordOverlapClassifier:
    """Score = how many of the label's words occur among the subject's words (a stand-in for
    a bag-of-words or embedding similarity); records every call."""

    served_by = ServedBy("word-overlap", "toy", "overlap")

    def __init__(self) -> None:
        self.calls: list[tuple[Query, list[Subject], list[str]]] = []
        self.closed = False

    def label_scores(
        self, query: Query, subjects: Sequence[Subject], labels: Sequence[str]
    ) -> list[list[float]]:
        self.calls.append((query, list(subjects), list(labels)))
        rows = []
        for subject in subjects:
            words = {w for label in subject for w in label.split()}
            rows.append([float(len(words & set(lab.split()))) for lab in labels])
        return rows

    def close(self) -> None:
        self.closed = True


def softmax(scores: list[float]) -> list[float]:
    z = sum(math.exp(s) for s in scores)
    return [math.exp(s) / z for s in scores]


@pytest.fixture
def setup() -> tuple[Reasoner, WordOverlapClassifier]:
    classifier = WordOverlapClassifier()
    as_interface: RoomClassifier = classifier  # the toy satisfies the protocol
    reasoner = Reasoner(
        as_interface,
        kb=load_default_kb(),
        posteriors=LRUCache(64),
        lm_target_rooms=LRUCache(8),
    )
    return reasoner, classifier


def test_distributions_are_eq_4_of_the_classifier_scores(setup) -> None:
    reasoner, classifier = setup
    req = RoomDistributionRequest.model_validate(
        {"frontiers": [{"objects": ["dining table", "room divider"]}, {"objects": []}]}
    )
    out = reasoner.room_distribution(req)
    scores = [1.0 if r in ("living room", "dining room") else 0.0 for r in DEFAULT_ROOMS]
    scores[DEFAULT_ROOMS.index("dining room")] = 2.0  # "dining" and "room"
    # float64 softmax of 7 small scores: rounding ~1e-16, far below 1e-12
    assert out.distributions[0] == pytest.approx(softmax(scores), abs=1e-12)
    assert out.distributions[1] == pytest.approx([1 / 7] * 7, abs=1e-12)
    assert out.evidence == [True, False]
    assert (out.backend, out.model, out.scoring) == ("word-overlap", "toy", "overlap")
    assert classifier.calls == [("room", [("dining table", "room divider")], list(DEFAULT_ROOMS))]
    reasoner.room_distribution(req)
    assert len(classifier.calls) == 1  # the second answer came from the cache
    reasoner.forget_answers()
    reasoner.room_distribution(req)
    assert len(classifier.calls) == 2  # asked again once the cache was emptied


def test_affinity_uses_the_classifier_for_unknown_targets(setup) -> None:
    reasoner, classifier = setup
    body = {"target": "bathroom scale", "frontiers": [{"objects": ["bath towel"]}]}
    out = reasoner.affinity(AffinityRequest.model_validate(body))
    assert out.target_rooms_source == "language_model"  # the KB has no "bathroom scale"
    # "bathroom scale" shares one word with "bathroom" (score 1, the others 0): M(target) is
    # every room within KB_FALLBACK_RATIO of the best (e^-1 = 0.37 >= 0.2: all of them)
    scores = [1.0 if r == "bathroom" else 0.0 for r in DEFAULT_ROOMS]
    want = target_rooms_from_lm(softmax(scores), DEFAULT_ROOMS)
    assert out.target_rooms == list(want) and "bathroom" in want
    assert target_rooms_from_lm(softmax(scores), DEFAULT_ROOMS, ratio=0.5) == ("bathroom",)
    assert [c[0] for c in classifier.calls] == ["target", "room"]
    bathroom = DEFAULT_ROOMS.index("bathroom")
    assert out.affinities == [out.distributions[0][bathroom]]
    assert out.normalized == [1.0]


def test_object_method_uses_the_object_query(setup) -> None:
    reasoner, classifier = setup
    body = {"target": "couch", "frontiers": [{"objects": ["sofa cushion"]}], "method": "object"}
    out = reasoner.affinity(AffinityRequest.model_validate(body))
    assert classifier.calls[-1][0] == "object" and out.labels == list(DEFAULT_GOALS)
    sofa = DEFAULT_GOALS.index("sofa")
    assert out.affinities == [out.distributions[0][sofa]]
    assert out.distributions[0][sofa] == max(out.distributions[0])  # "sofa" is shared
    reasoner.close()
    assert classifier.closed
