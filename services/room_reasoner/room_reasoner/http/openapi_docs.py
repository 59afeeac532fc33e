"""What the OpenAPI spec says beyond the routes: the error responses of each kind of
endpoint and the optional API key's security schemes."""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI

from room_reasoner.domain.schemas import ErrorResponse
from room_reasoner.http.security import OPEN_PATHS

ERRORS: dict[int | str, dict[str, Any]] = {
    code: {"model": ErrorResponse, "description": desc}
    for code, desc in {
        401: "API key missing or invalid (only when the service runs with an API key)",
        413: "Request body too large",
        422: "Invalid request (message names the field)",
        429: (
            "Overloaded: the request is not expected to start within its queue-wait deadline "
            "(code overloaded), the scoring queue is full (queue_full) or the per-client rate "
            "limit was hit (rate_limited); retry after Retry-After seconds"
        ),
        500: "Unexpected internal error (no details in the response; see the service log)",
        503: (
            "Model loading (not_ready), remote engine unavailable (backend_unavailable), or the "
            "request waited past its queue-wait deadline and was not scored "
            "(deadline_exceeded); retry after Retry-After seconds"
        ),
    }.items()
}
# Errors of the GET endpoints that are neither probes nor scoring.
GET_ERRORS: dict[int | str, dict[str, Any]] = {
    401: ERRORS[401],
    429: {
        "model": ErrorResponse,
        "description": "Per-client rate limit hit (rate_limited); retry after Retry-After seconds",
    },
    500: ERRORS[500],
}
# Probes are open (no key, no rate limit).
PROBE_ERRORS: dict[int | str, dict[str, Any]] = {code: ERRORS[code] for code in (500,)}
# OpenAPI security schemes of the optional API key (either header works).
SECURITY_SCHEMES = {
    "ApiKeyHeader": {"type": "apiKey", "in": "header", "name": "X-API-Key"},
    "BearerAuth": {"type": "http", "scheme": "bearer"},
}


def install_openapi(app: FastAPI) -> None:
    """Serve the generated spec plus the optional API key's security schemes (an empty
    requirement `{}` keeps the key optional, as it is when none is configured)."""
    generate = app.openapi

    def openapi() -> dict[str, Any]:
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
