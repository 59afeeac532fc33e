"""Real rooms of Gibson buildings for judging P(room | objects), split by building.

`../shared/data/rooms/gibson3dsg_medium_rooms.json` (or $HRO_SHARED_DATA/rooms/...): 1,372
rooms of 92 Gibson buildings (3D Scene Graph "medium" split), each `{building, room_label,
room_type, objects}`; `room_type` is one of the 7 default rooms or null.

Split (docs/results/2026-12-22-real-room-scoring/PROTOCOL.md): the building names sorted,
permuted by numpy.random.default_rng(SPLIT_SEED), the first TUNING_BUILDINGS are tuning, the
rest validation. Sets:
- real-tuning / real-validation: rooms whose room_type is one of the 7, truth = room_type;
- beyond-7-tuning / beyond-7-validation: rooms whose annotated `room_label` is one of
  BEYOND_SEVEN_LABELS (the 13 most frequent kinds but "empty room", which names no use),
  truth = room_label, scored with those labels as the request's `rooms`.
Rooms without objects are left out (a frontier without objects is not classified).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from room_sets import LabelledRoom, MissingData, RoomSet, shared_data_dir

from room_reasoner.config import DEFAULT_ROOMS

ROOMS_FILE = Path("rooms") / "gibson3dsg_medium_rooms.json"
SPLIT_SEED = 20261222
TUNING_BUILDINGS = 60
BEYOND_SEVEN_LABELS: tuple[str, ...] = (
    "bathroom",
    "bedroom",
    "living room",
    "dining room",
    "kitchen",
    "corridor",
    "home office",
    "utility room",
    "closet",
    "staircase",
    "lobby",
    "childs room",
    "television room",
)


def split_buildings(buildings: list[str]) -> tuple[set[str], set[str]]:
    """(tuning, validation) building names: sorted, permuted with SPLIT_SEED, cut at
    TUNING_BUILDINGS."""
    names = sorted(set(buildings))
    order = np.random.default_rng(SPLIT_SEED).permutation(len(names))
    tuning = {names[i] for i in order[:TUNING_BUILDINGS]}
    return tuning, set(names) - tuning


def load_real_rooms(shared: Path | None = None) -> list[dict]:
    path = shared_data_dir(shared) / ROOMS_FILE
    if not path.is_file():
        raise MissingData(f"real rooms file not found: {path} (set HRO_SHARED_DATA)")
    rooms: list[dict] = json.loads(path.read_text())
    return rooms


def real_room_sets(shared: Path | None = None) -> list[RoomSet]:
    """The four real sets of the module docstring (split "tuning" / "held-out")."""
    rooms = load_real_rooms(shared)
    tuning, _ = split_buildings([r["building"] for r in rooms])
    out = []
    for split, name in (("tuning", "tuning"), ("held-out", "validation")):
        chosen = [r for r in rooms if (r["building"] in tuning) == (split == "tuning")]
        typed = tuple(
            LabelledRoom(frozenset({r["room_type"]}), tuple(r["objects"]), r["building"])
            for r in chosen
            if r["room_type"] in DEFAULT_ROOMS and r["objects"]
        )
        kinds = tuple(
            LabelledRoom(frozenset({r["room_label"]}), tuple(r["objects"]), r["building"])
            for r in chosen
            if r["room_label"] in BEYOND_SEVEN_LABELS and r["objects"]
        )
        where = f"Gibson 3DSG medium, {name} buildings"
        out.append(RoomSet(f"real-{name}", split, typed, f"{where}, the 7 room types"))  # type: ignore[arg-type]
        out.append(
            RoomSet(f"beyond-7-{name}", split, kinds, f"{where}, 13 annotated kinds")  # type: ignore[arg-type]
        )
    return out
