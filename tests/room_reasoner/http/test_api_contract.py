"""The spec says what the server enforces: operation ids, tags, examples, declared headers,
the label and override-list rules, 415, one error envelope, /v1 paths with their aliases and
the optional CORS (the tiny GPT-2 backend injected; the spec is the served one)."""

from __future__ import annotations

import json
import re
import unicodedata

import jsonschema
import pytest
from fastapi.testclient import TestClient
from reasoner_http import make_client

from room_reasoner.config import Settings
from room_reasoner.domain.labels import normalize_label
from room_reasoner.domain.schemas import (
    LABEL_PATTERN,
    MAX_BODY_BYTES,
    REFUSED_LABEL_CHARS,
    AffinityRequest,
)
from room_reasoner.http import create_app
from room_reasoner.http.openapi_examples import REQUESTS, RESPONSES
from room_reasoner.http.routes import ALIASES

OPERATIONS = {
    ("/v1/room-distribution", "post"): ("room_distribution", "scoring"),
    ("/v1/affinity", "post"): ("affinity", "scoring"),
    ("/v1/room-adjacency", "post"): ("room_adjacency", "scoring"),
    ("/v1/info", "get"): ("info", "service"),
    ("/healthz", "get"): ("healthz", "operations"),
    ("/readyz", "get"): ("readyz", "operations"),
    ("/metrics", "get"): ("metrics", "operations"),
}
KEY = "contract-key"


@pytest.fixture
def client(tiny_backend):
    with make_client(tiny_backend, rate_limit_rps=0) as c:
        yield c


@pytest.fixture
def spec(client) -> dict:
    return client.get("/openapi.json").json()


def response_schema(spec: dict, op: dict, status: str) -> dict:
    """The JSON schema of one response, resolvable against the spec's components."""
    media = "text/plain" if op["operationId"] == "metrics" else "application/json"
    schema = op["responses"][status]["content"][media]["schema"]
    return {**schema, "components": spec["components"]}


def test_operation_ids_and_tags(spec) -> None:
    found = {
        (path, method): (op["operationId"], op["tags"][0])
        for path, ops in spec["paths"].items()
        for method, op in ops.items()
    }
    assert found == OPERATIONS
    assert {t["name"] for t in spec["tags"]} == {"scoring", "service", "operations"}
    names = set(spec["components"]["schemas"])
    assert not [n for n in names if "_get" in n.lower() or "Healthz" in n], names


def test_each_operation_has_an_accepted_example_and_a_valid_example_response(client, spec) -> None:
    for (path, method), (name, _) in OPERATIONS.items():
        op = spec["paths"][path][method]
        if method == "post":
            example = op["requestBody"]["content"]["application/json"]["example"]
            assert example == REQUESTS[name]
            resp = client.post(path, json=example)
        else:
            resp = client.get(path)
        assert resp.status_code == 200, (path, resp.text)
        media = "text/plain" if name == "metrics" else "application/json"
        shown = op["responses"]["200"]["content"][media]["example"]
        assert shown == RESPONSES[name]
        if media == "application/json":
            schema = response_schema(spec, op, "200")
            jsonschema.validate(shown, schema)
            jsonschema.validate(resp.json(), schema)


def test_declared_headers_and_typed_probes(spec) -> None:
    for path, ops in spec["paths"].items():
        for op in ops.values():
            for status, resp in op["responses"].items():
                headers = resp.get("headers", {})
                if status in ("429", "503"):
                    assert headers["Retry-After"]["required"], (path, status)
                if status == "401":
                    assert "WWW-Authenticate" in headers, path
    ready = spec["paths"]["/readyz"]["get"]["responses"]["200"]["content"]["application/json"]
    assert ready["schema"]["$ref"].endswith("/ReadyResponse")
    post = spec["paths"]["/v1/affinity"]["post"]["responses"]
    assert str(MAX_BODY_BYTES) in post["413"]["description"]
    assert "50 requests/s" in post["429"]["description"]
    assert "415" in post


def test_label_rule_refuses_exactly_the_bmp_control_format_private_chars() -> None:
    refused = re.compile(f"[{REFUSED_LABEL_CHARS}]")
    for cp in range(0x10000):
        char = chr(cp)
        category = unicodedata.category(char)
        if category != "Cs":  # lone surrogates: refused outside the pattern
            assert bool(refused.fullmatch(char)) == (category in ("Cc", "Cf", "Co")), hex(cp)


@pytest.mark.parametrize(
    "label", ["a", " a ", "_x_", "Küche", "tv\u00a0monitor", "🛋", "a" * 64, "\u0378"]
)
def test_labels_the_pattern_admits_are_accepted(label) -> None:
    assert re.fullmatch(LABEL_PATTERN, label)
    AffinityRequest.model_validate({"target": label, "frontiers": [{"objects": [label]}]})
    assert normalize_label(label)


@pytest.mark.parametrize(
    "label",
    [" ", "_", " _\u3000_ ", "a\nb", "a\x00", "\u200bx", "x\ufeff", "\ue000", "\x85", "a\ud800"],
)
def test_labels_the_pattern_refuses_are_refused(client, label) -> None:
    assert not re.fullmatch(LABEL_PATTERN, label) or label == "a\ud800"
    body = json.dumps({"target": label, "frontiers": [{"objects": []}]})  # \u-escaped
    resp = client.post("/v1/affinity", content=body, headers={"Content-Type": "application/json"})
    assert resp.status_code == 422, resp.text
    assert resp.json()["error"]["details"][0]["field"] == "target"


def test_override_lists_colliding_after_normalisation_name_the_entries(client) -> None:
    body = {"frontiers": [{"objects": []}], "rooms": ["Kitchen", "bath", "kitchen", "Bath_"]}
    resp = client.post("/v1/room-distribution", json=body)
    assert resp.status_code == 422, resp.text
    message = resp.json()["error"]["message"]
    assert "[0] 'Kitchen' and [2] 'kitchen' are both 'kitchen'" in message
    assert "[1] 'bath' and [3] 'Bath_' are both 'bath'" in message
    body = {"target": "bed", "method": "object", "frontiers": [{"objects": []}]}
    resp = client.post("/v1/affinity", json={**body, "goals": ["ArmChair", "arm chair"]})
    assert "'ArmChair' and [1] 'arm chair' are both 'arm chair'" in resp.text


@pytest.mark.parametrize("value", ["null", "", "1.5", "99", "600001", "abc"])
def test_deadline_header_must_be_an_integer_in_range(client, value) -> None:
    headers = {"X-Request-Deadline-Ms": value}
    resp = client.post("/v1/room-distribution", json=REQUESTS["room_distribution"], headers=headers)
    assert resp.status_code == 422, resp.text
    for ok in ("100", "600000"):
        headers = {"X-Request-Deadline-Ms": ok}
        resp = client.post(
            "/v1/room-distribution", json=REQUESTS["room_distribution"], headers=headers
        )
        assert resp.status_code == 200, resp.text


@pytest.mark.parametrize("content_type", ["text/plain", "application/x-www-form-urlencoded", None])
def test_a_body_that_is_not_json_is_415(client, content_type) -> None:
    headers = {"Content-Type": content_type} if content_type else {}
    body = json.dumps(REQUESTS["affinity"]).encode()
    resp = client.post("/v1/affinity", content=body, headers=headers)  # None: no header
    assert resp.status_code == 415, resp.text
    assert resp.json()["error"]["code"] == "unsupported_media_type"
    ok = client.post(
        "/affinity", content=body, headers={"Content-Type": "application/json; charset=utf-8"}
    )
    assert ok.status_code == 200, ok.text


def error_responses(backend) -> dict[int, object]:
    """One response of each error status, from apps set up to give it."""
    out = {}
    with make_client(backend, api_key=KEY, rate_limit_rps=1, rate_limit_burst=1) as keyed:
        out[401] = keyed.get("/v1/info")
        keyed.get("/v1/info", headers={"X-API-Key": KEY})
        out[429] = keyed.get("/v1/info", headers={"X-API-Key": KEY})
    with make_client(backend, rate_limit_rps=0) as c:
        out[404] = c.get("/nowhere")
        out[413] = c.post(
            "/v1/affinity",
            content=b"x" * (MAX_BODY_BYTES + 1),
            headers={"Content-Type": "application/json"},
        )
        out[415] = c.post("/v1/affinity", content=b"{}", headers={"Content-Type": "text/plain"})
        out[422] = c.post("/v1/affinity", json={"target": ""})
    app = create_app(Settings(backend="hf", rate_limit_rps=0), backend=backend)
    app.state.service.start = lambda background: None  # never loads: not ready
    with TestClient(app) as c:
        out[503] = c.post("/v1/affinity", json=REQUESTS["affinity"])
    return out


def test_every_error_status_uses_the_one_envelope(tiny_backend, spec) -> None:
    envelope = {**spec["components"]["schemas"]["ErrorResponse"], "components": spec["components"]}
    for status, resp in error_responses(tiny_backend).items():
        assert resp.status_code == status, (status, resp.text)
        body = resp.json()
        jsonschema.validate(body, envelope)
        assert set(body["error"]) == {"status", "code", "message", "details"}, status
        assert body["error"]["status"] == status and isinstance(body["error"]["details"], list)
        # Serialised alike whether a handler or a pure ASGI middleware answered.
        assert resp.content == json.dumps(body, ensure_ascii=False, separators=(",", ":")).encode()
        if status in (429, 503):
            assert int(resp.headers["Retry-After"]) >= 0
        if status == 401:
            assert resp.headers["WWW-Authenticate"].startswith("Bearer")


def test_unversioned_aliases_answer_like_v1(client) -> None:
    assert set(ALIASES) == {"/room-distribution", "/affinity", "/room-adjacency", "/info"}
    for alias, versioned in ALIASES.items():
        if alias == "/info":
            assert client.get(alias).json() == client.get(versioned).json()
            continue
        name = alias.strip("/").replace("-", "_")
        a = client.post(alias, json=REQUESTS[name])
        b = client.post(versioned, json=REQUESTS[name])
        assert a.status_code == b.status_code == 200 and a.json() == b.json()


def test_cors_is_off_by_default_and_on_with_hro_cors_origins(tiny_backend, client) -> None:
    origin = {"Origin": "http://lab.example"}
    assert "access-control-allow-origin" not in client.get("/v1/info", headers=origin).headers
    settings = Settings.from_env({"HRO_CORS_ORIGINS": "http://lab.example, http://b.example"})
    app = create_app(
        settings.with_overrides(backend="hf"), backend=tiny_backend, load_in_background=False
    )
    with TestClient(app) as c:
        got = c.get("/v1/info", headers=origin).headers
        assert got["access-control-allow-origin"] == "http://lab.example"
        pre = c.options(
            "/v1/affinity",
            headers={
                **origin,
                "Access-Control-Request-Method": "POST",
                "Access-Control-Request-Headers": "X-Request-Deadline-Ms",
            },
        )
        assert pre.status_code == 200, pre.text
        other = c.get("/v1/info", headers={"Origin": "http://evil.example"}).headers
        assert "access-control-allow-origin" not in other
