"""Prompt templates. Every prompt is split into (prefix, continuation): the continuation is the
part whose tokens the conditional scoring modes score (the room or goal name and the full stop).
"""

from __future__ import annotations

from dataclasses import dataclass

from room_reasoner.labels import join_objects

# The paper's room prompt: "A room containing {objects} is likely a {room}."
ROOM_TEMPLATE = "A room containing {objects} is likely a {room}."
# L3MVN-style object-object prompt of the baseline: "A room containing {objects}, and {goal}."
OBJECT_TEMPLATE = "A room containing {objects}, and {goal}."
# Knowledge-base fallback prompt for M(target): "A {target} is usually found in the {room}."
TARGET_ROOM_TEMPLATE = "A {target} is usually found in the {room}."
# Content-free object list used by the calibrated mode (contextual calibration).
CONTENT_FREE_OBJECTS = "things"


@dataclass(frozen=True)
class Prompt:
    prefix: str
    continuation: str

    @property
    def text(self) -> str:
        return self.prefix + self.continuation


def _split(template: str, slot: str, **values: str) -> tuple[str, str]:
    """Split a template at ' {slot}' so the continuation starts with the space before the slot."""
    marker = " {" + slot + "}"
    head, tail = template.split(marker, 1)
    return head.format(**values), (marker + tail).format(**values)


def room_prompt(objects: tuple[str, ...], room: str) -> Prompt:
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
    prefix, cont = _split(TARGET_ROOM_TEMPLATE, "room", target="thing", room=room)
    return Prompt(prefix, cont)
