"""The FastAPI app: /room-distribution, /affinity, /healthz, /readyz, /metrics, /info."""

from __future__ import annotations

import json
import logging
import time
from collections.abc import AsyncIterator, Callable
from contextlib import asynccontextmanager
from typing import Any

from fastapi import Body, FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from prometheus_client import CONTENT_TYPE_LATEST
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from room_reasoner.backends.base import ScoringBackend
from room_reasoner.config import Settings
from room_reasoner.errors import ReasonerError, envelope, format_validation_errors
from room_reasoner.schemas import (
    API_VERSION,
    MAX_BODY_BYTES,
    AffinityRequest,
    AffinityResponse,
    ErrorResponse,
    InfoResponse,
    RoomDistributionRequest,
    RoomDistributionResponse,
)
from room_reasoner.security import OPEN_PATHS, ApiKeyAuth, RateLimit
from room_reasoner.service import ReasonerService

log = logging.getLogger(__name__)

_ERRORS: dict[int | str, dict[str, Any]] = {
    code: {"model": ErrorResponse, "description": desc}
    for code, desc in {
        401: "API key missing or invalid (only when the service runs with an API key)",
        413: "Request body too large",
        422: "Invalid request (message names the field)",
        429: "Scoring queue full or per-client rate limit hit; retry after Retry-After seconds",
        500: "Unexpected internal error (no details in the response; see the service log)",
        503: "Model loading or remote engine unavailable; retry after Retry-After seconds",
    }.items()
}
# Errors of the GET endpoints that are neither probes nor scoring.
_GET_ERRORS = {code: _ERRORS[code] for code in (401, 429, 500)}
# Probes are open (no key, no rate limit).
_PROBE_ERRORS = {code: _ERRORS[code] for code in (500,)}
# OpenAPI security schemes of the optional API key (either header works).
SECURITY_SCHEMES = {
    "ApiKeyHeader": {"type": "apiKey", "in": "header", "name": "X-API-Key"},
    "BearerAuth": {"type": "http", "scheme": "bearer"},
}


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


def _error_response(exc: ReasonerError) -> JSONResponse:
    return JSONResponse(exc.envelope(), status_code=exc.status, headers=exc.headers())


def create_app(
    settings: Settings | None = None,
    *,
    backend: ScoringBackend | None = None,
    load_in_background: bool = True,
    service: ReasonerService | None = None,
) -> FastAPI:
    """Build the app. `backend` injects a (test or pre-loaded) backend; `service` a prepared
    ReasonerService. The model loads at start-up, in a background thread by default, and
    /readyz answers 503 until it is loaded and warmed."""
    settings = settings or Settings.from_env()
    svc = service or ReasonerService(settings, backend)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        if not svc.ready:
            svc.start(background=load_in_background)
        yield
        svc.close()

    app = FastAPI(
        title="HRO room reasoner",
        version=API_VERSION,
        description=(
            "LM-scored room-type distributions of frontiers and target affinities for "
            "zero-shot object-goal navigation (HRO). All errors use one envelope: "
            '{"error": {"status", "code", "message", "details"}}.'
        ),
        lifespan=lifespan,
    )
    app.state.service = svc
    # Outermost last: rate limit, then the API key, then the body size (read last).
    app.add_middleware(BodySizeLimit, limit=MAX_BODY_BYTES)
    if settings.api_key:
        app.add_middleware(ApiKeyAuth, api_key=settings.api_key)
    if settings.rate_limit_rps > 0:
        app.add_middleware(RateLimit, rate=settings.rate_limit_rps, burst=settings.rate_limit_burst)

    @app.exception_handler(ReasonerError)
    async def _reasoner_error(_: Request, exc: ReasonerError) -> JSONResponse:
        return _error_response(exc)

    @app.exception_handler(RequestValidationError)
    async def _validation_error(_: Request, exc: RequestValidationError) -> JSONResponse:
        message, details = format_validation_errors(list(exc.errors()))
        return JSONResponse(envelope(422, "validation_error", message, details), status_code=422)

    @app.exception_handler(StarletteHTTPException)
    async def _http_error(_: Request, exc: StarletteHTTPException) -> JSONResponse:
        if exc.status_code == 400:  # FastAPI could not decode the body (e.g. not UTF-8)
            return JSONResponse(
                envelope(
                    422,
                    "validation_error",
                    "invalid request: body: could not be decoded as UTF-8 JSON",
                    [{"field": "body", "message": str(exc.detail), "type": "json_invalid"}],
                ),
                status_code=422,
            )
        code = {404: "not_found", 405: "method_not_allowed"}.get(exc.status_code, "http_error")
        return JSONResponse(
            envelope(exc.status_code, code, str(exc.detail)),
            status_code=exc.status_code,
            headers=getattr(exc, "headers", None),
        )

    @app.exception_handler(Exception)
    async def _unexpected(_: Request, exc: Exception) -> JSONResponse:
        log.exception("unexpected error")
        return JSONResponse(
            envelope(500, "internal_error", f"internal error ({type(exc).__name__}); see logs"),
            status_code=500,
        )

    def timed(endpoint: str, fn: Callable[[], dict[str, Any]]) -> dict[str, Any]:
        start = time.perf_counter()
        status = 200
        try:
            return fn()
        except ReasonerError as exc:
            status = exc.status
            raise
        finally:
            svc.metrics.request_latency.labels(endpoint).observe(time.perf_counter() - start)
            svc.metrics.requests.labels(endpoint, str(status)).inc()

    @app.post(
        "/room-distribution",
        response_model=RoomDistributionResponse,
        responses=_ERRORS,
        summary="P(room | objects) for each frontier",
    )
    def room_distribution(body: RoomDistributionRequest = Body(...)) -> dict[str, Any]:  # noqa: B008
        return timed(
            "room-distribution",
            lambda: svc.room_distribution(body.model_dump(exclude_none=True)),
        )

    @app.post(
        "/affinity",
        response_model=AffinityResponse,
        responses=_ERRORS,
        summary="Target affinity of each frontier (HRO room method or L3MVN object baseline)",
    )
    def affinity(body: AffinityRequest = Body(...)) -> dict[str, Any]:  # noqa: B008
        return timed("affinity", lambda: svc.affinity(body.model_dump(exclude_none=True)))

    @app.get("/healthz", summary="Liveness", responses=_PROBE_ERRORS)
    def healthz() -> dict[str, str]:
        return {"status": "alive"}

    @app.get(
        "/readyz",
        summary="Readiness: 503 with Retry-After until the model is warmed",
        responses={503: _ERRORS[503], **_PROBE_ERRORS},
    )
    def readyz() -> Any:
        svc.require_engine()
        return {"status": "ready"}

    @app.get(
        "/info",
        response_model=InfoResponse,
        responses=_GET_ERRORS,
        summary="Backend, model, scoring mode",
    )
    def info() -> dict[str, Any]:
        return svc.info()

    @app.get(
        "/metrics",
        summary="Prometheus metrics",
        response_class=Response,
        responses={
            200: {
                "description": "Prometheus text exposition format",
                "content": {"text/plain": {"schema": {"type": "string"}}},
            },
            **_GET_ERRORS,
        },
    )
    def metrics() -> Response:
        return Response(svc.metrics.render(), media_type=CONTENT_TYPE_LATEST)

    generate = app.openapi

    def openapi() -> dict[str, Any]:
        """The generated spec plus the optional API key's security schemes (an empty
        requirement `{}` keeps the key optional, as it is when none is configured)."""
        if app.openapi_schema is None:
            spec = generate()
            spec.setdefault("components", {})["securitySchemes"] = SECURITY_SCHEMES
            for path, ops in spec["paths"].items():
                if path in OPEN_PATHS:
                    continue
                for op in ops.values():
                    op["security"] = [{name: []} for name in SECURITY_SCHEMES] + [{}]
            app.openapi_schema = spec
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
    return app
