"""Security basics of the reasoner service: loopback default, optional API key, request size
and per-client rate limits, and no internals (stack traces, exception text) in responses."""

from __future__ import annotations

import httpx
import pytest
from fastapi.testclient import TestClient
from reliability_support import FakeBackend

from nav_agent.config import ReasonerClientConfig
from nav_agent.eval.cli_args import eval_parser
from nav_agent.reasoner_client import HTTPReasonerClient, ReasonerRequestError
from room_reasoner.config import Settings, SettingsError
from room_reasoner.domain.schemas import MAX_BODY_BYTES
from room_reasoner.errors import BackendUnavailable
from room_reasoner.http import create_app
from room_reasoner.http.security import MAX_TRACKED_CLIENTS, TokenBuckets
from room_reasoner.launch import cli as reasoner_cli

KEY = "s3cret-key-for-tests"
BODY = {"target": "bed", "frontiers": [{"objects": ["bed", "lamp"]}]}
# Every route of the app but the probes: each must refuse a request without the key.
PROTECTED = [
    ("POST", "/affinity"),
    ("POST", "/room-distribution"),
    ("POST", "/room-adjacency"),
    ("POST", "/v1/room-adjacency"),
    ("GET", "/info"),
    ("GET", "/metrics"),
    ("GET", "/openapi.json"),
    ("GET", "/docs"),
    ("GET", "/no-such-path"),
]


def make_client(backend: FakeBackend | None = None, **settings: object) -> TestClient:
    app = create_app(
        Settings(backend="hf", **settings),  # type: ignore[arg-type]
        backend=backend or FakeBackend(),
        load_in_background=False,
    )
    return TestClient(app, raise_server_exceptions=False)


def envelope_of(resp: httpx.Response, status: int, code: str) -> dict:
    assert resp.status_code == status, resp.text
    assert resp.headers["content-type"].startswith("application/json")
    err = resp.json()["error"]
    assert (err["status"], err["code"]) == (status, code) and err["message"]
    return err


def test_serve_binds_loopback_by_default() -> None:
    args = reasoner_cli.build_parser().parse_args(["serve"])
    assert args.host == "127.0.0.1"
    assert Settings().api_key is None and "api_key" not in repr(Settings(api_key="x"))


@pytest.mark.parametrize(("method", "path"), PROTECTED)
def test_every_endpoint_but_the_probes_needs_the_key(method: str, path: str) -> None:
    with make_client(api_key=KEY) as client:
        json_body = None
        if method == "POST":
            bodies = {"/affinity": BODY, "/room-distribution": {"frontiers": BODY["frontiers"]}}
            json_body = bodies.get(path, {"from_rooms": ["kitchen"]})
        missing = client.request(method, path, json=json_body)
        err = envelope_of(missing, 401, "unauthorized")
        assert "missing" in err["message"] and missing.headers["WWW-Authenticate"]
        wrong = client.request(method, path, json=json_body, headers={"X-API-Key": "nope"})
        assert "invalid" in envelope_of(wrong, 401, "unauthorized")["message"]
        basic = client.request(method, path, json=json_body, headers={"Authorization": KEY})
        envelope_of(basic, 401, "unauthorized")  # a bare value is not a Bearer token
        for headers in ({"X-API-Key": KEY}, {"Authorization": f"Bearer {KEY}"}):
            ok = client.request(method, path, json=json_body, headers=headers)
            assert ok.status_code == (404 if path == "/no-such-path" else 200), ok.text


def test_probes_are_open_with_a_key() -> None:
    with make_client(api_key=KEY) as client:
        assert client.get("/healthz").status_code == 200
        assert client.get("/readyz").status_code == 200


def test_without_a_key_configured_nothing_is_required() -> None:
    with make_client() as client:
        assert client.post("/affinity", json=BODY).status_code == 200


def test_empty_key_setting_is_refused() -> None:
    with pytest.raises(SettingsError, match="api_key"):
        Settings(api_key="  ")
    assert Settings.from_env({"HRO_API_KEY": KEY}).api_key == KEY


def test_agent_client_sends_the_key() -> None:
    app = create_app(Settings(api_key=KEY), backend=FakeBackend(), load_in_background=False)
    with TestClient(app) as server:
        transport = httpx.MockTransport(lambda r: _forward(server, r))
        good = HTTPReasonerClient(ReasonerClientConfig(api_key=KEY), transport=transport)
        assert good.affinity(BODY)["affinities"]
        bad = HTTPReasonerClient(ReasonerClientConfig(), transport=transport)
        with pytest.raises(ReasonerRequestError, match="401"):
            bad.affinity(BODY)
    assert "api_key" not in repr(ReasonerClientConfig(api_key=KEY))


def _forward(server: TestClient, request: httpx.Request) -> httpx.Response:
    resp = server.request(
        request.method, request.url.path, content=request.content, headers=request.headers
    )
    return httpx.Response(resp.status_code, content=resp.content, headers=resp.headers)


def test_hro_eval_takes_the_key_from_flag_or_env(monkeypatch) -> None:
    from nav_agent.eval.cli import spec_from_args

    base = ["--houses", ".", "--out", "x", "--reasoner-url", "http://127.0.0.1:1"]
    args = eval_parser().parse_args([*base, "--reasoner-api-key", "flag-key"])
    assert spec_from_args(args, "hro").reasoner.api_key == "flag-key"
    monkeypatch.setenv("HRO_API_KEY", "env-key")
    spec = spec_from_args(eval_parser().parse_args(base), "hro")
    assert spec.reasoner.api_key == "env-key" and "env-key" not in repr(spec)
    assert spec.settings_json()["reasoner"]["api_key"] == "(set)"


def test_rate_limit_gives_429_with_retry_after() -> None:
    with make_client(rate_limit_rps=0.5, rate_limit_burst=3) as client:
        codes = [client.get("/info").status_code for _ in range(3)]
        assert codes == [200, 200, 200]
        limited = client.post("/affinity", json=BODY)
        err = envelope_of(limited, 429, "rate_limited")
        assert int(limited.headers["Retry-After"]) >= 1 and "0.5/s" in err["message"]
        for _ in range(5):  # probes stay open for health checks
            assert client.get("/healthz").status_code == 200


def test_rate_limit_off() -> None:
    with make_client(rate_limit_rps=0, rate_limit_burst=1) as client:
        assert all(client.get("/info").status_code == 200 for _ in range(20))


def test_token_bucket_refills_and_stays_bounded() -> None:
    now = [0.0]
    buckets = TokenBuckets(2.0, 2, max_clients=3, clock=lambda: now[0])
    assert buckets.take("a") == 0 and buckets.take("a") == 0
    assert buckets.take("a") == pytest.approx(0.5)  # one token comes back after 0.5 s
    now[0] += 0.5
    assert buckets.take("a") == 0
    for client in "bcdef":
        buckets.take(client)
    assert len(buckets) == 3  # least recently seen clients are forgotten
    assert MAX_TRACKED_CLIENTS >= 1000


def test_body_limit_applies_with_the_key() -> None:
    with make_client(api_key=KEY) as client:
        big = {"frontiers": [{"objects": ["x" * 60] * 60}] * 200}
        resp = client.post("/room-distribution", json=big, headers={"X-API-Key": KEY})
        assert len(resp.request.content) > MAX_BODY_BYTES
        envelope_of(resp, 413, "body_too_large")


SECRET = "Traceback (most recent call last): File /srv/secret_path.py, line 7, password=hunter2"


@pytest.mark.parametrize("path", ["/affinity", "/room-distribution", "/room-adjacency"])
def test_unexpected_backend_errors_are_a_clean_500(path: str) -> None:
    backend = FakeBackend()
    bodies = {"/affinity": BODY, "/room-adjacency": {"from_rooms": ["kitchen"]}}
    with make_client(backend) as client:
        backend.fail_with = RuntimeError(SECRET)
        body = bodies.get(path, {"frontiers": BODY["frontiers"]})
        resp = client.post(path, json=body)
        err = envelope_of(resp, 500, "internal_error")
        for leak in ("Traceback", "secret_path", "hunter2", 'File "'):
            assert leak not in resp.text
        assert "see logs" in err["message"]
        backend.fail_with = None  # the service keeps working afterwards
        assert client.post(path, json=body).status_code == 200


def test_unavailable_backend_is_503_with_retry_after() -> None:
    backend = FakeBackend()
    with make_client(backend, retry_after_s=3) as client:
        backend.fail_with = BackendUnavailable("engine down", retry_after_s=3)
        resp = client.post("/affinity", json=BODY)
        envelope_of(resp, 503, "backend_unavailable")
        assert resp.headers["Retry-After"] == "3"
