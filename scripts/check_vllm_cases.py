"""The fixed requests of the live vLLM check (scripts/check_vllm.py): /room-distribution and
/affinity bodies that both backends answer, and the fields their answers must share exactly."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from room_reasoner.config import DEFAULT_GOALS, DEFAULT_ROOMS

FOURTEEN = [
    "bed",
    "nightstand",
    "lamp",
    "dresser",
    "mirror",
    "wardrobe",
    "rug",
    "curtain",
    "pillow",
    "blanket",
    "alarm clock",
    "laundry basket",
    "bookshelf",
    "desk chair",
]
# 14 distinct labels, some repeated (the cap of 12 keeps the most frequent).
MANY = [*FOURTEEN, "lamp", "pillow", "pillow", "bed"]
KITCHEN = ["refrigerator", "oven", "sink", "microwave", "dining table", "chair", "chair"]
BATHROOM = ["toilet", "sink", "bathtub", "towel"]
LIVING = ["sofa", "tv", "coffee table", "potted plant"]
OTHER_ROOMS = ["laundry room", "walk-in closet", "home office", "master bedroom", "garage"]
OTHER_GOALS = ["fire extinguisher", "ironing board", "coffee maker", "washing machine"]


@dataclass(frozen=True)
class Case:
    name: str
    endpoint: str  # "/room-distribution" or "/affinity"
    body: dict[str, Any]


def _frontiers(*objects: list[str]) -> list[dict[str, list[str]]]:
    return [{"objects": list(o)} for o in objects]


CASES: tuple[Case, ...] = (
    Case(
        "rooms: default",
        "/room-distribution",
        {"frontiers": _frontiers([], ["bed"], BATHROOM, LIVING, KITCHEN, MANY)},
    ),
    Case(
        "rooms: multi-token",
        "/room-distribution",
        {
            "frontiers": _frontiers(["washing machine", "dryer"], ["desk", "monitor"], [], MANY),
            "rooms": OTHER_ROOMS,
        },
    ),
    Case(
        "affinity: bed (KB)",
        "/affinity",
        {"target": "bed", "frontiers": _frontiers(MANY, [], LIVING, BATHROOM)},
    ),
    Case(
        "affinity: treadmill (LM)",
        "/affinity",
        {"target": "treadmill", "frontiers": _frontiers(LIVING, KITCHEN, [], MANY)},
    ),
    Case(
        "affinity: ironing board (LM, rooms)",
        "/affinity",
        {"target": "ironing board", "frontiers": _frontiers(MANY, KITCHEN), "rooms": OTHER_ROOMS},
    ),
    Case(
        "objects: tv",
        "/affinity",
        {"target": "tv", "method": "object", "frontiers": _frontiers(LIVING, [], MANY, KITCHEN)},
    ),
    Case(
        "objects: multi-token goals",
        "/affinity",
        {
            "target": "coffee maker",
            "method": "object",
            "goals": OTHER_GOALS,
            "frontiers": _frontiers(KITCHEN, MANY, []),
        },
    ),
)
# Fields that must be equal (everything but the probabilities and the served backend).
EXACT_FIELDS = ("rooms", "labels", "target", "method", "target_rooms", "target_rooms_source")
EXACT_FIELDS += ("evidence", "objects", "dropped", "scoring")
# What the cases are there to exercise, checked on the packaged answers.
LM_TARGET_CASES = ("affinity: treadmill (LM)", "affinity: ironing board (LM, rooms)")


def case_labels(case: Case) -> list[str]:
    """Every label a case scores: rooms (and, for the LM target fallback, the same rooms) or
    goals (an unlisted target joins them)."""
    body = case.body
    if body.get("method") == "object":
        goals = list(body.get("goals") or DEFAULT_GOALS)
        return goals if body["target"] in goals else [*goals, body["target"]]
    return list(body.get("rooms") or DEFAULT_ROOMS)
