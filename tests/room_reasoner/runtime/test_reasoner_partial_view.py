"""Partial views (`view` "partial"): scored by the model's partial-view fit where it has one,
cached apart from whole rooms, said in the response and in /v1/info; refused outside the room
query; end to end with the packaged all-mpnet-base-v2."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pytest
from pydantic import ValidationError
from reasoner_http import assert_envelope, make_client
from test_reasoner_label_weights import MODEL, HashedVectors

from room_reasoner.config import DEFAULT_ROOMS, Settings
from room_reasoner.domain import calibration
from room_reasoner.domain.classifier import ServedBy
from room_reasoner.domain.knowledge_base import load_default_kb
from room_reasoner.domain.reasoner import Reasoner
from room_reasoner.domain.schemas import AffinityRequest, RoomDistributionRequest
from room_reasoner.errors import BackendConfigError
from room_reasoner.runtime.assemble import build_partial_view_classifier
from room_reasoner.runtime.backends.embedding import EmbeddingBackend
from room_reasoner.runtime.cache import LRUCache


class HashedEmbeddingBackend(EmbeddingBackend):
    """An EmbeddingBackend (for the assembly's type check) that loads nothing."""

    def __init__(self) -> None:
        self.model_name = MODEL

    def encode(self, texts: Sequence[str]) -> np.ndarray:
        return HashedVectors().encode(texts)


class OneRoom:
    """A classifier that puts every subject in room `k` (counts its calls)."""

    served_by = ServedBy("fake", "fake", "object_nb")

    def __init__(self, k: int) -> None:
        self.k = k
        self.calls = 0

    def label_scores(self, query: Any, subjects: Sequence[Any], labels: Sequence[str]) -> Any:
        self.calls += 1
        return [[5.0 if j == self.k else 0.0 for j in range(len(labels))] for _ in subjects]

    def close(self) -> None:
        pass


def reasoner(partial: OneRoom | None) -> Reasoner:
    return Reasoner(
        OneRoom(6),  # whole rooms: hallway
        kb=load_default_kb(),
        posteriors=LRUCache(64),
        lm_target_rooms=LRUCache(8),
        partial_view=partial,  # type: ignore[arg-type]
    )


def room_of(dist: list[float]) -> str:
    return DEFAULT_ROOMS[int(np.argmax(dist))]


def test_partial_views_are_scored_by_the_partial_view_classifier_and_cached_apart() -> None:
    partial = OneRoom(3)  # partial views: kitchen
    r = reasoner(partial)
    body = {"frontiers": [{"objects": ["fridge"]}]}
    whole = r.room_distribution(RoomDistributionRequest.model_validate(body))
    part = r.room_distribution(RoomDistributionRequest.model_validate(body | {"view": "partial"}))
    assert (room_of(whole.distributions[0]), whole.view) == ("hallway", "whole")
    assert (room_of(part.distributions[0]), part.view) == ("kitchen", "partial")
    again = r.room_distribution(RoomDistributionRequest.model_validate(body | {"view": "partial"}))
    assert again.distributions == part.distributions and partial.calls == 1  # from the cache
    aff = r.affinity(
        AffinityRequest.model_validate(
            {"target": "bed", "frontiers": [{"objects": ["fridge"]}], "view": "partial"}
        )
    )
    assert aff.view == "partial" and room_of(aff.distributions[0]) == "kitchen"


def test_without_a_partial_view_fit_partial_views_are_scored_as_whole_rooms() -> None:
    r = reasoner(None)
    body = {"frontiers": [{"objects": ["fridge"]}], "view": "partial"}
    out = r.room_distribution(RoomDistributionRequest.model_validate(body))
    assert out.view == "whole" and room_of(out.distributions[0]) == "hallway"


def test_bad_views_are_refused() -> None:
    with pytest.raises(ValidationError, match="view"):
        RoomDistributionRequest.model_validate({"frontiers": [{"objects": []}], "view": "half"})
    body = {"target": "bed", "frontiers": [{"objects": []}], "method": "object"}
    with pytest.raises(ValidationError, match='"view" applies to method "room" only'):
        AffinityRequest.model_validate(body | {"view": "partial"})
    assert AffinityRequest.model_validate(body).view == "whole"


def test_the_partial_view_fit_is_mpnets_and_a_local_folder_gets_it_too() -> None:
    fit = calibration.partial_view_calibration(MODEL, True, MODEL)
    assert fit is calibration.PARTIAL_VIEW[MODEL] and fit is not calibration.LABEL_WEIGHTED[MODEL]
    assert set(fit.offsets) == set(DEFAULT_ROOMS) and len(fit.label_weights) >= 20
    assert calibration.partial_view_calibration(MODEL, False, MODEL) is None
    assert calibration.partial_view_calibration("all-MiniLM-L6-v2", True, MODEL) is None
    assert calibration.partial_view_calibration("my-folder", True, MODEL) is fit
    backend = HashedEmbeddingBackend()
    clf = build_partial_view_classifier(Settings(backend="embedding"), backend)
    assert clf is not None and clf.calibration is fit  # type: ignore[attr-defined]
    assert build_partial_view_classifier(Settings(label_weights=False), backend) is None
    lm = build_partial_view_classifier(Settings(backend="packaged"), HashedVectors())  # type: ignore[arg-type]
    assert lm is None  # a language-model backend: partial views scored as whole rooms


def test_over_http_a_bad_view_is_a_422_and_an_lm_backend_serves_partial_views_whole(
    tiny_backend: Any,
) -> None:
    with make_client(tiny_backend, rate_limit_rps=0) as client:
        bad = client.post("/v1/room-distribution", json={"frontiers": [{"objects": []}], "view": 1})
        assert_envelope(bad, 422)
        body = {"frontiers": [{"objects": ["bed", "lamp"]}]}
        whole = client.post("/v1/room-distribution", json=body).json()
        part = client.post("/v1/room-distribution", json=body | {"view": "partial"}).json()
        info = client.get("/v1/info").json()
    assert part["view"] == whole["view"] == "whole" and info["partial_view_fit"] is False
    assert part["distributions"] == whole["distributions"]


@pytest.mark.slow
def test_packaged_mpnet_reads_one_object_as_its_room_on_a_partial_view() -> None:
    """The whole-room fit calls a lone oven or sink a hallway; the partial-view fit its room,
    and it gives a lone refrigerator far less hallway (bench/fit_partial_views.py)."""
    from room_reasoner.inprocess import InProcessReasoner
    from room_reasoner.runtime.backends import packaged_embeddings

    try:
        packaged_embeddings.mpnet_part_paths()
    except BackendConfigError as exc:
        pytest.skip(f"all-mpnet-base-v2 wheels not installed: {exc}")
    objects = ["oven", "sink", "tv", "toilet", "refrigerator"]
    frontiers = [{"objects": [o]} for o in objects]
    with InProcessReasoner(Settings(backend="embedding", rate_limit_rps=0)) as r:
        assert r.info()["partial_view_fit"] is True
        whole = r.room_distribution({"frontiers": frontiers})
        part = r.room_distribution({"frontiers": frontiers, "view": "partial"})
    rooms_whole = [room_of(d) for d in whole["distributions"]]
    assert rooms_whole == ["hallway", "hallway", "hallway", "bathroom", "hallway"]
    rooms_part = [room_of(d) for d in part["distributions"][:4]]
    assert rooms_part == ["kitchen", "bathroom", "living room", "bathroom"]
    hallway = whole["rooms"].index("hallway")
    fridge_whole, fridge_part = whole["distributions"][4], part["distributions"][4]
    assert fridge_part[hallway] < 0.5 * fridge_whole[hallway]
    assert part["view"] == "partial" and whole["view"] == "whole"
