"""The FastAPI app: the routes (http.routes) over one ReasonerService, the middleware
(http.middleware), the error envelope (http.error_handlers) and the spec (http.openapi_docs)."""

from __future__ import annotations

from collections.abc import AsyncIterator, Callable
from contextlib import AbstractAsyncContextManager, asynccontextmanager

from fastapi import FastAPI

from room_reasoner.config import DEFAULT_RATE_LIMIT_BURST, DEFAULT_RATE_LIMIT_RPS, Settings
from room_reasoner.domain.schemas import API_VERSION, MAX_BODY_BYTES
from room_reasoner.http.error_handlers import install_error_handlers
from room_reasoner.http.middleware import install_middleware
from room_reasoner.http.openapi_docs import install_openapi
from room_reasoner.http.routes import install_routes
from room_reasoner.runtime.backends.base import ScoringBackend
from room_reasoner.runtime.service import ReasonerService

TITLE = "HRO room reasoner"
DESCRIPTION = (
    "LM-scored room-type distributions of frontiers, target affinities and room adjacency "
    "(the room through a door) for zero-shot object-goal navigation (HRO).\n\n"
    "Paths: the API is versioned under /v1; the unversioned paths /room-distribution, "
    "/affinity, /room-adjacency and /info are kept as aliases of their /v1 paths "
    "(same behaviour, not listed here). The probes (/healthz, /readyz) and /metrics "
    "are operational endpoints outside the API version.\n\n"
    "Errors: every 4xx/5xx uses one envelope, "
    '{"error": {"status", "code", "message", "details"}}; 429 and 503 carry Retry-After. '
    f"Request bodies are application/json (else 415) of at most {MAX_BODY_BYTES} bytes "
    "(else 413).\n\n"
    "Optional: an API key (HRO_API_KEY; X-API-Key or Authorization: Bearer) on every path "
    f"but the probes, a per-client rate limit (default {DEFAULT_RATE_LIMIT_RPS:g} requests/s, "
    f"bursts of {DEFAULT_RATE_LIMIT_BURST}), CORS "
    "(HRO_CORS_ORIGINS, off by default)."
)


def service_lifespan(
    svc: ReasonerService, *, load_in_background: bool
) -> Callable[[FastAPI], AbstractAsyncContextManager[None]]:
    """Start the service (load the model) when the app starts, close it when it stops."""

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        if not svc.ready:
            svc.start(background=load_in_background)
        yield
        svc.close()

    return lifespan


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
    app = FastAPI(
        title=TITLE,
        version=API_VERSION,
        description=DESCRIPTION,
        lifespan=service_lifespan(svc, load_in_background=load_in_background),
    )
    app.state.service = svc
    install_middleware(app, settings)
    install_error_handlers(app)
    install_routes(app)
    install_openapi(app)
    return app
