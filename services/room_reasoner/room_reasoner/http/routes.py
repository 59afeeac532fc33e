"""The endpoints: /room-distribution, /affinity, /healthz, /readyz, /info, /metrics.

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
    InfoResponse,
    RoomDistributionRequest,
    RoomDistributionResponse,
)
from room_reasoner.errors import ReasonerError
from room_reasoner.http.openapi_docs import ERRORS, GET_ERRORS, PROBE_ERRORS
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


def healthz() -> dict[str, str]:
    return {"status": "alive"}


def readyz(svc: Service) -> Any:
    svc.require_reasoner()
    return {"status": "ready"}


def info(svc: Service) -> dict[str, Any]:
    return svc.info()


def metrics(svc: Service) -> Response:
    return Response(svc.metrics.render(), media_type=CONTENT_TYPE_LATEST)


def install_routes(app: FastAPI) -> None:
    """Add the endpoints to the app (directly, so `app.routes` lists each of them)."""
    app.add_api_route(
        "/room-distribution",
        room_distribution,
        methods=["POST"],
        response_model=RoomDistributionResponse,
        responses=ERRORS,
        summary="P(room | objects) for each frontier",
    )
    app.add_api_route(
        "/affinity",
        affinity,
        methods=["POST"],
        response_model=AffinityResponse,
        responses=ERRORS,
        summary="Target affinity of each frontier (HRO room method or L3MVN object baseline)",
    )
    app.add_api_route(
        "/healthz", healthz, methods=["GET"], summary="Liveness", responses=PROBE_ERRORS
    )
    app.add_api_route(
        "/readyz",
        readyz,
        methods=["GET"],
        summary="Readiness: 503 with Retry-After until the model is warmed",
        responses={503: ERRORS[503], **PROBE_ERRORS},
    )
    app.add_api_route(
        "/info",
        info,
        methods=["GET"],
        response_model=InfoResponse,
        responses=GET_ERRORS,
        summary="Backend, model, scoring mode",
    )
    app.add_api_route(
        "/metrics",
        metrics,
        methods=["GET"],
        summary="Prometheus metrics",
        response_class=Response,
        responses={
            200: {
                "description": "Prometheus text exposition format",
                "content": {"text/plain": {"schema": {"type": "string"}}},
            },
            **GET_ERRORS,
        },
    )
