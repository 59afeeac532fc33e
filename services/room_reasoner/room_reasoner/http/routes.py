"""The endpoints: /v1/room-distribution, /v1/affinity, /v1/room-adjacency, /v1/info (each also
at its unversioned alias), /healthz, /readyz, /metrics.

The scoring endpoints receive the request FastAPI validated (the one validation) and hand it,
typed, to the app's ReasonerService. (The endpoint functions have no docstrings: FastAPI would
put them into the OpenAPI spec.)"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Annotated, Any, TypeVar

from fastapi import Body, Depends, FastAPI, Header, Request
from fastapi.responses import Response
from prometheus_client import CONTENT_TYPE_LATEST

from room_reasoner.domain.schemas import (
    DEADLINE_HEADER,
    MAX_REQUEST_DEADLINE_MS,
    MIN_REQUEST_DEADLINE_MS,
    AffinityRequest,
    AffinityResponse,
    HealthResponse,
    InfoResponse,
    ReadyResponse,
    RoomAdjacencyRequest,
    RoomAdjacencyResponse,
    RoomDistributionRequest,
    RoomDistributionResponse,
)
from room_reasoner.errors import ReasonerError
from room_reasoner.http.openapi_docs import GET_ERRORS, PROBE_ERRORS, SCORING_ERRORS
from room_reasoner.runtime.service import ReasonerService

R = TypeVar("R")


async def current_service(request: Request) -> ReasonerService:
    """The app's ReasonerService (create_app puts it in app.state)."""
    service: ReasonerService = request.app.state.service
    return service


Service = Annotated[ReasonerService, Depends(current_service)]
# The optional client deadline header (validated by FastAPI: not an integer in range -> 422
# naming the header).
Deadline = Annotated[
    int | None,
    Header(
        alias=DEADLINE_HEADER,
        ge=MIN_REQUEST_DEADLINE_MS,
        le=MAX_REQUEST_DEADLINE_MS,
        description=(
            "Longest time (integer milliseconds) this request may wait in the scoring queue "
            "before its forward pass starts; the service uses the smaller of this and its "
            "own limit (HRO_MAX_QUEUE_WAIT_MS, /info limits.max_queue_wait_ms). A request "
            "not expected to start in time is refused at once with 429 (code overloaded) "
            "and a Retry-After of the expected wait; one still waiting at its deadline is "
            "answered 503 (code deadline_exceeded) without being scored. Cache hits are "
            "never refused."
        ),
    ),
]


def observed(svc: ReasonerService, endpoint: str, fn: Callable[[], R]) -> R:
    """Run `fn`, recording the endpoint's latency and status in the service's metrics."""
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


def room_distribution(
    svc: Service, body: Annotated[RoomDistributionRequest, Body()], deadline_ms: Deadline = None
) -> RoomDistributionResponse:
    return observed(svc, "room-distribution", lambda: svc.room_distribution(body, deadline_ms))


def affinity(
    svc: Service, body: Annotated[AffinityRequest, Body()], deadline_ms: Deadline = None
) -> AffinityResponse:
    return observed(svc, "affinity", lambda: svc.affinity(body, deadline_ms))


def room_adjacency(
    svc: Service, body: Annotated[RoomAdjacencyRequest, Body()], deadline_ms: Deadline = None
) -> RoomAdjacencyResponse:
    return observed(svc, "room-adjacency", lambda: svc.room_adjacency(body, deadline_ms))


def healthz() -> HealthResponse:
    return HealthResponse()


def readyz(svc: Service) -> ReadyResponse:
    svc.require_reasoner()
    return ReadyResponse()


def info(svc: Service) -> dict[str, Any]:
    return svc.info()


def metrics(svc: Service) -> Response:
    return Response(svc.metrics.render(), media_type=CONTENT_TYPE_LATEST)


# The versioned API (scoring and /info) and the unversioned operational endpoints: the
# probes and /metrics stay where orchestrators (docker-compose, Ray Serve, Kubernetes) and
# Prometheus look for them, outside the API version. Each versioned path is also served at
# its unversioned alias (the paths before versioning), left out of the spec.
API_PREFIX = "/v1"
POSTED = ("/room-distribution", "/affinity", "/room-adjacency")
VERSIONED = (*POSTED, "/info")
ALIASES = {path: API_PREFIX + path for path in VERSIONED}
# The POST paths (JSON bodies only: anything else is 415).
JSON_PATHS = frozenset(p for path in POSTED for p in (path, API_PREFIX + path))


def install_routes(app: FastAPI) -> None:
    """Add the endpoints to the app (directly, so `app.routes` lists each of them), each
    versioned one twice: at /v1/... (in the spec) and at its alias (not in the spec)."""
    for alias in (False, True):
        for path, endpoint, kwargs in _api_routes():
            app.add_api_route(
                path if alias else API_PREFIX + path,
                endpoint,
                include_in_schema=not alias,
                **{**kwargs, "operation_id": kwargs["operation_id"] + ("_alias" if alias else "")},
            )
    for path, endpoint, kwargs in _operational_routes():
        app.add_api_route(path, endpoint, **kwargs)


def _api_routes() -> list[tuple[str, Callable[..., Any], dict[str, Any]]]:
    return [
        (
            "/room-distribution",
            room_distribution,
            {
                "methods": ["POST"],
                "operation_id": "room_distribution",
                "tags": ["scoring"],
                "response_model": RoomDistributionResponse,
                "responses": SCORING_ERRORS,
                "summary": "P(room | objects) for each frontier",
            },
        ),
        (
            "/affinity",
            affinity,
            {
                "methods": ["POST"],
                "operation_id": "affinity",
                "tags": ["scoring"],
                "response_model": AffinityResponse,
                "responses": SCORING_ERRORS,
                "summary": "Target affinity of each frontier (HRO room method or L3MVN object "
                "baseline)",
            },
        ),
        (
            "/room-adjacency",
            room_adjacency,
            {
                "methods": ["POST"],
                "operation_id": "room_adjacency",
                "tags": ["scoring"],
                "response_model": RoomAdjacencyResponse,
                "responses": SCORING_ERRORS,
                "summary": "P(room through a door or opening | from room, rooms seen)",
            },
        ),
        (
            "/info",
            info,
            {
                "methods": ["GET"],
                "operation_id": "info",
                "tags": ["service"],
                "response_model": InfoResponse,
                "responses": GET_ERRORS,
                "summary": "Backend, model, scoring mode, defaults and limits",
            },
        ),
    ]


def _operational_routes() -> list[tuple[str, Callable[..., Any], dict[str, Any]]]:
    probe = {"methods": ["GET"], "tags": ["operations"]}
    return [
        (
            "/healthz",
            healthz,
            {
                **probe,
                "operation_id": "healthz",
                "response_model": HealthResponse,
                "responses": PROBE_ERRORS,
                "summary": "Liveness (no API key, no rate limit)",
            },
        ),
        (
            "/readyz",
            readyz,
            {
                **probe,
                "operation_id": "readyz",
                "response_model": ReadyResponse,
                "responses": {503: SCORING_ERRORS[503], **PROBE_ERRORS},
                "summary": "Readiness: 503 with Retry-After until the model is warmed (no API "
                "key, no rate limit)",
            },
        ),
        (
            "/metrics",
            metrics,
            {
                **probe,
                "operation_id": "metrics",
                "summary": "Prometheus metrics",
                "response_class": Response,
                "responses": {
                    200: {
                        "description": "Prometheus text exposition format",
                        "content": {"text/plain": {"schema": {"type": "string"}}},
                    },
                    **GET_ERRORS,
                },
            },
        ),
    ]
