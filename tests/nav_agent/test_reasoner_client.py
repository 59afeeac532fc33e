"""HTTP client retries, backoff, cooldown and error mapping (httpx.MockTransport)."""

from __future__ import annotations

import json

import httpx
import pytest
from fake_clock import Clock, mock_client

from nav_agent.reasoner_client import (
    InProcessReasonerClient,
    ReasonerRequestError,
    ReasonerResponseError,
    ReasonerUnavailable,
    check_affinity_response,
)

BODY = {"target": "bed", "frontiers": [{"objects": ["pillow"]}, {"objects": []}], "method": "room"}
OK = {
    "target": "bed",
    "target_rooms": ["bedroom"],
    "affinities": [0.7, 0.1],
    "normalized": [1.0, 0.1 / 0.7],
    "distributions": [[0.7, 0.3], [0.1, 0.9]],
    "rooms": ["bedroom", "kitchen"],
}


def test_success_posts_the_body_once():
    seen = []

    def handler(request: httpx.Request) -> httpx.Response:
        seen.append((request.url.path, json.loads(request.content)))
        return httpx.Response(200, json=OK)

    clock = Clock()
    c = mock_client(handler, clock)
    assert c.affinity(BODY) == OK
    assert seen == [("/v1/affinity", BODY)] and clock.sleeps == []


def test_retries_503_and_429_with_backoff_and_retry_after():
    replies = iter(
        [
            httpx.Response(503, json={"detail": "busy"}),
            httpx.Response(429, json={"detail": "slow down"}, headers={"Retry-After": "1.5"}),
            httpx.Response(200, json=OK),
        ]
    )
    clock = Clock()
    c = mock_client(lambda r: next(replies), clock, max_attempts=3, backoff_initial_s=0.25)
    assert c.affinity(BODY)["affinities"] == [0.7, 0.1]
    assert clock.sleeps == [0.25, 1.5]  # backoff, then the server's Retry-After


def test_unreachable_is_bounded_then_cooldown_then_recovers():
    state = {"up": False, "calls": 0}

    def handler(request: httpx.Request) -> httpx.Response:
        state["calls"] += 1
        if not state["up"]:
            raise httpx.ConnectError("connection refused", request=request)
        return httpx.Response(200, json=OK)

    clock = Clock()
    c = mock_client(
        handler, clock, max_attempts=3, backoff_initial_s=0.5, backoff_max_s=0.75, cooldown_s=5.0
    )
    with pytest.raises(ReasonerUnavailable, match="3 attempts"):
        c.affinity(BODY)
    assert state["calls"] == 3 and clock.sleeps == [0.5, 0.75]
    with pytest.raises(ReasonerUnavailable, match="cooldown"):
        c.affinity(BODY)  # refused without touching the network
    assert state["calls"] == 3
    clock.t += 5.0
    state["up"] = True
    assert c.affinity(BODY) == OK  # the service is used again once it is back


def test_retry_after_is_capped():
    clock = Clock()
    c = mock_client(
        lambda r: httpx.Response(503, headers={"Retry-After": "600"}),
        clock,
        max_attempts=2,
        retry_after_cap_s=10.0,
        cooldown_s=1.0,
    )
    with pytest.raises(ReasonerUnavailable):
        c.affinity(BODY)
    assert clock.sleeps == [10.0]
    with pytest.raises(ReasonerUnavailable, match="cooldown"):  # cooldown honours Retry-After
        clock.t += 100.0
        c.affinity(BODY)


def test_client_errors_are_not_retried_and_carry_the_message():
    calls = []

    def handler(request: httpx.Request) -> httpx.Response:
        calls.append(1)
        return httpx.Response(422, json={"detail": "frontiers must not be empty"})

    c = mock_client(handler, Clock())
    with pytest.raises(ReasonerRequestError, match="422: frontiers must not be empty"):
        c.affinity(BODY)
    assert len(calls) == 1


def test_response_checks():
    check_affinity_response(BODY, OK)
    with pytest.raises(ReasonerResponseError, match="2 affinities"):
        check_affinity_response(BODY, {**OK, "affinities": [0.1]})
    with pytest.raises(ReasonerResponseError, match="one value per room"):
        check_affinity_response(BODY, {**OK, "distributions": [[1.0], [1.0]]})
    obj_body = {**BODY, "method": "object"}
    check_affinity_response(obj_body, {"affinities": [0.2, 0.3]})


def test_info_is_a_get_with_the_same_retries_and_key():
    seen = []

    def handler(request: httpx.Request) -> httpx.Response:
        seen.append((request.method, request.url.path, request.headers.get("X-API-Key")))
        if len(seen) == 1:
            return httpx.Response(503, json={"detail": "loading"})
        return httpx.Response(200, json={"model": "m", "backend": "b"})

    c = mock_client(handler, Clock(), api_key="k")
    assert c.info() == {"model": "m", "backend": "b"}
    assert seen == [("GET", "/v1/info", "k")] * 2


def test_in_process_client_wraps_a_reasoner_object():
    class Fake:
        def affinity(self, body):
            if not body["frontiers"]:
                raise ValueError("frontiers must not be empty")
            return OK

        def info(self):
            return {"model": "fake", "backend": "none"}

    c = InProcessReasonerClient(reasoner=Fake())
    assert c.affinity(BODY) == OK
    assert c.info()["model"] == "fake"
    with pytest.raises(ReasonerRequestError, match="must not be empty"):
        c.affinity({**BODY, "frontiers": []})
