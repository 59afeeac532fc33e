"""Security middleware for a service exposed on a lab network: an optional API key and a
per-client rate limit, both pure ASGI (they run before the body is read) and both answering
with the service's error envelope.

- `ApiKeyAuth`: when a key is configured (`HRO_API_KEY` / `--api-key`), every path except the
  health probes needs `X-API-Key: KEY` or `Authorization: Bearer KEY`; otherwise 401.
- `RateLimit`: a token bucket per client IP (`rate_limit_rps` tokens a second, at most
  `rate_limit_burst` saved up); an empty bucket gives 429 with Retry-After. The client is the
  TCP peer address: behind a reverse proxy all clients share the proxy's bucket (forwarded
  headers are not trusted, a client could forge them).
"""

from __future__ import annotations

import hmac
import math
import threading
import time
from collections import OrderedDict
from collections.abc import Callable

from starlette.types import ASGIApp, Receive, Scope, Send

from room_reasoner.errors import envelope, envelope_bytes

# Paths served without an API key and without rate limiting: liveness/readiness probes
# (docker-compose and Ray Serve call them without credentials).
OPEN_PATHS = frozenset({"/healthz", "/readyz"})
# Header names accepted for the key (lower case, as ASGI gives them).
API_KEY_HEADER = b"x-api-key"
AUTHORIZATION_HEADER = b"authorization"
# Most client addresses whose buckets are remembered; the least recently seen are forgotten
# (a forgotten client starts again with a full bucket), so memory stays bounded.
MAX_TRACKED_CLIENTS = 10_000


async def send_error(
    send: Send,
    status: int,
    code: str,
    message: str,
    headers: dict[str, str] | None = None,
) -> None:
    """Answer with the JSON error envelope from a pure ASGI middleware."""
    body = envelope_bytes(envelope(status, code, message))
    raw = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]
    raw += [(k.lower().encode(), v.encode()) for k, v in (headers or {}).items()]
    await send({"type": "http.response.start", "status": status, "headers": raw})
    await send({"type": "http.response.body", "body": body})


def presented_key(scope: Scope) -> str | None:
    """The key a request carries in X-API-Key or Authorization: Bearer, if any."""
    headers: list[tuple[bytes, bytes]] = scope.get("headers") or []
    for name, value in headers:
        if name == API_KEY_HEADER:
            return value.decode("latin-1").strip()
        if name == AUTHORIZATION_HEADER:
            scheme, _, token = value.decode("latin-1").partition(" ")
            if scheme.lower() == "bearer" and token.strip():
                return token.strip()
    return None


class ApiKeyAuth:
    """401 unless the request carries the configured key (compared in constant time)."""

    def __init__(self, app: ASGIApp, api_key: str) -> None:
        if not api_key:
            raise ValueError("ApiKeyAuth needs a non-empty key")
        self.app = app
        self._key = api_key.encode()

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope.get("path") in OPEN_PATHS:
            await self.app(scope, receive, send)
            return
        key = presented_key(scope)
        if key is None or not hmac.compare_digest(key.encode(), self._key):
            why = "missing" if key is None else "invalid"
            await send_error(
                send,
                401,
                "unauthorized",
                f"API key {why}: send it as 'X-API-Key: KEY' or 'Authorization: Bearer KEY'",
                {"WWW-Authenticate": 'Bearer realm="hro-reasoner"'},
            )
            return
        await self.app(scope, receive, send)


class TokenBuckets:
    """Token buckets keyed by client, refilled at `rate` tokens/s up to `burst` tokens."""

    def __init__(
        self,
        rate: float,
        burst: float,
        *,
        max_clients: int = MAX_TRACKED_CLIENTS,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if rate <= 0 or burst < 1:
            raise ValueError(f"rate must be > 0 and burst >= 1, got {rate}, {burst}")
        self.rate = rate
        self.burst = burst
        self.max_clients = max_clients
        self._clock = clock
        self._buckets: OrderedDict[str, tuple[float, float]] = OrderedDict()  # tokens, time
        self._lock = threading.Lock()

    def __len__(self) -> int:
        return len(self._buckets)

    def take(self, client: str) -> float:
        """Take one token; returns 0 when allowed, else the seconds until a token is back."""
        now = self._clock()
        with self._lock:
            tokens, last = self._buckets.pop(client, (self.burst, now))
            tokens = min(self.burst, tokens + (now - last) * self.rate)
            wait = 0.0
            if tokens >= 1.0:
                tokens -= 1.0
            else:
                wait = (1.0 - tokens) / self.rate
            self._buckets[client] = (tokens, now)
            while len(self._buckets) > self.max_clients:
                self._buckets.popitem(last=False)
        return wait


class RateLimit:
    """429 + Retry-After when a client's bucket is empty (health probes are exempt)."""

    def __init__(self, app: ASGIApp, rate: float, burst: float) -> None:
        self.app = app
        self.buckets = TokenBuckets(rate, burst)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope.get("path") in OPEN_PATHS:
            await self.app(scope, receive, send)
            return
        client = scope.get("client")
        wait = self.buckets.take(client[0] if client else "unknown")
        if wait > 0:
            retry = max(1, math.ceil(wait))
            await send_error(
                send,
                429,
                "rate_limited",
                f"too many requests from this client (limit {self.buckets.rate:g}/s, "
                f"burst {self.buckets.burst:g}); retry after {retry} s",
                {"Retry-After": str(retry)},
            )
            return
        await self.app(scope, receive, send)
