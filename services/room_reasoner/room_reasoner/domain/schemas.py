"""Request/response models of the HTTP API (and of InProcessReasoner), with their limits."""

from __future__ import annotations

import unicodedata
from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    StringConstraints,
    model_validator,
)

from room_reasoner.domain.labels import MAX_PROMPT_OBJECTS, normalize_label

API_VERSION = "1.0"
# Most frontiers in one request (the agent sends ~4).
MAX_FRONTIERS = 64
# Most object labels per frontier (before de-duplication).
MAX_OBJECTS_PER_FRONTIER = 64
# Label length in characters (objects, rooms, targets, goals).
MIN_LABEL_CHARS = 1
MAX_LABEL_CHARS = 64
# Most candidate rooms / goal categories in an override list.
MAX_ROOMS = 16
MAX_GOALS = 16
# Largest accepted request body (bytes); larger bodies get 413.
MAX_BODY_BYTES = 512 * 1024
# Optional request header: the longest (milliseconds) this request may wait in the scoring
# queue before its forward pass starts; the service uses min(header, HRO_MAX_QUEUE_WAIT_MS).
DEADLINE_HEADER = "X-Request-Deadline-Ms"
# Accepted range of the header (integer milliseconds); outside it, or not an integer: 422.
# The least is 100 ms: below that no request can be scored anyway (a cold 4-frontier request
# is 300-600 ms of forward pass on the 2-core CPU), and the worker thread's hand-off alone can
# take milliseconds on a loaded machine, which would turn a request into a spurious 503.
MIN_REQUEST_DEADLINE_MS = 100
MAX_REQUEST_DEADLINE_MS = 600_000


def _check_label(value: str) -> str:
    if any(unicodedata.category(ch).startswith("C") for ch in value):
        raise ValueError("label contains control characters")
    if not normalize_label(value):
        raise ValueError("label is empty after normalisation (only spaces/underscores)")
    return value


Label = Annotated[
    str,
    StringConstraints(strict=True, min_length=MIN_LABEL_CHARS, max_length=MAX_LABEL_CHARS),
    AfterValidator(_check_label),
]


def _unique_labels(values: list[str] | None) -> list[str] | None:
    if values is None:
        return None
    normalized = [normalize_label(v) for v in values]
    if len(set(normalized)) != len(normalized):
        raise ValueError("labels must be distinct after normalisation")
    return values


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)


class Frontier(_Strict):
    objects: list[Label] = Field(
        max_length=MAX_OBJECTS_PER_FRONTIER,
        description=(
            "Object categories observed near the frontier, ranked by the client, most important "
            "first (the agent sends the most-mapped first); duplicates ok. After normalisation "
            f"and de-duplication the first {MAX_PROMPT_OBJECTS} distinct labels in this order are "
            "used and the rest are returned in `dropped`; the prompt lists the used labels "
            "sorted alphabetically, so their order among the used ones does not change scores."
        ),
    )


Frontiers = Annotated[list[Frontier], Field(min_length=1, max_length=MAX_FRONTIERS)]
RoomList = Annotated[
    list[Label] | None,
    Field(min_length=2, max_length=MAX_ROOMS, description="Override of the candidate rooms."),
    AfterValidator(_unique_labels),
]
GoalList = Annotated[
    list[Label] | None,
    Field(
        min_length=2,
        max_length=MAX_GOALS,
        description="Override of the goal categories of the object baseline.",
    ),
    AfterValidator(_unique_labels),
]


class RoomDistributionRequest(_Strict):
    frontiers: Frontiers
    rooms: RoomList = None


class AffinityRequest(_Strict):
    target: Label
    frontiers: Frontiers
    method: Literal["room", "object"] = "room"
    rooms: RoomList = None
    goals: GoalList = None

    @model_validator(mode="after")
    def _override_fits_method(self) -> AffinityRequest:
        if self.method == "room" and self.goals is not None:
            raise ValueError('"goals" applies to method "object" only; use "rooms"')
        if self.method == "object" and self.rooms is not None:
            raise ValueError('"rooms" applies to method "room" only; use "goals"')
        return self


OBJECTS_USED_DOC = (
    f"Objects used per frontier: the first {MAX_PROMPT_OBJECTS} distinct labels of the request "
    "(normalised), sorted alphabetically, the order in which the prompt lists them."
)
OBJECTS_DROPPED_DOC = (
    f"Objects left out by the prompt cap of {MAX_PROMPT_OBJECTS}: the distinct labels after the "
    f"first {MAX_PROMPT_OBJECTS} of the request (normalised), in request order."
)


class _Served(BaseModel):
    model: str
    backend: str
    scoring: str
    api_version: str = API_VERSION


class RoomDistributionResponse(_Served):
    rooms: list[str]
    distributions: list[list[float]]
    evidence: list[bool] = Field(description="False where a frontier had no objects (uniform).")
    objects: list[list[str]] = Field(description=OBJECTS_USED_DOC)
    dropped: list[list[str]] = Field(description=OBJECTS_DROPPED_DOC)


class AffinityResponse(_Served):
    target: str
    method: Literal["room", "object"]
    target_rooms: list[str]
    target_rooms_source: Literal["knowledge_base", "language_model"] | None
    labels: list[str] = Field(description="What each distribution is over (rooms or goals).")
    affinities: list[float]
    normalized: list[float]
    distributions: list[list[float]]
    evidence: list[bool]
    objects: list[list[str]] = Field(description=OBJECTS_USED_DOC)
    dropped: list[list[str]] = Field(description=OBJECTS_DROPPED_DOC)


class ErrorBody(BaseModel):
    status: int
    code: str
    message: str
    details: list[Any] = Field(default_factory=list)


class ErrorResponse(BaseModel):
    error: ErrorBody


class InfoResponse(BaseModel):
    api_version: str
    backend: str
    model: str
    revision: str | None
    dtype: str | None
    device: str | None
    scoring: str
    scoring_modes: list[str]
    prompt_template: str
    object_template: str
    rooms: list[str]
    goals: list[str]
    # False: the knowledge base is off (setting knowledge_base), M(target) comes from the LM.
    knowledge_base: bool = True
    ready: bool
    load_error: str | None = None
    limits: dict[str, int]
