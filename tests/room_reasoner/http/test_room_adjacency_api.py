"""POST /v1/room-adjacency over HTTP (tiny GPT-2 backend injected): the answer, its numbers
against the adjacency prompt's scores, validation (422 naming the entry, limits, 413), the error
envelope, the API key, the cache, the alias; the LM scorer's lazy load for a service without
an LM; and the nav_agent clients (HTTP and in-process give the same answer)."""

from __future__ import annotations

import math

import httpx
import pytest
from fastapi.testclient import TestClient
from reasoner_http import assert_envelope, make_client

from nav_agent.config import ReasonerClientConfig
from nav_agent.reasoner_client import (
    HTTPReasonerClient,
    InProcessReasonerClient,
    ReasonerRequestError,
    ReasonerResponseError,
    check_adjacency_response,
)
from room_reasoner.config import DEFAULT_ROOMS, Settings
from room_reasoner.domain import equations
from room_reasoner.domain.classifier import ServedBy
from room_reasoner.domain.prompts import adjacency_prompt, adjacency_prompt_content_free
from room_reasoner.domain.schemas import MAX_BODY_BYTES, MAX_FROM_ROOMS
from room_reasoner.errors import BackendUnavailable
from room_reasoner.inprocess import InProcessReasoner
from room_reasoner.runtime.assemble import build_adjacency
from room_reasoner.runtime.lm_adjacency import (
    ADJACENCY_SCORING,
    FIRST_TOKEN_SUFFIX,
    LazyLMAdjacencyScorer,
    LMAdjacencyScorer,
)
from room_reasoner.runtime.metrics import Metrics

PATH = "/v1/room-adjacency"
BODY = {"from_rooms": ["kitchen", "Hallway"], "seen_rooms": ["kitchen"]}
KEY = "adjacency-key"


@pytest.fixture
def client(tiny_backend):
    with make_client(tiny_backend, rate_limit_rps=0) as c:
        yield c


def test_answer_shape_and_what_served_it(client) -> None:
    resp = client.post(PATH, json=BODY)
    assert resp.status_code == 200, resp.text
    data = resp.json()
    assert data["rooms"] == list(DEFAULT_ROOMS)
    assert data["from_rooms"] == ["kitchen", "hallway"] and data["seen_rooms"] == ["kitchen"]
    assert len(data["distributions"]) == 2
    for dist in data["distributions"]:
        assert len(dist) == 7 and math.isclose(sum(dist), 1.0, abs_tol=1e-9)
        assert all(p > 0 for p in dist)
    assert (data["model"], data["backend"], data["scoring"]) == (
        "tiny-gpt2",
        "hf",
        ADJACENCY_SCORING,
    )
    check_adjacency_response(BODY, data)


def test_numbers_are_the_pooled_debiased_prompt_with_the_seen_rule(client, tiny_backend) -> None:
    data = client.post(PATH, json=BODY).json()
    rooms = data["rooms"]
    free = [
        s.cont_logprob
        for s in tiny_backend.score([adjacency_prompt_content_free(b) for b in rooms])
    ]
    matrix = []
    for a in rooms:
        row = [s.cont_logprob for s in tiny_backend.score([adjacency_prompt(a, b) for b in rooms])]
        matrix.append(equations.adjacency_scores(row, free))
    pooled = equations.symmetric_adjacency(matrix)
    seen = [b == "kitchen" for b in rooms]
    for a, dist in zip(data["from_rooms"], data["distributions"], strict=True):
        scores = equations.seen_room_scores(pooled[rooms.index(a)], seen)
        assert dist == pytest.approx(equations.softmax(scores), abs=1e-6)


def test_second_call_is_a_cache_hit_and_the_alias_answers_alike(client, tiny_backend) -> None:
    first = client.post(PATH, json=BODY).json()
    calls = tiny_backend.calls
    again = client.post("/room-adjacency", json={**BODY, "from_rooms": ["HALLWAY", "kitchen"]})
    assert again.status_code == 200 and tiny_backend.calls == calls
    assert again.json()["distributions"] == first["distributions"][::-1]
    metrics = client.get("/metrics").text
    assert 'hro_cache_hits_total{cache="adjacency"}' in metrics
    assert 'hro_requests_total{endpoint="room-adjacency",status="200"}' in metrics
    # another seen set: a new distribution from the cached LM scores (no forward pass)
    other = client.post(PATH, json={"from_rooms": ["kitchen"]}).json()
    assert tiny_backend.calls == calls
    assert other["distributions"][0] != first["distributions"][0]


def test_rooms_override_is_normalised_and_used(client) -> None:
    body = {"from_rooms": ["Attic"], "rooms": ["attic", "Wine_Cellar", "garage"]}
    data = client.post(PATH, json=body).json()
    assert data["rooms"] == ["attic", "wine cellar", "garage"]
    assert len(data["distributions"][0]) == 3


@pytest.mark.parametrize(
    ("body", "needle"),
    [
        ({"from_rooms": []}, "at least 1 item"),
        ({"from_rooms": ["garage"]}, "from_rooms[0] 'garage'"),
        ({"from_rooms": ["kitchen"], "seen_rooms": ["pool"]}, "seen_rooms[0] 'pool'"),
        ({"from_rooms": ["kitchen"], "rooms": ["kitchen"]}, "at least 2 items"),
        ({"from_rooms": ["kitchen"], "rooms": ["kitchen", "Kitchen"]}, "both 'kitchen'"),
        ({"from_rooms": ["kitchen"] * (MAX_FROM_ROOMS + 1)}, f"at most {MAX_FROM_ROOMS} items"),
        ({"from_rooms": [""]}, "at least 1 character"),
        ({"from_rooms": ["kitchen"], "extra": 1}, "extra"),
        ({}, "from_rooms"),
    ],
)
def test_bad_requests_are_422_naming_the_problem(client, body, needle) -> None:
    err = assert_envelope(client.post(PATH, json=body), 422, "validation_error")
    assert needle in err["message"], err["message"]
    assert err["details"]


def test_too_large_a_body_is_413_naming_the_limit(client) -> None:
    body = {"from_rooms": ["kitchen"], "seen_rooms": ["x" * 64] * (MAX_BODY_BYTES // 60)}
    err = assert_envelope(client.post(PATH, json=body), 413, "body_too_large")
    assert str(MAX_BODY_BYTES) in err["message"]


def test_not_json_is_415(client) -> None:
    resp = client.post(PATH, content=b"from_rooms=kitchen", headers={"content-type": "text/plain"})
    assert_envelope(resp, 415, "unsupported_media_type")


def test_api_key_is_required_when_set(tiny_backend) -> None:
    with make_client(tiny_backend, api_key=KEY) as c:
        assert_envelope(c.post(PATH, json=BODY), 401, "unauthorized")
        assert c.post(PATH, json=BODY, headers={"X-API-Key": KEY}).status_code == 200
        bearer = {"Authorization": f"Bearer {KEY}"}
        assert c.post("/room-adjacency", json=BODY, headers=bearer).status_code == 200


def test_info_names_the_limits(client) -> None:
    limits = client.get("/v1/info").json()["limits"]
    assert limits["max_from_rooms"] == MAX_FROM_ROOMS and limits["max_seen_rooms"] == 64


def test_prefix_only_mode_names_the_first_token_path(tiny_backend) -> None:
    """object_nb_prefix sets the shared backend to read each name's first token only; the
    adjacency answer says so (and is not cached under the full path's name)."""
    with make_client(tiny_backend, scoring="object_nb_prefix") as c:
        data = c.post(PATH, json=BODY).json()
    assert data["scoring"] == ADJACENCY_SCORING + FIRST_TOKEN_SUFFIX
    check_adjacency_response(BODY, data)


def test_a_service_without_an_lm_loads_the_packaged_lm_lazily() -> None:
    class NoLM:  # what build_adjacency sees of the embedding backend: no batcher
        pass

    adjacency = build_adjacency(Settings(), NoLM(), None, Metrics())  # type: ignore[arg-type]
    assert isinstance(adjacency.scorer, LazyLMAdjacencyScorer)
    assert not adjacency.scorer.loaded  # nothing loaded before the first request
    assert adjacency.scorer.served_by == ServedBy(
        "packaged", "SmolLM2-135M-Instruct", ADJACENCY_SCORING
    )


def test_lazy_scorer_builds_once_and_a_failed_build_is_503(tiny_backend) -> None:
    built: list[LMAdjacencyScorer] = []

    def build() -> LMAdjacencyScorer:
        built.append(LMAdjacencyScorer(tiny_backend, tiny_backend.score))
        return built[-1]

    lazy = LazyLMAdjacencyScorer(build, ServedBy("hf", "tiny-gpt2", "x"), retry_after_s=3)
    rows = lazy.adjacency_scores(["kitchen"], ["kitchen", "bedroom"])
    assert lazy.adjacency_scores(["kitchen"], ["kitchen", "bedroom"]) == rows
    assert lazy.loads == 1 and len(built) == 1

    def broken() -> LMAdjacencyScorer:
        raise FileNotFoundError("no model file")

    failing = LazyLMAdjacencyScorer(broken, ServedBy("packaged", "m", "x"), retry_after_s=3)
    with pytest.raises(BackendUnavailable, match="no model file") as exc:
        failing.adjacency_scores(["kitchen"], ["kitchen", "bedroom"])
    assert exc.value.status == 503 and exc.value.retry_after_s == 3


def forwarding_transport(app_client: TestClient) -> httpx.MockTransport:
    """An httpx transport that hands each request to the app's TestClient."""

    def handler(request: httpx.Request) -> httpx.Response:
        resp = app_client.request(
            request.method, request.url.path, content=request.content, headers=request.headers
        )
        return httpx.Response(resp.status_code, content=resp.content, headers=resp.headers)

    return httpx.MockTransport(handler)


def test_http_and_in_process_clients_give_the_same_answer(client, tiny_gpt2) -> None:
    from reasoner_fakes import CountingBackend

    cfg = ReasonerClientConfig(base_url="http://reasoner.test", max_attempts=1)
    http = HTTPReasonerClient(cfg, transport=forwarding_transport(client))
    local = InProcessReasoner(Settings(backend="hf"), backend=CountingBackend(*tiny_gpt2))
    inproc = InProcessReasonerClient(reasoner=local)
    try:
        body = {"from_rooms": ["bedroom", "office"], "seen_rooms": ["bathroom"]}
        over_http = http.room_adjacency(body)
        assert over_http == inproc.room_adjacency(body)
        check_adjacency_response(body, over_http)
        for c in (http, inproc):
            with pytest.raises(ReasonerRequestError, match="from_rooms\\[0\\] 'garage'"):
                c.room_adjacency({"from_rooms": ["garage"]})
    finally:
        http.close()
        local.close()


GOOD = {"rooms": ["a", "b"], "distributions": [[0.25, 0.75]], "model": "m", "scoring": "s"}


@pytest.mark.parametrize(
    ("response", "needle"),
    [
        ({**GOOD, "rooms": "a"}, "list of rooms"),
        ({**GOOD, "rooms": []}, "list of rooms"),
        ({**GOOD, "distributions": []}, "1 distributions"),
        ({**GOOD, "distributions": [[1.0]]}, "one value per room"),
        ({**GOOD, "distributions": [[1.5, -0.5]]}, ">= 0"),
        ({**GOOD, "distributions": [[float("nan"), 1.0]]}, ">= 0"),
        ({**GOOD, "distributions": [[0.25, 0.5]]}, "sums to 0.75"),
    ],
)
def test_adjacency_response_check_refuses_malformed_answers(response, needle) -> None:
    check_adjacency_response({"from_rooms": ["a"]}, GOOD)
    with pytest.raises(ReasonerResponseError, match=needle):
        check_adjacency_response({"from_rooms": ["a"]}, response)
    with pytest.raises(ReasonerResponseError, match="asked for 3 rooms"):
        check_adjacency_response({"from_rooms": ["a"], "rooms": ["a", "b", "c"]}, GOOD)
