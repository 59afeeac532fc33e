"""A fake clock for the reasoner client's retry and back-off tests, and a client on it.

`Clock()` is both the client's `clock` (call it: the fake time) and, through `sleep`, its
`sleep` (advances the time and records each sleep); `mock_client` builds an
`HTTPReasonerClient` whose transport is `httpx.MockTransport(handler)` and whose time is the
clock's.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import httpx

from nav_agent.config import ReasonerClientConfig
from nav_agent.reasoner_client import HTTPReasonerClient


class Clock:
    def __init__(self) -> None:
        self.t = 0.0
        self.sleeps: list[float] = []

    def sleep(self, s: float) -> None:
        self.sleeps.append(s)
        self.t += s

    def __call__(self) -> float:
        return self.t


def mock_client(
    handler: Callable[[httpx.Request], httpx.Response], clock: Clock, **cfg: Any
) -> HTTPReasonerClient:
    conf = ReasonerClientConfig(base_url="http://reasoner.test", **cfg)
    return HTTPReasonerClient(
        conf, transport=httpx.MockTransport(handler), sleep=clock.sleep, clock=clock
    )
