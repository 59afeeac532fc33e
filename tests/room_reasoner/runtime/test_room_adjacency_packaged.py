"""Room adjacency end to end with the real models (slow): the default service (embedding
backend, no LM) answers /room-adjacency with the packaged SmolLM2, loaded on the first such
request, and gives the same numbers as a service whose own backend is that SmolLM2."""

from __future__ import annotations

import math

import pytest
from fastapi.testclient import TestClient
from reasoner_fakes import TEST_TORCH_THREADS

from room_reasoner.config import DEFAULT_ROOMS, Settings
from room_reasoner.http import create_app
from room_reasoner.inprocess import InProcessReasoner
from room_reasoner.runtime.lm_adjacency import ADJACENCY_SCORING, LazyLMAdjacencyScorer

BODY = {"from_rooms": list(DEFAULT_ROOMS), "seen_rooms": ["kitchen"]}


@pytest.mark.slow
def test_default_service_answers_adjacency_with_the_packaged_lm(packaged_backend) -> None:
    with InProcessReasoner(Settings(torch_threads=TEST_TORCH_THREADS)) as default:
        assert default.info()["backend"] == "embedding"
        reasoner = default.service.require_reasoner()
        assert reasoner.adjacency is not None
        lazy = reasoner.adjacency.scorer
        assert isinstance(lazy, LazyLMAdjacencyScorer) and not lazy.loaded
        answer = default.room_adjacency(BODY)
        assert lazy.loaded and lazy.loads == 1
        assert (answer["model"], answer["backend"], answer["scoring"]) == (
            "SmolLM2-135M-Instruct",
            "packaged",
            ADJACENCY_SCORING,
        )
        assert answer["rooms"] == list(DEFAULT_ROOMS) and len(answer["distributions"]) == 7
        for dist in answer["distributions"]:
            assert math.isclose(sum(dist), 1.0, abs_tol=1e-9) and min(dist) > 0
        assert default.room_adjacency(BODY) == answer and lazy.loads == 1  # warm: cached

    app = create_app(
        Settings(backend="packaged"), backend=packaged_backend, load_in_background=False
    )
    with TestClient(app) as client:
        same = client.post("/v1/room-adjacency", json=BODY).json()
    assert same["backend"] == "packaged" and same["model"] == answer["model"]
    for a, b in zip(same["distributions"], answer["distributions"], strict=True):
        assert a == pytest.approx(b, abs=1e-5)
