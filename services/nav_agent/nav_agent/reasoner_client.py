"""Clients of the room reasoner (contract 3), over HTTP or in-process.

Both satisfy `nav_agent.contracts.ReasonerClient`: `affinity(body: dict) -> dict` takes and
returns the JSON bodies of POST /v1/affinity, so the agent's decisions do not depend on the
transport, and `info() -> dict` returns GET /v1/info (model, backend) for the run's summary.

- `HTTPReasonerClient`: one pooled `httpx.Client` with explicit connect/read timeouts. A call
  is tried up to `max_attempts` times on connection errors, timeouts, 429 and 503, waiting
  with exponential backoff (`backoff_initial_s` doubled, capped at `backoff_max_s`) or the
  server's Retry-After (capped at `retry_after_cap_s`). When the attempts are used up it
  raises `ReasonerUnavailable` and refuses further calls for `cooldown_s` (or the
  Retry-After) without touching the network, so an absent service costs an episode little;
  after the cooldown it tries again. A load-shedding answer (429 `overloaded`: the service
  does not expect to start the request within its deadline; 503 `deadline_exceeded`: it waited
  past it unscored) is not retried within the call: the service asked for less load, so the
  call fails at once (the agent decides on mixed criteria) and calls are skipped for the
  Retry-After (capped at `retry_after_cap_s`; `cooldown_s` without one). Other 4xx/5xx
  raise `ReasonerRequestError` with the server's message. `api_key` (config) is sent as
  `X-API-Key` on every request.
- `InProcessReasonerClient`: wraps `room_reasoner.inprocess.InProcessReasoner` (imported
  lazily; optional extra `inprocess`).

`check_affinity_response` validates a response against the request (one affinity and one
distribution per frontier) and raises `ReasonerResponseError` otherwise;
`check_adjacency_response` does the same for POST /v1/room-adjacency (`room_adjacency(body)`,
`nav_agent.contracts.RoomAdjacencyClient`): one distribution per from room over the room list,
finite, non-negative, summing to 1.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any, NoReturn

import httpx

from nav_agent.config import ReasonerClientConfig
from nav_agent.contracts import ReasonerClient

__all__ = [
    "HTTPReasonerClient",
    "InProcessReasonerClient",
    "ReasonerClient",
    "ReasonerError",
    "ReasonerRequestError",
    "ReasonerResponseError",
    "ReasonerUnavailable",
    "check_adjacency_response",
    "check_affinity_response",
    "distribution_labels",
]

RETRY_STATUS = (429, 503)
# Error codes (of the service's envelope) of load-shedding answers: fail fast, back off.
SHED_CODES = ("overloaded", "deadline_exceeded")


class ReasonerError(RuntimeError):
    """Base class of reasoner failures; the agent falls back to mixed criteria on any."""


class ReasonerUnavailable(ReasonerError):
    """The service could not be reached (or stayed overloaded) within the bounded retries."""


class ReasonerRequestError(ReasonerError):
    """The service answered with an error other than 429/503."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(f"reasoner answered {status}: {message}")
        self.status = status


class ReasonerResponseError(ReasonerError):
    """The response does not match the request."""


def _retry_after_s(response: httpx.Response) -> float | None:
    value = response.headers.get("Retry-After")
    if value is None:
        return None
    try:
        seconds = float(value)
    except ValueError:
        return None
    return seconds if math.isfinite(seconds) and seconds >= 0 else None


def _error_code(response: httpx.Response) -> str | None:
    """The `error.code` of the service's envelope, if the body has one."""
    try:
        data = response.json()
    except ValueError:
        return None
    error = data.get("error") if isinstance(data, dict) else None
    code = error.get("code") if isinstance(error, dict) else None
    return code if isinstance(code, str) else None


def _error_message(response: httpx.Response) -> str:
    try:
        data = response.json()
    except ValueError:
        return response.text[:200]
    if isinstance(data, dict):
        for key in ("detail", "error", "message"):
            if key in data:
                return str(data[key])[:500]
    return str(data)[:500]


class HTTPReasonerClient:
    def __init__(
        self,
        config: ReasonerClientConfig | None = None,
        *,
        transport: httpx.BaseTransport | None = None,
        sleep: Callable[[float], None] = time.sleep,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.config = config or ReasonerClientConfig()
        cfg = self.config
        self._client = httpx.Client(
            base_url=cfg.base_url,
            timeout=httpx.Timeout(cfg.read_timeout_s, connect=cfg.connect_timeout_s),
            limits=httpx.Limits(
                max_connections=cfg.max_connections, max_keepalive_connections=cfg.max_connections
            ),
            transport=transport,
            headers={"X-API-Key": cfg.api_key} if cfg.api_key else None,
        )
        self._sleep = sleep
        self._clock = clock
        self._blocked_until = 0.0
        self.attempts = 0  # HTTP requests sent, for tests and logs

    def close(self) -> None:
        self._client.close()

    def __enter__(self) -> HTTPReasonerClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def affinity(self, body: dict[str, Any]) -> dict[str, Any]:
        return self._request("/v1/affinity", body)

    def room_distribution(self, body: dict[str, Any]) -> dict[str, Any]:
        """POST /room-distribution (the window policies need `affinity` only; the room graph's
        region classifier asks this)."""
        return self._request("/v1/room-distribution", body)

    def room_adjacency(self, body: dict[str, Any]) -> dict[str, Any]:
        """POST /room-adjacency: P(room through a door | from room) per `from_rooms` entry."""
        return self._request("/v1/room-adjacency", body)

    def info(self) -> dict[str, Any]:
        return self._request("/v1/info", None)

    def _request(self, path: str, body: dict[str, Any] | None) -> dict[str, Any]:
        """POST `body` to `path` (GET when `body` is None) with the bounded retries."""
        cfg = self.config
        now = self._clock()
        if now < self._blocked_until:
            raise ReasonerUnavailable(
                f"reasoner in cooldown for {self._blocked_until - now:.1f} s after a failure"
            )
        delay = cfg.backoff_initial_s
        last = "no attempt made"
        retry_after: float | None = None
        for attempt in range(cfg.max_attempts):
            if attempt > 0:
                wait = min(retry_after, cfg.retry_after_cap_s) if retry_after is not None else delay
                self._sleep(wait)
                delay = min(delay * 2, cfg.backoff_max_s)
            retry_after = None
            self.attempts += 1
            try:
                if body is None:
                    response = self._client.get(path)
                else:
                    response = self._client.post(path, json=body)
            except (httpx.TransportError, httpx.TimeoutException) as exc:
                last = f"{type(exc).__name__}: {exc}"
                continue
            if response.status_code in RETRY_STATUS:
                retry_after = _retry_after_s(response)
                last = f"status {response.status_code}: {_error_message(response)}"
                if _error_code(response) in SHED_CODES:
                    self._shed(retry_after, last)
                continue
            if response.status_code >= 400:
                raise ReasonerRequestError(response.status_code, _error_message(response))
            try:
                data = response.json()
            except ValueError as exc:
                raise ReasonerResponseError(f"response is not JSON: {exc}") from exc
            if not isinstance(data, dict):
                raise ReasonerResponseError("response is not a JSON object")
            return data
        cooldown = cfg.cooldown_s
        if retry_after is not None:
            cooldown = max(cooldown, retry_after)
        self._blocked_until = self._clock() + cooldown
        raise ReasonerUnavailable(
            f"reasoner at {cfg.base_url} unavailable after {cfg.max_attempts} attempts ({last})"
        )

    def _shed(self, retry_after: float | None, last: str) -> NoReturn:
        """A load-shedding answer: no retry now; skip calls for its (capped) Retry-After."""
        cfg = self.config
        cooldown = cfg.cooldown_s if retry_after is None else retry_after
        cooldown = min(cooldown, cfg.retry_after_cap_s)
        self._blocked_until = self._clock() + cooldown
        raise ReasonerUnavailable(
            f"reasoner at {cfg.base_url} shed the request ({last}); backing off {cooldown:.1f} s"
        )


class InProcessReasonerClient:
    """The reasoner in the agent's own process (no HTTP); same bodies, same decisions."""

    def __init__(self, settings: Any = None, reasoner: Any = None) -> None:
        if reasoner is None:
            try:
                from room_reasoner.inprocess import InProcessReasoner
            except ImportError as exc:  # optional extra `inprocess`
                raise ReasonerError(
                    "the in-process reasoner needs the room_reasoner package "
                    "(pip install 'hro-nav-agent[inprocess]')"
                ) from exc
            reasoner = InProcessReasoner(settings) if settings is not None else InProcessReasoner()
        self._reasoner = reasoner

    def affinity(self, body: dict[str, Any]) -> dict[str, Any]:
        return self._call(self._reasoner.affinity, body)

    def room_distribution(self, body: dict[str, Any]) -> dict[str, Any]:
        return self._call(self._reasoner.room_distribution, body)

    def room_adjacency(self, body: dict[str, Any]) -> dict[str, Any]:
        return self._call(self._reasoner.room_adjacency, body)

    @staticmethod
    def _call(method: Any, body: dict[str, Any]) -> dict[str, Any]:
        try:
            out = method(body)
        except ReasonerError:
            raise
        except Exception as exc:  # the in-process reasoner's own errors
            status = getattr(exc, "status_code", 400)
            if status in RETRY_STATUS:  # overloaded, deadline passed, not ready: transient
                raise ReasonerUnavailable(f"in-process reasoner answered {status}: {exc}") from exc
            raise ReasonerRequestError(status, str(exc)) from exc
        if not isinstance(out, dict):
            raise ReasonerResponseError("in-process reasoner returned a non-dict")
        return out

    def info(self) -> dict[str, Any]:
        out = self._reasoner.info()
        if not isinstance(out, dict):
            raise ReasonerResponseError("in-process reasoner returned a non-dict info")
        return out


def distribution_labels(response: dict[str, Any]) -> Any:
    """What each distribution is over: the /affinity response's `labels` (its OpenAPI
    name), or `rooms` as in the architecture notes."""
    return response.get("labels", response.get("rooms"))


def check_affinity_response(body: dict[str, Any], response: dict[str, Any]) -> None:
    n = len(body["frontiers"])
    aff = response.get("affinities")
    if not isinstance(aff, list) or len(aff) != n:
        raise ReasonerResponseError(f"expected {n} affinities, got {aff!r}")
    if not all(isinstance(a, int | float) and math.isfinite(a) and a >= 0 for a in aff):
        raise ReasonerResponseError(f"affinities must be finite numbers >= 0, got {aff!r}")
    if body.get("method", "room") == "room":
        dists = response.get("distributions")
        rooms = distribution_labels(response)
        if not isinstance(rooms, list) or not isinstance(dists, list) or len(dists) != n:
            raise ReasonerResponseError(
                "room method response needs labels (rooms) and one distribution per frontier"
            )
        if any(not isinstance(d, list) or len(d) != len(rooms) for d in dists):
            raise ReasonerResponseError("each distribution must have one value per room")
        if not isinstance(response.get("target_rooms"), list):
            raise ReasonerResponseError("room method response needs target_rooms")


# Largest |sum - 1| of a distribution the adjacency check accepts (float rounding of JSON).
SUM_TOLERANCE = 1e-6


def check_adjacency_response(body: dict[str, Any], response: dict[str, Any]) -> None:
    """ReasonerResponseError unless `response` answers the /room-adjacency `body`: a `rooms`
    list of strings (the body's `rooms`, when it sent some, in the service's normalised
    spelling: the same count), one distribution per `from_rooms` entry, each one value per room,
    finite, >= 0, summing to 1."""
    rooms = response.get("rooms")
    if not isinstance(rooms, list) or not rooms or not all(isinstance(r, str) for r in rooms):
        raise ReasonerResponseError(f"adjacency response needs a list of rooms, got {rooms!r}")
    asked = body.get("rooms")
    if asked and len(asked) != len(rooms):
        raise ReasonerResponseError(f"asked for {len(asked)} rooms, got {len(rooms)}: {rooms!r}")
    n = len(body["from_rooms"])
    dists = response.get("distributions")
    if not isinstance(dists, list) or len(dists) != n:
        raise ReasonerResponseError(f"expected {n} distributions (one per from room)")
    for i, dist in enumerate(dists):
        if not isinstance(dist, list) or len(dist) != len(rooms):
            raise ReasonerResponseError(f"distribution {i} must have one value per room")
        if not all(isinstance(p, int | float) and math.isfinite(p) and p >= 0 for p in dist):
            raise ReasonerResponseError(f"distribution {i} must be finite numbers >= 0: {dist}")
        if abs(sum(dist) - 1.0) > SUM_TOLERANCE:
            raise ReasonerResponseError(f"distribution {i} sums to {sum(dist)}, not 1")
