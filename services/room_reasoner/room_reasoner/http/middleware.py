"""The app's ASGI middleware: the body size limit here, the API key and the rate limit in
`http.security`; `install_middleware` adds those the settings ask for."""

from __future__ import annotations

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from room_reasoner.config import Settings
from room_reasoner.domain.schemas import DEADLINE_HEADER, MAX_BODY_BYTES
from room_reasoner.http.routes import JSON_PATHS
from room_reasoner.http.security import ApiKeyAuth, RateLimit, send_error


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
        await send_error(
            send,
            413,
            "body_too_large",
            f"request body exceeds {self.limit} bytes; send fewer frontiers or objects",
        )


class JsonOnly:
    """Pure ASGI middleware: 415 for a POST to one of `paths` whose Content-Type is not
    application/json (parameters such as charset allowed; a missing one is refused too)."""

    def __init__(self, app: ASGIApp, paths: frozenset[str]) -> None:
        self.app = app
        self.paths = paths

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if (
            scope["type"] != "http"
            or scope.get("method") != "POST"
            or scope.get("path") not in self.paths
        ):
            await self.app(scope, receive, send)
            return
        raw = dict(scope.get("headers") or []).get(b"content-type", b"")
        media = raw.decode("latin-1").split(";", 1)[0].strip().lower()
        if media != "application/json":
            shown = media or "none"
            await send_error(
                send,
                415,
                "unsupported_media_type",
                f"Content-Type {shown!r} not supported: send the body as application/json",
            )
            return
        await self.app(scope, receive, send)


def cors_origins(settings: Settings) -> list[str]:
    """The origins of HRO_CORS_ORIGINS (comma-separated; `*` for any), none by default."""
    return [o.strip() for o in (settings.cors_origins or "").split(",") if o.strip()]


def install_middleware(app: FastAPI, settings: Settings) -> None:
    """Outermost last: CORS (only with HRO_CORS_ORIGINS, so that a browser's pre-flight is
    answered before the key and the rate limit), the rate limit, the API key, the body size
    and the JSON content type (read last)."""
    app.add_middleware(JsonOnly, paths=JSON_PATHS)
    app.add_middleware(BodySizeLimit, limit=MAX_BODY_BYTES)
    if settings.api_key:
        app.add_middleware(ApiKeyAuth, api_key=settings.api_key)
    if settings.rate_limit_rps > 0:
        app.add_middleware(RateLimit, rate=settings.rate_limit_rps, burst=settings.rate_limit_burst)
    origins = cors_origins(settings)
    if origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=origins,
            allow_methods=["GET", "POST"],
            allow_headers=["Content-Type", "Authorization", "X-API-Key", DEADLINE_HEADER],
            expose_headers=["Retry-After"],
        )
