"""In-process use of the reasoner (docs/ARCHITECTURE.md contract 3).

`InProcessReasoner(settings)` loads the model at construction and offers
`.room_distribution(body)`, `.affinity(body)` and `.room_adjacency(body)` taking and
returning exactly the JSON bodies of the HTTP endpoints, with the same validation (a
ReasonerError carrying `.status` and `.message`) and the same cache.
"""

from __future__ import annotations

from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError

from room_reasoner.config import Settings
from room_reasoner.domain.schemas import (
    AffinityRequest,
    RoomAdjacencyRequest,
    RoomDistributionRequest,
)
from room_reasoner.errors import ReasonerError, RequestValidationFailed, format_validation_errors
from room_reasoner.runtime.backends.base import ScoringBackend
from room_reasoner.runtime.service import ReasonerService

__all__ = ["InProcessReasoner", "ReasonerError", "parse_body"]

M = TypeVar("M", bound=BaseModel)


def parse_body(model: type[M], body: Any) -> M:
    """Validate a JSON body once (the HTTP app's FastAPI does the same with the same model);
    errors become RequestValidationFailed (status 422) naming the field."""
    if not isinstance(body, dict):
        raise RequestValidationFailed("invalid request: the body must be a JSON object")
    try:
        return model.model_validate(body)
    except ValidationError as exc:
        message, details = format_validation_errors(exc.errors(include_url=False))
        raise RequestValidationFailed(message, details=details) from None


class InProcessReasoner:
    def __init__(
        self, settings: Settings | None = None, *, backend: ScoringBackend | None = None
    ) -> None:
        self.service = ReasonerService(settings or Settings.from_env(), backend)
        self.service.start(background=False)

    def room_distribution(self, body: dict[str, Any]) -> dict[str, Any]:
        req = parse_body(RoomDistributionRequest, body)
        return self.service.room_distribution(req).model_dump(mode="json")

    def affinity(self, body: dict[str, Any]) -> dict[str, Any]:
        req = parse_body(AffinityRequest, body)
        return self.service.affinity(req).model_dump(mode="json")

    def room_adjacency(self, body: dict[str, Any]) -> dict[str, Any]:
        """POST /v1/room-adjacency in-process: P(room through a door | from room)."""
        req = parse_body(RoomAdjacencyRequest, body)
        return self.service.room_adjacency(req).model_dump(mode="json")

    def info(self) -> dict[str, Any]:
        return self.service.info()

    def close(self) -> None:
        self.service.close()

    def __enter__(self) -> InProcessReasoner:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
