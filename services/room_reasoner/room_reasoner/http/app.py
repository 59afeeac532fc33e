"""The FastAPI app: the routes (http.routes) over one ReasonerService, the middleware
(http.middleware), the error envelope (http.error_handlers) and the spec (http.openapi_docs)."""

from __future__ import annotations

from collections.abc import AsyncIterator, Callable
from contextlib import AbstractAsyncContextManager, asynccontextmanager

from fastapi import FastAPI

from room_reasoner.config import Settings
from room_reasoner.domain.schemas import API_VERSION
from room_reasoner.http.error_handlers import install_error_handlers
from room_reasoner.http.middleware import install_middleware
from room_reasoner.http.openapi_docs import install_openapi
from room_reasoner.http.routes import install_routes
from room_reasoner.runtime.backends.base import ScoringBackend
from room_reasoner.runtime.service import ReasonerService

TITLE = "HRO room reasoner"
DESCRIPTION = (
    "LM-scored room-type distributions of frontiers and target affinities for "
    "zero-shot object-goal navigation (HRO). All errors use one envelope: "
    '{"error": {"status", "code", "message", "details"}}.'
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
