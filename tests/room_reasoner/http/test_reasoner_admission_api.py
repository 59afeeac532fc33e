"""Admission over HTTP: the X-Request-Deadline-Ms header (validated, capped, in the spec), the
429 (overloaded) and 503 (deadline_exceeded) answers with Retry-After, and /metrics."""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor

import pytest
from fastapi.testclient import TestClient
from reasoner_fakes import CountingBackend

from room_reasoner.config import Settings
from room_reasoner.domain.prompts import Prompt, PromptScore
from room_reasoner.domain.schemas import DEADLINE_HEADER, MAX_REQUEST_DEADLINE_MS
from room_reasoner.http import create_app
from room_reasoner.runtime.admission import MAX_SHED_RETRY_AFTER_S, ServiceRate
from room_reasoner.runtime.batcher import MicroBatcher
from room_reasoner.runtime.service import ReasonerService


class GatedBackend(CountingBackend):
    """The tiny GPT-2 backend; while `gate` is clear a scoring call waits for it."""

    def __init__(self, *args: object) -> None:
        super().__init__(*args)  # type: ignore[arg-type]
        self.gate = threading.Event()
        self.gate.set()
        self.in_call = threading.Event()
        self.texts: list[str] = []

    def score(self, prompts: Sequence[Prompt]) -> list[PromptScore]:
        self.texts += [p.text for p in prompts]
        self.in_call.set()
        assert self.gate.wait(20), "test gate never opened"
        return super().score(prompts)


@pytest.fixture
def gated(tiny_gpt2):
    backend = GatedBackend(*tiny_gpt2)
    svc = ReasonerService(Settings(backend="hf", max_queue_wait_ms=500), backend)
    with TestClient(create_app(service=svc, load_in_background=False)) as client:
        yield client, svc, backend
    backend.gate.set()


def body(tag: str) -> dict:
    return {"frontiers": [{"objects": [f"{tag} lamp", f"{tag} bed"]}]}


def batcher_of(svc: ReasonerService) -> MicroBatcher:
    batcher = svc.require_reasoner().classifier.batcher  # type: ignore[attr-defined]
    assert isinstance(batcher, MicroBatcher)
    return batcher


def hold_one_batch(client: TestClient, backend: GatedBackend, pool: ThreadPoolExecutor):
    """Start a cache-miss request whose forward pass waits on the gate."""
    backend.gate.clear()
    backend.in_call.clear()
    held = pool.submit(client.post, "/room-distribution", json=body("held"))
    assert backend.in_call.wait(10)
    return held


@pytest.mark.parametrize(
    "value", ["abc", "", "0", "-5", "99", "150.5", str(MAX_REQUEST_DEADLINE_MS + 1)]
)
def test_a_bad_deadline_header_is_a_422_naming_it(gated, value: str) -> None:
    client, _, _ = gated
    resp = client.post("/room-distribution", json=body("x"), headers={DEADLINE_HEADER: value})
    assert resp.status_code == 422, resp.text
    err = resp.json()["error"]
    assert err["code"] == "validation_error" and DEADLINE_HEADER in err["message"]


def test_a_good_deadline_header_is_accepted_and_capped(gated) -> None:
    client, svc, _ = gated
    for path in ("/room-distribution", "/affinity"):
        payload = {**body("ok"), "target": "bed"} if path == "/affinity" else body("ok")
        resp = client.post(path, json=payload, headers={DEADLINE_HEADER: "250"})
        assert resp.status_code == 200, resp.text
    now = time.monotonic()
    assert svc.queue_deadline(250, arrival=now) == pytest.approx(now + 0.25)
    assert svc.queue_deadline(MAX_REQUEST_DEADLINE_MS, arrival=now) == pytest.approx(now + 0.5)
    assert svc.queue_deadline(None, arrival=now) == pytest.approx(now + 0.5)
    assert client.get("/info").json()["limits"]["max_queue_wait_ms"] == 500


def test_the_header_is_in_the_spec(gated) -> None:
    client, _, _ = gated
    spec = client.get("/openapi.json").json()
    for path in ("/v1/room-distribution", "/v1/affinity"):
        params = spec["paths"][path]["post"]["parameters"]
        (header,) = [p for p in params if p["name"] == DEADLINE_HEADER]
        assert header["in"] == "header" and not header.get("required", False)
        # A plain integer with the server's range (not `integer | null`).
        assert header["schema"] == {"type": "integer", "minimum": 100, "maximum": 600_000}
        assert "429" in header["description"] and "503" in header["description"]


def test_overload_is_refused_at_once_with_429_and_retry_after(gated) -> None:
    client, svc, backend = gated
    with ThreadPoolExecutor(2) as pool:
        held = hold_one_batch(client, backend, pool)
        batcher_of(svc).rate = slow = ServiceRate()
        slow.observe(1, 100.0)  # 0.01 sentences/s: the batch in flight takes hours
        start = time.monotonic()
        resp = client.post("/room-distribution", json=body("new"))
        assert time.monotonic() - start < 5  # answered without waiting for the batch
        assert resp.status_code == 429, resp.text
        assert resp.json()["error"]["code"] == "overloaded"
        assert resp.headers["Retry-After"] == str(MAX_SHED_RETRY_AFTER_S)
        other = client.post("/room-distribution", json=body("other"))
        assert other.status_code == 429
        backend.gate.set()
        assert held.result(20).status_code == 200
    again = client.post("/room-distribution", json=body("held"))  # a cache hit is never shed
    assert again.status_code == 200
    metrics = client.get("/metrics").text
    assert 'hro_shed_total{reason="expected_wait"} 2.0' in metrics
    assert "hro_service_rate_sentences_per_second" in metrics
    assert "hro_queue_wait_seconds_bucket" in metrics


def test_a_job_still_waiting_at_its_deadline_is_answered_503_unscored(gated) -> None:
    client, svc, backend = gated
    with ThreadPoolExecutor(2) as pool:
        held = hold_one_batch(client, backend, pool)
        batcher_of(svc).rate = fast = ServiceRate()
        fast.observe(10**6, 1.0)  # the batch in flight is expected to be done: admitted
        late = pool.submit(
            client.post, "/room-distribution", json=body("late"), headers={DEADLINE_HEADER: "100"}
        )
        time.sleep(0.4)  # well past the 100 ms deadline, still queued behind the held batch
        backend.gate.set()
        assert held.result(20).status_code == 200
        resp = late.result(20)
    assert resp.status_code == 503, resp.text
    assert resp.json()["error"]["code"] == "deadline_exceeded" and "Retry-After" in resp.headers
    assert any("held" in t for t in backend.texts)
    assert not any("late" in t for t in backend.texts)  # never scored
    assert 'hro_shed_total{reason="deadline"} 1.0' in client.get("/metrics").text
