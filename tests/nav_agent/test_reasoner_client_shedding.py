"""The client under the service's load shedding (429 overloaded, 503 deadline_exceeded): no
retry within the call, calls skipped for the Retry-After, then the service used again; a fake
clock throughout (the agent's side: tests/nav_agent/agent/test_agent_shedding.py)."""

from __future__ import annotations

import httpx
import pytest
from fake_clock import Clock
from fake_clock import mock_client as make_client

from nav_agent.reasoner_client import (
    InProcessReasonerClient,
    ReasonerRequestError,
    ReasonerUnavailable,
)

BODY = {"target": "bed", "frontiers": [{"objects": ["pillow"]}, {"objects": []}], "method": "room"}


def ok_for(n: int) -> dict:
    return {
        "target": "bed",
        "target_rooms": ["bedroom"],
        "affinities": [0.5] * n,
        "normalized": [1.0] * n,
        "distributions": [[0.5, 0.5]] * n,
        "labels": ["bedroom", "kitchen"],
    }


def shed(status: int, code: str, retry_after: str | None) -> httpx.Response:
    headers = {"Retry-After": retry_after} if retry_after is not None else {}
    body = {"error": {"status": status, "code": code, "message": "busy"}}
    return httpx.Response(status, json=body, headers=headers)


@pytest.mark.parametrize(("status", "code"), [(429, "overloaded"), (503, "deadline_exceeded")])
def test_a_shed_answer_fails_fast_and_backs_off_by_retry_after(status: int, code: str) -> None:
    replies = [shed(status, code, "3"), httpx.Response(200, json=ok_for(2))]
    calls: list[float] = []
    clock = Clock()

    def handler(request: httpx.Request) -> httpx.Response:
        calls.append(clock.t)
        return replies.pop(0)

    c = make_client(handler, clock, max_attempts=3, cooldown_s=5.0)
    with pytest.raises(ReasonerUnavailable, match="shed"):
        c.affinity(BODY)
    assert calls == [0.0] and clock.sleeps == []  # one attempt, no waiting inside the call
    clock.t = 2.9
    with pytest.raises(ReasonerUnavailable, match="cooldown"):
        c.affinity(BODY)  # within Retry-After: not sent
    assert len(calls) == 1
    clock.t = 3.0
    assert c.affinity(BODY)["affinities"] == [0.5, 0.5]  # Retry-After (not cooldown_s) later
    assert calls == [0.0, 3.0]


def test_the_backoff_is_capped_and_defaults_to_the_cooldown() -> None:
    clock = Clock()
    replies = [shed(429, "overloaded", "600"), shed(503, "deadline_exceeded", None)]
    c = make_client(lambda r: replies.pop(0), clock, retry_after_cap_s=10.0, cooldown_s=4.0)
    with pytest.raises(ReasonerUnavailable):
        c.affinity(BODY)
    clock.t = 10.0  # capped at retry_after_cap_s
    with pytest.raises(ReasonerUnavailable, match="shed"):
        c.affinity(BODY)  # sent again; no Retry-After this time: cooldown_s
    clock.t = 13.9
    with pytest.raises(ReasonerUnavailable, match="cooldown"):
        c.affinity(BODY)
    assert replies == [] and clock.sleeps == []


def test_other_429_and_503_are_still_retried_within_the_call() -> None:
    clock = Clock()
    replies = [
        shed(429, "queue_full", "1"),
        shed(503, "not_ready", "2"),
        httpx.Response(200, json=ok_for(2)),
    ]
    c = make_client(lambda r: replies.pop(0), clock, max_attempts=3)
    assert c.affinity(BODY)["affinities"] == [0.5, 0.5]
    assert clock.sleeps == [1.0, 2.0]


def test_in_process_overload_is_unavailable_not_a_request_error() -> None:
    class Busy(Exception):
        status_code = 429

    class Invalid(Exception):
        status_code = 422

    class Reasoner:
        def __init__(self, exc: Exception) -> None:
            self.exc = exc

        def affinity(self, body):
            raise self.exc

    with pytest.raises(ReasonerUnavailable):
        InProcessReasonerClient(reasoner=Reasoner(Busy("overloaded"))).affinity(BODY)
    with pytest.raises(ReasonerRequestError):
        InProcessReasonerClient(reasoner=Reasoner(Invalid("bad"))).affinity(BODY)
