"""HTTP contract, validation and error envelope, with the tiny GPT-2 backend injected."""

from __future__ import annotations

import math
import threading

import pytest
from fastapi.testclient import TestClient
from reasoner_http import assert_envelope

from room_reasoner.config import DEFAULT_ROOMS, DEFAULT_SCORING, Settings
from room_reasoner.domain.schemas import MAX_BODY_BYTES, MAX_FRONTIERS, MAX_LABEL_CHARS
from room_reasoner.http import create_app
from room_reasoner.inprocess import InProcessReasoner

BODY = {"frontiers": [{"objects": ["bed", "lamp"]}, {"objects": ["toilet"]}, {"objects": []}]}


@pytest.fixture
def client(tiny_backend):
    app = create_app(Settings(backend="hf"), backend=tiny_backend, load_in_background=False)
    with TestClient(app) as c:
        yield c


def test_room_distribution_contract(client) -> None:
    resp = client.post("/room-distribution", json=BODY)
    assert resp.status_code == 200, resp.text
    data = resp.json()
    assert data["rooms"] == list(DEFAULT_ROOMS)
    assert len(data["distributions"]) == 3
    for dist in data["distributions"]:
        assert len(dist) == 7 and math.isclose(sum(dist), 1.0, abs_tol=1e-9)
    assert data["evidence"] == [True, True, False]
    assert data["distributions"][2] == pytest.approx([1 / 7] * 7)
    assert (data["model"], data["backend"], data["scoring"]) == ("tiny-gpt2", "hf", DEFAULT_SCORING)


def test_rooms_override_and_label_normalisation(client) -> None:
    body = {
        "frontiers": [{"objects": ["Potted_Plant", "sofa", "sofa"]}],
        "rooms": ["Attic", "garage"],
    }
    data = client.post("/room-distribution", json=body).json()
    assert data["rooms"] == ["attic", "garage"]
    assert data["objects"] == [["potted plant", "sofa"]]
    same = client.post(
        "/room-distribution", json={**body, "frontiers": [{"objects": ["sofa", "potted plant"]}]}
    )
    assert same.json()["distributions"] == data["distributions"]


def test_affinity_room_method(client) -> None:
    body = {"target": "bed", "frontiers": BODY["frontiers"]}
    data = client.post("/affinity", json=body).json()
    assert data["method"] == "room"
    assert data["target_rooms"] == ["bedroom"] and data["target_rooms_source"] == "knowledge_base"
    bedroom = DEFAULT_ROOMS.index("bedroom")
    assert data["affinities"] == pytest.approx([d[bedroom] for d in data["distributions"]])
    top = max(data["affinities"])
    assert data["normalized"] == pytest.approx([a / top for a in data["affinities"]])
    assert max(data["normalized"]) == pytest.approx(1.0)


def test_affinity_multi_room_target_takes_max(client) -> None:
    data = client.post(
        "/affinity", json={"target": "tv_monitor", "frontiers": BODY["frontiers"]}
    ).json()
    assert set(data["target_rooms"]) == {"living room", "bedroom"}
    idx = [DEFAULT_ROOMS.index(r) for r in data["target_rooms"]]
    assert data["affinities"] == pytest.approx(
        [max(d[i] for i in idx) for d in data["distributions"]]
    )


def test_affinity_object_method(client) -> None:
    body = {"target": "couch", "frontiers": BODY["frontiers"], "method": "object"}
    data = client.post("/affinity", json=body).json()
    assert data["labels"] == ["chair", "sofa", "potted plant", "bed", "toilet", "tv"]
    assert data["target_rooms_source"] is None
    assert data["affinities"] == pytest.approx([d[1] for d in data["distributions"]])
    for dist in data["distributions"]:
        assert math.isclose(sum(dist), 1.0, abs_tol=1e-9)
    custom = client.post(
        "/affinity", json={**body, "target": "fridge", "goals": ["chair", "bed"]}
    ).json()
    assert custom["labels"] == ["chair", "bed", "fridge"]  # unlisted target joins the goals


def test_unknown_target_uses_lm_and_is_cached(client, tiny_backend) -> None:
    body = {"target": "grand piano stool", "frontiers": [{"objects": ["bed"]}]}
    first = client.post("/affinity", json=body).json()
    assert first["target_rooms_source"] == "language_model"
    assert first["target_rooms"] and set(first["target_rooms"]) <= set(DEFAULT_ROOMS)
    calls = tiny_backend.calls
    again = client.post("/affinity", json=body).json()
    assert again == first and tiny_backend.calls == calls


def test_repeated_request_needs_no_forward_pass(client, tiny_backend) -> None:
    client.post("/room-distribution", json=BODY)
    calls = tiny_backend.calls
    again = client.post("/room-distribution", json={"frontiers": BODY["frontiers"][::-1]})
    assert again.status_code == 200 and tiny_backend.calls == calls
    metrics = client.get("/metrics").text
    assert 'hro_cache_hits_total{cache="distribution"}' in metrics
    assert "hro_request_latency_seconds_bucket" in metrics and "hro_batch_sentences" in metrics


def test_one_forward_pass_per_cold_request(client, tiny_backend) -> None:
    calls = tiny_backend.calls
    body = {"frontiers": [{"objects": [f"thing {i}"]} for i in range(4)]}
    client.post("/room-distribution", json=body)
    assert tiny_backend.calls == calls + 1
    # 4 frontiers x 7 rooms (calibration sentences were cached by the warm-up)
    assert tiny_backend.prompts_scored >= 28


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({"frontiers": [{"objects": ["bed"]}], "extra": 1}, "extra"),
        ({"frontiers": [{"objects": ["bed", 3]}]}, "frontiers.0.objects.1"),
        ({"frontiers": [{"objects": "bed"}]}, "frontiers.0.objects"),
        ({"frontiers": []}, "frontiers"),
        ({"frontiers": [{"objects": [""]}]}, "frontiers.0.objects.0"),
        ({"frontiers": [{"objects": ["  _ "]}]}, "frontiers.0.objects.0"),
        ({"frontiers": [{"objects": ["x" * (MAX_LABEL_CHARS + 1)]}]}, "frontiers.0.objects.0"),
        ({"frontiers": [{"objects": ["bed"]}] * (MAX_FRONTIERS + 1)}, "frontiers"),
        ({"frontiers": [{"objects": ["a"] * 65}]}, "frontiers.0.objects"),
        ({"frontiers": [{"objects": ["bed"]}], "rooms": ["kitchen", "Kitchen"]}, "rooms"),
        ({"frontiers": [{"objects": ["bed"]}], "rooms": ["kitchen"]}, "rooms"),
        ({"frontiers": [{"objects": ["bed\n"]}]}, "frontiers.0.objects.0"),
        ({}, "frontiers"),
    ],
)
def test_bad_room_requests_get_422_naming_the_field(client, body, field) -> None:
    err = assert_envelope(client.post("/room-distribution", json=body), 422, "validation_error")
    assert field in err["message"]


@pytest.mark.parametrize(
    "body",
    [
        {"target": "", "frontiers": [{"objects": ["bed"]}]},
        {"target": 5, "frontiers": [{"objects": ["bed"]}]},
        {"frontiers": [{"objects": ["bed"]}]},
        {"target": "bed", "frontiers": [{"objects": ["bed"]}], "method": "flat"},
        {"target": "bed", "frontiers": [{"objects": ["bed"]}], "goals": ["bed", "sofa"]},
        {
            "target": "bed",
            "frontiers": [{"objects": ["bed"]}],
            "method": "object",
            "rooms": ["a", "b"],
        },
    ],
)
def test_bad_affinity_requests_get_422(client, body) -> None:
    assert_envelope(client.post("/affinity", json=body), 422, "validation_error")


def test_malformed_json_and_wrong_content(client) -> None:
    resp = client.post(
        "/affinity", content=b"{not json", headers={"content-type": "application/json"}
    )
    assert_envelope(resp, 422)
    assert_envelope(client.post("/affinity", json=[1, 2]), 422)


def test_huge_body_gets_413(client) -> None:
    big = b'{"frontiers": [{"objects": ["' + b"a" * (MAX_BODY_BYTES + 10) + b'"]}]}'
    resp = client.post(
        "/room-distribution", content=big, headers={"content-type": "application/json"}
    )
    assert_envelope(resp, 413, "body_too_large")

    def chunks():  # streamed without Content-Length
        yield b'{"frontiers": [{"objects": ["'
        for _ in range(MAX_BODY_BYTES // 10_000 + 2):
            yield b"a" * 10_000
        yield b'"]}]}'

    resp = client.post(
        "/room-distribution", content=chunks(), headers={"content-type": "application/json"}
    )
    assert_envelope(resp, 413, "body_too_large")


def test_unknown_path_and_method_use_the_envelope(client) -> None:
    assert_envelope(client.get("/nope"), 404, "not_found")
    assert_envelope(client.get("/affinity"), 405, "method_not_allowed")


def test_health_info(client) -> None:
    assert client.get("/healthz").json() == {"status": "alive"}
    assert client.get("/readyz").status_code == 200
    info = client.get("/info").json()
    assert info["backend"] == "hf" and info["model"] == "tiny-gpt2" and info["ready"]
    assert info["dtype"] == "float32" and info["scoring"] == DEFAULT_SCORING
    assert "{objects}" in info["prompt_template"]


def test_readyz_is_503_until_loaded(tiny_backend) -> None:
    gate = threading.Event()
    original = tiny_backend.load

    def slow_load() -> None:
        gate.wait(10)
        original()

    tiny_backend.load = slow_load
    app = create_app(Settings(backend="hf"), backend=tiny_backend)
    with TestClient(app) as c:
        resp = c.get("/readyz")
        assert_envelope(resp, 503, "not_ready")
        assert resp.headers["Retry-After"]
        assert_envelope(c.post("/room-distribution", json=BODY), 503)
        assert c.get("/healthz").status_code == 200
        gate.set()
        assert app.state.service.wait_ready(10)
        assert c.get("/readyz").status_code == 200


def test_load_error_is_reported(tiny_backend) -> None:
    def broken() -> None:
        raise OSError("weights missing")

    tiny_backend.load = broken
    app = create_app(Settings(backend="hf"), backend=tiny_backend)
    with TestClient(app) as c:
        for _ in range(100):
            if app.state.service.load_error:
                break
            threading.Event().wait(0.02)
        err = assert_envelope(c.get("/readyz"), 503)
        assert "weights missing" in err["message"]


def test_inprocess_matches_http(client, tiny_gpt2) -> None:
    from reasoner_fakes import CountingBackend

    reasoner = InProcessReasoner(Settings(backend="hf"), backend=CountingBackend(*tiny_gpt2))
    try:
        for path, method, body in [
            ("/room-distribution", reasoner.room_distribution, BODY),
            ("/affinity", reasoner.affinity, {"target": "sofa", "frontiers": BODY["frontiers"]}),
        ]:
            assert method(body) == client.post(path, json=body).json()
        from room_reasoner.errors import ReasonerError

        with pytest.raises(ReasonerError) as info:
            reasoner.affinity({"target": "", "frontiers": []})
        assert info.value.status == info.value.status_code == 422
        assert "target" in info.value.message
    finally:
        reasoner.close()


@pytest.mark.parametrize("mode", ["sentence_mean", "room_loglik", "room_mean", "calibrated"])
def test_every_mode_matches_its_formula(tiny_gpt2, mode) -> None:
    from reasoner_fakes import CountingBackend

    from room_reasoner.domain.equations import softmax
    from room_reasoner.domain.prompts import room_prompt, room_prompt_content_free

    backend = CountingBackend(*tiny_gpt2)
    reasoner = InProcessReasoner(Settings(backend="hf", scoring=mode), backend=backend)
    try:
        out = reasoner.room_distribution({"frontiers": [{"objects": ["lamp", "bed"]}]})
        scores = backend.score([room_prompt(("bed", "lamp"), r) for r in DEFAULT_ROOMS])
        free = backend.score([room_prompt_content_free(r) for r in DEFAULT_ROOMS])
        values = {
            "sentence_mean": [s.total_logprob / s.total_tokens for s in scores],
            "room_loglik": [s.cont_logprob for s in scores],
            "room_mean": [s.cont_logprob / s.cont_tokens for s in scores],
            "calibrated": [
                s.cont_logprob - f.cont_logprob for s, f in zip(scores, free, strict=True)
            ],
        }[mode]
        assert out["scoring"] == mode
        assert out["distributions"][0] == pytest.approx(softmax(values), abs=1e-6)
    finally:
        reasoner.close()


def test_object_cap_keeps_the_clients_ranking(client) -> None:
    """14 labels ranked by the client: the response uses the first 12 (listed sorted, as the
    prompt lists them) and returns the 13th and 14th in `dropped`; the same 12 in another
    order give the same prompt, hence the same distribution (one cache entry)."""
    ranked = [f"object {chr(ord('n') - i)}" for i in range(14)]  # reverse alphabetical
    body = {"frontiers": [{"objects": ranked}, {"objects": list(reversed(ranked[:12]))}]}
    for path, extra in (("/room-distribution", {}), ("/affinity", {"target": "bed"})):
        data = client.post(path, json={**body, **extra}).json()
        assert data["objects"][0] == sorted(ranked[:12]) == data["objects"][1]
        assert data["dropped"] == [["object b", "object a"], []]
        assert data["distributions"][0] == data["distributions"][1]
