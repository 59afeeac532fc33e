"""The prompts the LM scores (eq. 2 of the paper) and what the LM reports about each one.

Every prompt is split into (prefix, continuation): the continuation is the part whose tokens
the conditional scoring modes score (the room or goal name and the full stop). A query of the
reasoner (domain.classifier.Query) has one prompt family: how to build the scored prompt of a
(subject, label) pair and the content-free prompt of a label (used by the calibrated mode).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from room_reasoner.domain.classifier import Query, Subject
from room_reasoner.domain.labels import join_objects

# The paper's room prompt (eq. 2): "A room containing {objects} is likely a {room}."
ROOM_TEMPLATE = "A room containing {objects} is likely a {room}."
# L3MVN-style object-object prompt of the baseline: "A room containing {objects}, and {goal}."
OBJECT_TEMPLATE = "A room containing {objects}, and {goal}."
# Knowledge-base fallback prompt for M(target): "A {target} is usually found in the {room}."
TARGET_ROOM_TEMPLATE = "A {target} is usually found in the {room}."
# Content-free object list used by the calibrated mode (contextual calibration).
CONTENT_FREE_OBJECTS = "things"
# Content-free target of the M(target) prompt in the calibrated mode.
CONTENT_FREE_TARGET = "thing"
# The room-adjacency prompt (/room-adjacency): which room type b a room of type a connects to.
# Chosen among 6 phrasings (the first was "In a house, a door from the {a} leads to the
# {b}.") by the NLL of the true neighbour type on the tuning houses' door graphs
# (bench/eval_room_adjacency.py, docs/results/2026-12-22-room-adjacency).
ADJACENCY_TEMPLATE = "In a floor plan, the {a} is connected to the {b}."
# Content-free from-room of the adjacency prompt: its row is the LM's prior over the names b
# after the same words, divided out of each from-room's row (equations.adjacency_scores).
CONTENT_FREE_ROOM = "room"


@dataclass(frozen=True)
class Prompt:
    prefix: str
    continuation: str

    @property
    def text(self) -> str:
        return self.prefix + self.continuation


@dataclass(frozen=True)
class PromptScore:
    """Sums of next-token log-probabilities (natural log) of one prompt, as an LM reports them.

    total_*: every predicted token of the sentence (all but the first, as in the HF loss).
    cont_*: only the continuation tokens (those that overlap the continuation's characters).
    total_logprob is NaN when the prompt was scored with totals=False (continuation only).
    """

    total_logprob: float
    total_tokens: int
    cont_logprob: float
    cont_tokens: int


def _split(template: str, slot: str, **values: str) -> tuple[str, str]:
    """Split a template at ' {slot}' so the continuation starts with the space before the slot."""
    marker = " {" + slot + "}"
    head, tail = template.split(marker, 1)
    return head.format(**values), (marker + tail).format(**values)


def room_prompt(objects: tuple[str, ...], room: str) -> Prompt:
    """Eq. 2: Prompt(O, r) = "A room containing " + concat(O) + " is likely a " + r + "."."""
    prefix, cont = _split(ROOM_TEMPLATE, "room", objects=join_objects(objects), room=room)
    return Prompt(prefix, cont)


def room_prompt_content_free(room: str) -> Prompt:
    prefix, cont = _split(ROOM_TEMPLATE, "room", objects=CONTENT_FREE_OBJECTS, room=room)
    return Prompt(prefix, cont)


def object_prompt(objects: tuple[str, ...], goal: str) -> Prompt:
    prefix, cont = _split(OBJECT_TEMPLATE, "goal", objects=join_objects(objects), goal=goal)
    return Prompt(prefix, cont)


def object_prompt_content_free(goal: str) -> Prompt:
    prefix, cont = _split(OBJECT_TEMPLATE, "goal", objects=CONTENT_FREE_OBJECTS, goal=goal)
    return Prompt(prefix, cont)


def target_room_prompt(target: str, room: str) -> Prompt:
    prefix, cont = _split(TARGET_ROOM_TEMPLATE, "room", target=target, room=room)
    return Prompt(prefix, cont)


def target_room_prompt_content_free(room: str) -> Prompt:
    prefix, cont = _split(TARGET_ROOM_TEMPLATE, "room", target=CONTENT_FREE_TARGET, room=room)
    return Prompt(prefix, cont)


def adjacency_prompt(a: str, b: str, template: str = ADJACENCY_TEMPLATE) -> Prompt:
    """The adjacency prompt of rooms (a, b): prefix "In a floor plan, the {a} is connected to
    the", continuation " {b}." (the scored part); `template` another phrasing with slots
    {a} and {b}, {b} last."""
    prefix, cont = _split(template, "b", a=a, b=b)
    return Prompt(prefix, cont)


def adjacency_prompt_content_free(b: str, template: str = ADJACENCY_TEMPLATE) -> Prompt:
    """The adjacency prompt with the content-free from-room "room"."""
    return adjacency_prompt(CONTENT_FREE_ROOM, b, template)


@dataclass(frozen=True)
class PromptFamily:
    """The prompts of one query: `make(subject, label)` and `make_free(label)`."""

    query: Query
    template: str
    make: Callable[[Subject, str], Prompt]
    make_free: Callable[[str], Prompt]


PROMPT_FAMILIES: dict[Query, PromptFamily] = {
    "room": PromptFamily("room", ROOM_TEMPLATE, room_prompt, room_prompt_content_free),
    "object": PromptFamily("object", OBJECT_TEMPLATE, object_prompt, object_prompt_content_free),
    "target": PromptFamily(
        "target",
        TARGET_ROOM_TEMPLATE,
        lambda subject, room: target_room_prompt(subject[0], room),
        target_room_prompt_content_free,
    ),
}
