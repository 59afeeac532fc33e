"""What the OpenAPI spec says beyond the routes: the error responses of each kind of
endpoint with their headers, the limits the middleware enforces (body size, rate limit), the
deadline header's exact type, one example per operation (http.openapi_examples) and the
optional API key's security schemes."""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI

from room_reasoner.config import DEFAULT_RATE_LIMIT_BURST, DEFAULT_RATE_LIMIT_RPS
from room_reasoner.domain.schemas import (
    DEADLINE_HEADER,
    MAX_BODY_BYTES,
    MAX_REQUEST_DEADLINE_MS,
    MIN_REQUEST_DEADLINE_MS,
    ErrorResponse,
)
from room_reasoner.http.openapi_examples import add_examples
from room_reasoner.http.security import OPEN_PATHS

RETRY_AFTER = {
    "Retry-After": {
        "description": "Seconds to wait before retrying.",
        "required": True,
        "schema": {"type": "integer", "minimum": 0},
    }
}
WWW_AUTHENTICATE = {
    "WWW-Authenticate": {
        "description": 'The scheme to use: Bearer realm="hro-reasoner".',
        "required": True,
        "schema": {"type": "string"},
    }
}
RATE_LIMIT = (
    f"the per-client rate limit (rate_limited; default {DEFAULT_RATE_LIMIT_RPS:g} requests/s "
    f"per client address with bursts of {DEFAULT_RATE_LIMIT_BURST}, set by HRO_RATE_LIMIT_RPS "
    "and HRO_RATE_LIMIT_BURST, 0 = off; the probes are exempt)"
)


def _error(description: str, headers: dict[str, Any] | None = None) -> dict[str, Any]:
    out: dict[str, Any] = {"model": ErrorResponse, "description": description}
    if headers:
        out["headers"] = headers
    return out


UNAUTHORIZED = _error(
    "API key missing or invalid (only when the service runs with an API key: HRO_API_KEY)",
    WWW_AUTHENTICATE,
)
INTERNAL = _error("Unexpected internal error (no details in the response; see the service log)")
SCORING_ERRORS: dict[int | str, dict[str, Any]] = {
    401: UNAUTHORIZED,
    413: _error(f"Request body larger than {MAX_BODY_BYTES} bytes (code body_too_large)"),
    415: _error("Content-Type is not application/json (code unsupported_media_type)"),
    422: _error("Invalid request (code validation_error; message and details name the field)"),
    429: _error(
        "Overloaded: the request is not expected to start within its queue-wait deadline "
        "(code overloaded), the scoring queue is full (queue_full), or " + RATE_LIMIT + "; "
        "retry after Retry-After seconds",
        RETRY_AFTER,
    ),
    500: INTERNAL,
    503: _error(
        "Model loading (not_ready), remote engine unavailable (backend_unavailable), or the "
        "request waited past its queue-wait deadline and was not scored "
        "(deadline_exceeded); retry after Retry-After seconds",
        RETRY_AFTER,
    ),
}
# Errors of the GET endpoints that are neither probes nor scoring.
GET_ERRORS: dict[int | str, dict[str, Any]] = {
    401: UNAUTHORIZED,
    429: _error(f"Hit {RATE_LIMIT}; retry after Retry-After seconds", RETRY_AFTER),
    500: INTERNAL,
}
# Probes are open (no key, no rate limit).
PROBE_ERRORS: dict[int | str, dict[str, Any]] = {500: INTERNAL}
# OpenAPI security schemes of the optional API key (either header works).
SECURITY_SCHEMES = {
    "ApiKeyHeader": {"type": "apiKey", "in": "header", "name": "X-API-Key"},
    "BearerAuth": {"type": "http", "scheme": "bearer"},
}
# The deadline header: a plain integer (FastAPI would write `integer | null` for the optional
# parameter, which generated clients then send as a non-string header value).
DEADLINE_SCHEMA = {
    "type": "integer",
    "minimum": MIN_REQUEST_DEADLINE_MS,
    "maximum": MAX_REQUEST_DEADLINE_MS,
}
TAGS = [
    {"name": "scoring", "description": "Room distributions and target affinities."},
    {"name": "service", "description": "What the running service scores with."},
    {"name": "operations", "description": "Probes and metrics (unversioned paths)."},
]


def finish_spec(spec: dict[str, Any]) -> dict[str, Any]:
    """Security, the deadline header's type, tags and examples on a generated spec. The
    optional key is the spec-wide requirement (either scheme, or `{}`: none, as when no key is
    configured); the open probes override it with `[]`. (An operation-level requirement would
    make generators type the operation as needing an authenticated client.)"""
    spec.setdefault("components", {})["securitySchemes"] = SECURITY_SCHEMES
    spec["security"] = [{name: []} for name in SECURITY_SCHEMES] + [{}]
    spec["tags"] = TAGS
    for path, ops in spec["paths"].items():
        for op in ops.values():
            if path in OPEN_PATHS:
                op["security"] = []
            for param in op.get("parameters", []):
                if param["name"] == DEADLINE_HEADER:
                    param["schema"] = dict(DEADLINE_SCHEMA)
    add_examples(spec)
    return spec


def install_openapi(app: FastAPI) -> None:
    """Serve the generated spec finished by `finish_spec`."""
    generate = app.openapi

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            app.openapi_schema = finish_spec(generate())
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
