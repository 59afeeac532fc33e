"""Request/response models of the HTTP API (and of InProcessReasoner), with their limits."""

from __future__ import annotations

import re
from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    StringConstraints,
    WithJsonSchema,
    model_validator,
)
from pydantic.json_schema import JsonDict

from room_reasoner.config import DEFAULT_ROOMS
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
# Most from-rooms and seen rooms in one /room-adjacency request (the agent asks about each
# region of its map: a few to a few dozen).
MAX_FROM_ROOMS = 64
MAX_SEEN_ROOMS = 64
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


# Characters a label may not contain: C0/C1 controls (Unicode category Cc), the Basic
# Multilingual Plane's format characters (Cf: soft hyphen, zero-width and bidi marks, BOM, ...)
# and its private-use area (Co), as of Unicode 14 (Python 3.11). Written as code-point ranges
# so that one pattern means the same to the server (Python `re`), to JSON Schema validators
# (ECMA-262, Rust `regex`) and to client generators; test_api_contract checks it against
# `unicodedata`. Lone surrogates (not Unicode text; a JSON body can still escape one) are
# refused as well, outside the pattern: Rust's regex cannot name them.
REFUSED_LABEL_CHARS = (
    r"\x00-\x1f\x7f-\x9f\xad\u0600-\u0605\u061c\u06dd\u070f\u0890\u0891\u08e2\u180e"
    r"\u200b-\u200f\u202a-\u202e\u2060-\u2064\u2066-\u206f\ue000-\uf8ff\ufeff\ufff9-\ufffb"
)
# What normalize_label turns into nothing: `_` and white space (Python's `str.isspace`, less
# the controls refused above). A label needs at least one other character.
BLANK_LABEL_CHARS = r" _\xa0\u1680\u2000-\u200a\u2028\u2029\u202f\u205f\u3000"
LABEL_PATTERN = (
    f"^[^{REFUSED_LABEL_CHARS}]*[^{REFUSED_LABEL_CHARS}{BLANK_LABEL_CHARS}]"
    f"[^{REFUSED_LABEL_CHARS}]*$"
)
_REFUSED = re.compile(f"[{REFUSED_LABEL_CHARS}\\ud800-\\udfff]")
_LABEL = re.compile(LABEL_PATTERN)
LABEL_RULE = (
    f"{MIN_LABEL_CHARS}-{MAX_LABEL_CHARS} characters, at least one of them neither white space "
    "nor `_`; no control, format (zero-width, bidi) or private-use character (the pattern "
    "lists them) and no lone surrogate."
)
NORMALISATION_RULE = (
    "Labels are compared after normalisation: CamelCase split into words, `_` and runs of "
    "white space to one space, trimmed, lower case (`Living_Room`, `living  room` and "
    "`LivingRoom` are all `living room`)."
)


def _check_label(value: str) -> str:
    if _REFUSED.search(value):
        raise ValueError("label contains a control, format, surrogate or private-use character")
    if _LABEL.fullmatch(value) is None:
        raise ValueError("label is empty after normalisation (only white space and `_`)")
    return value


Label = Annotated[
    str,
    StringConstraints(strict=True, min_length=MIN_LABEL_CHARS, max_length=MAX_LABEL_CHARS),
    AfterValidator(_check_label),
    WithJsonSchema(
        {
            "type": "string",
            "minLength": MIN_LABEL_CHARS,
            "maxLength": MAX_LABEL_CHARS,
            "pattern": LABEL_PATTERN,
            "description": LABEL_RULE,
        }
    ),
]


def _unique_labels(values: list[str] | None) -> list[str] | None:
    """422 naming the entries that normalise to the same label."""
    if values is None:
        return None
    first: dict[str, int] = {}
    clashes = []
    for i, value in enumerate(values):
        norm = normalize_label(value)
        if norm in first:
            j = first[norm]
            clashes.append(f"[{j}] {values[j]!r} and [{i}] {value!r} are both {norm!r}")
        else:
            first[norm] = i
    if clashes:
        raise ValueError("labels must be distinct after normalisation: " + "; ".join(clashes))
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
DISTINCT_RULE = (
    "Entries must be distinct after normalisation (else 422 naming the colliding entries). "
    + NORMALISATION_RULE
)


def _unique_items(schema: dict[str, Any]) -> None:
    """`uniqueItems` on the array branch of `list | null` (exact duplicates; the description
    states the stronger rule after normalisation)."""
    for branch in schema.get("anyOf", []):
        if branch.get("type") == "array":
            branch["uniqueItems"] = True


RoomList = Annotated[
    list[Label] | None,
    Field(
        min_length=2,
        max_length=MAX_ROOMS,
        description="Override of the candidate rooms (null: the defaults, /v1/info rooms). "
        + DISTINCT_RULE,
        json_schema_extra=_unique_items,
    ),
    AfterValidator(_unique_labels),
]
GoalList = Annotated[
    list[Label] | None,
    Field(
        min_length=2,
        max_length=MAX_GOALS,
        description="Override of the goal categories of the object baseline (null: the "
        "defaults, /v1/info goals). " + DISTINCT_RULE,
        json_schema_extra=_unique_items,
    ),
    AfterValidator(_unique_labels),
]


# What the frontiers' object lists are: a room's whole contents or the part seen so far.
View = Literal["whole", "partial"]
VIEW_DOC = (
    "What each object list is: `whole` (the default), all of a room's objects; `partial`, the "
    "part of a room seen so far (an agent's frontier window or map region). Partial lists are "
    "scored with the model's partial-view fit where it has one (the response's `view` says "
    "which fit scored them): few objects then mean little seen, not a small room such as a "
    "hallway."
)
SERVED_VIEW_DOC = (
    "The fit that scored the rooms: `partial` when the request asked for it and a "
    "partial-view fit is served (all-mpnet-base-v2 or a local model folder, label weights "
    "on), else `whole`."
)


class RoomDistributionRequest(_Strict):
    frontiers: Frontiers
    rooms: RoomList = None
    view: View = Field(default="whole", description=VIEW_DOC)


ROOM_OF_LIST_RULE = (
    "Each entry must be a room of the room list (`rooms`, or the defaults of /v1/info rooms) "
    "after normalisation (else 422 naming the entry). " + NORMALISATION_RULE
)


def _unknown_rooms(name: str, values: list[str], rooms: tuple[str, ...]) -> list[str]:
    """The entries of `values` (field `name`) that are not among `rooms` once normalised."""
    return [
        f"{name}[{i}] {value!r}"
        for i, value in enumerate(values)
        if normalize_label(value) not in rooms
    ]


class RoomAdjacencyRequest(_Strict):
    from_rooms: list[Label] = Field(
        min_length=1,
        max_length=MAX_FROM_ROOMS,
        description="The rooms to look through a door or opening of: one distribution each "
        "(duplicates ok). " + ROOM_OF_LIST_RULE,
    )
    rooms: RoomList = None
    seen_rooms: list[Label] | None = Field(
        default=None,
        max_length=MAX_SEEN_ROOMS,
        description="Room types the house has already shown (duplicates ok; null: none). Each "
        "one's probability is multiplied by the seen-room weight (0.5) before the "
        "distribution is renormalised: a house seldom has a second kitchen. " + ROOM_OF_LIST_RULE,
    )

    @model_validator(mode="after")
    def _rooms_of_the_list(self) -> RoomAdjacencyRequest:
        rooms = tuple(normalize_label(r) for r in self.rooms) if self.rooms else DEFAULT_ROOMS
        unknown = _unknown_rooms("from_rooms", self.from_rooms, rooms)
        unknown += _unknown_rooms("seen_rooms", self.seen_rooms or [], rooms)
        if unknown:
            raise ValueError(f"{'; '.join(unknown)}: not a room of the room list {list(rooms)}")
        return self


# The override that does not fit the method is refused (422): said in the schema too.
OVERRIDE_FITS_METHOD: JsonDict = {
    "if": {"properties": {"method": {"const": "object"}}, "required": ["method"]},
    "then": {"properties": {"rooms": {"type": "null"}, "view": {"const": "whole"}}},
    "else": {"properties": {"goals": {"type": "null"}}},
    "description": "`rooms` applies to method room only, `goals` to method object only "
    "(the other must be absent or null; else 422); `view` partial to method room only.",
}


class AffinityRequest(_Strict):
    model_config = ConfigDict(extra="forbid", strict=True, json_schema_extra=OVERRIDE_FITS_METHOD)

    target: Label
    frontiers: Frontiers
    method: Literal["room", "object"] = "room"
    rooms: RoomList = None
    goals: GoalList = None
    view: View = Field(default="whole", description=VIEW_DOC + " Method room only.")

    @model_validator(mode="after")
    def _override_fits_method(self) -> AffinityRequest:
        if self.method == "room" and self.goals is not None:
            raise ValueError('"goals" applies to method "object" only; use "rooms"')
        if self.method == "object" and self.rooms is not None:
            raise ValueError('"rooms" applies to method "room" only; use "goals"')
        if self.method == "object" and self.view != "whole":
            raise ValueError('"view" applies to method "room" only')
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
    view: View = Field(default="whole", description=SERVED_VIEW_DOC)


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
    view: View = Field(default="whole", description=SERVED_VIEW_DOC)


class RoomAdjacencyResponse(_Served):
    rooms: list[str] = Field(description="What each distribution is over (normalised).")
    from_rooms: list[str] = Field(description="The request's from_rooms, normalised.")
    seen_rooms: list[str] = Field(
        description="The distinct seen rooms the answer down-weighted, normalised, in room-list "
        "order."
    )
    distributions: list[list[float]] = Field(
        description="One per from room: P(room on the other side of a door or opening | from "
        "room, seen rooms) over `rooms`."
    )


class ErrorDetail(BaseModel):
    field: str = Field(description="Where: a dotted path into the request, e.g. frontiers.0.")
    message: str
    type: str = Field(description="Machine-readable kind, e.g. string_too_long.")


class ErrorBody(BaseModel):
    status: int = Field(description="The HTTP status again.")
    code: str = Field(
        description="Machine-readable error: unauthorized, not_found, method_not_allowed, "
        "body_too_large, unsupported_media_type, validation_error, overloaded, queue_full, "
        "rate_limited, not_ready, backend_unavailable, deadline_exceeded, internal_error."
    )
    message: str = Field(description="What went wrong and what to do, for a person.")
    details: list[ErrorDetail] = Field(
        description="One entry per invalid field (422); empty for the other errors."
    )


class ErrorResponse(BaseModel):
    """The one error envelope of every 4xx/5xx response."""

    error: ErrorBody


class HealthResponse(BaseModel):
    status: Literal["alive"] = "alive"


class ReadyResponse(BaseModel):
    status: Literal["ready"] = "ready"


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
    # False: setting label_weights off (embedding backend: zero-shot room scores).
    label_weights: bool = True
    # True: requests with `view` "partial" are scored by the model's partial-view fit.
    partial_view_fit: bool = False
    ready: bool
    load_error: str | None = None
    limits: dict[str, int]
