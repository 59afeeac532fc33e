"""Every error the app answers, in the one envelope of `room_reasoner.errors`."""

from __future__ import annotations

import logging

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from room_reasoner.errors import ReasonerError, envelope, format_validation_errors

log = logging.getLogger(__name__)

# Error codes of the HTTP errors Starlette raises itself.
HTTP_ERROR_CODES = {404: "not_found", 405: "method_not_allowed"}


async def reasoner_error(_: Request, exc: ReasonerError) -> JSONResponse:
    return JSONResponse(exc.envelope(), status_code=exc.status, headers=exc.headers())


async def validation_error(_: Request, exc: RequestValidationError) -> JSONResponse:
    message, details = format_validation_errors(exc.errors())
    return JSONResponse(envelope(422, "validation_error", message, details), status_code=422)


async def http_error(_: Request, exc: StarletteHTTPException) -> JSONResponse:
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
    code = HTTP_ERROR_CODES.get(exc.status_code, "http_error")
    return JSONResponse(
        envelope(exc.status_code, code, str(exc.detail)),
        status_code=exc.status_code,
        headers=getattr(exc, "headers", None),
    )


async def unexpected_error(_: Request, exc: Exception) -> JSONResponse:
    log.exception("unexpected error")
    return JSONResponse(
        envelope(500, "internal_error", f"internal error ({type(exc).__name__}); see logs"),
        status_code=500,
    )


def install_error_handlers(app: FastAPI) -> None:
    # Starlette types a handler as taking any Exception; each of these takes only the class it
    # is registered for (the ignores are for that, nothing else).
    app.add_exception_handler(ReasonerError, reasoner_error)  # type: ignore[arg-type]
    app.add_exception_handler(RequestValidationError, validation_error)  # type: ignore[arg-type]
    app.add_exception_handler(StarletteHTTPException, http_error)  # type: ignore[arg-type]
    app.add_exception_handler(Exception, unexpected_error)
