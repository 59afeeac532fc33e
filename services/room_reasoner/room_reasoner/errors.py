"""Typed errors and the one JSON error envelope used for every 4xx/5xx response.

Envelope: {"error": {"status": 422, "code": "validation_error", "message": "...",
"details": [...]}}, the same four fields for every status (`details` is a list of
{"field", "message", "type"}, empty where there is nothing per field), serialised the same way
by the handlers and by the pure ASGI middleware (`envelope_bytes`); 429/503 responses also
carry a Retry-After header.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from typing import Any

# Statuses whose responses always carry Retry-After (seconds).
RETRY_STATUSES = (429, 503)
DEFAULT_RETRY_AFTER_S = 1


class ReasonerError(Exception):
    """An error with an HTTP status and a message a person can act on."""

    status: int = 500
    code: str = "internal_error"

    def __init__(
        self,
        message: str,
        *,
        status: int | None = None,
        code: str | None = None,
        retry_after_s: int | None = None,
        details: list[Any] | None = None,
    ) -> None:
        super().__init__(message)
        self.message = message
        if status is not None:
            self.status = status
        if code is not None:
            self.code = code
        self.retry_after_s = retry_after_s
        self.details = details or []

    @property
    def status_code(self) -> int:
        """Alias of `status` (the HTTP status this error maps to)."""
        return self.status

    def envelope(self) -> dict[str, Any]:
        return {
            "error": {
                "status": self.status,
                "code": self.code,
                "message": self.message,
                "details": self.details,
            }
        }

    def headers(self) -> dict[str, str]:
        """Retry-After on every 429/503 (DEFAULT_RETRY_AFTER_S when none was given)."""
        if self.retry_after_s is not None:
            return {"Retry-After": str(self.retry_after_s)}
        if self.status in RETRY_STATUSES:
            return {"Retry-After": str(DEFAULT_RETRY_AFTER_S)}
        return {}


class RequestValidationFailed(ReasonerError):
    status = 422
    code = "validation_error"


class QueueFull(ReasonerError):
    status = 429
    code = "queue_full"


class Overloaded(ReasonerError):
    """Refused at admission: the job is not expected to start within its queue-wait deadline
    (429 + Retry-After of the expected wait)."""

    status = 429
    code = "overloaded"


class DeadlineExceeded(ReasonerError):
    """The job was admitted but had not started by its deadline; it was not scored
    (503 + Retry-After)."""

    status = 503
    code = "deadline_exceeded"


class NotReady(ReasonerError):
    status = 503
    code = "not_ready"


class BackendUnavailable(ReasonerError):
    """The scoring engine cannot be reached or timed out (503 + Retry-After)."""

    status = 503
    code = "backend_unavailable"


class BackendConfigError(RuntimeError):
    """The configured backend cannot work (raised at start-up with a clear message)."""


def envelope(
    status: int, code: str, message: str, details: list[Any] | None = None
) -> dict[str, Any]:
    return ReasonerError(message, status=status, code=code, details=details).envelope()


def envelope_bytes(envelope_: Mapping[str, Any]) -> bytes:
    """The JSON bytes of an envelope, as Starlette's JSONResponse renders them (compact,
    UTF-8), so a pure ASGI middleware answers byte-for-byte like the exception handlers."""
    return json.dumps(
        envelope_, ensure_ascii=False, allow_nan=False, indent=None, separators=(",", ":")
    ).encode("utf-8")


def format_validation_errors(
    errors: Sequence[Mapping[str, Any]],
) -> tuple[str, list[dict[str, Any]]]:
    """A readable one-line message and compact details from pydantic error dicts."""
    details = []
    parts = []
    for err in errors:
        loc = [str(x) for x in err.get("loc", ()) if x != "body"]
        where = ".".join(loc) or "body"
        msg = err.get("msg", "invalid value")
        if err.get("type") == "extra_forbidden":
            msg = "unknown field (not allowed)"
        details.append({"field": where, "message": msg, "type": str(err.get("type", "invalid"))})
        parts.append(f"{where}: {msg}")
    shown = "; ".join(parts[:5]) + (f"; and {len(parts) - 5} more" if len(parts) > 5 else "")
    return f"invalid request: {shown}", details
