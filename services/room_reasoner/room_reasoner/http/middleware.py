"""The app's ASGI middleware: the body size limit here, the API key and the rate limit in
`http.security`; `install_middleware` adds those the settings ask for."""

from __future__ import annotations

import json

from fastapi import FastAPI
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from room_reasoner.config import Settings
from room_reasoner.domain.schemas import MAX_BODY_BYTES
from room_reasoner.errors import envelope
from room_reasoner.http.security import ApiKeyAuth, RateLimit


class BodySizeLimit:
    """Pure ASGI middleware: 413 for bodies above `limit` bytes, declared or streamed.

    The body is read (at most `limit` + one chunk) before the app runs, then replayed, so a
    chunked upload without Content-Length is refused here too."""

    def __init__(self, app: ASGIApp, limit: int) -> None:
        self.app = app
        self.limit = limit

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = dict(scope.get("headers") or [])
        declared = headers.get(b"content-length")
        if declared is not None and declared.isdigit() and int(declared) > self.limit:
            await self._reject(send)
            return
        chunks: list[bytes] = []
        size = 0
        while True:
            message = await receive()
            if message["type"] != "http.request":  # client went away
                return
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > self.limit:
                await self._reject(send)
                return
            chunks.append(chunk)
            if not message.get("more_body", False):
                break
        body = b"".join(chunks)
        replayed = False

        async def replay() -> Message:
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)

    async def _reject(self, send: Send) -> None:
        body = json.dumps(
            envelope(
                413,
                "body_too_large",
                f"request body exceeds {self.limit} bytes; send fewer frontiers or objects",
            )
        ).encode()
        await send(
            {
                "type": "http.response.start",
                "status": 413,
                "headers": [(b"content-type", b"application/json")],
            }
        )
        await send({"type": "http.response.body", "body": body})


def install_middleware(app: FastAPI, settings: Settings) -> None:
    """Outermost last: the rate limit, then the API key, then the body size (read last)."""
    app.add_middleware(BodySizeLimit, limit=MAX_BODY_BYTES)
    if settings.api_key:
        app.add_middleware(ApiKeyAuth, api_key=settings.api_key)
    if settings.rate_limit_rps > 0:
        app.add_middleware(RateLimit, rate=settings.rate_limit_rps, burst=settings.rate_limit_burst)
