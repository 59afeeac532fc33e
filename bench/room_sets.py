"""Labelled room sets for judging P(room | objects): real rooms and ProcTHOR rooms.

Every room is (acceptable true rooms among the 7 labels, the objects in it as the agent would
name them). The data is read-only input outside the repository (`../shared/data`, or the
folder in $HRO_SHARED_DATA); `load_room_sets` raises `MissingData` naming the missing path.

Sets (choose on the tuning sets, report once on the held-out ones):
- tuning: the rooms of procthor-large/train.jsonl.gz (58 houses) and procthor-dev/train.
- held-out: dev_rooms.json (real rooms, labels mapped onto the 7), procthor-dev val+test,
  procthor-apache (every *.json; hallway_houses.json is a list of houses).

ProcTHOR rooms: room type vs the objects whose position lies inside its floor polygon, in two
views. "all": every object type, as words (Objaverse types lose their "Obja" prefix, CamelCase
split, lower case: "ObjaTrashCan" -> "trash can"). "agent": only the types the agent's category
table maps (services/nav_agent/nav_agent/data/categories.json), named as the agent sends them.
Rooms without a named object are left out (a frontier with no objects is not classified).
"""

from __future__ import annotations

import gzip
import json
import os
import re
import sys
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from room_reasoner.config import DEFAULT_ROOMS
from room_reasoner.domain.labels import normalize_label

REPO = Path(__file__).resolve().parents[1]
DEFAULT_SHARED = REPO / ".." / "shared" / "data"
SHARED_ENV = "HRO_SHARED_DATA"
CATEGORIES = REPO / "services" / "nav_agent" / "nav_agent" / "data" / "categories.json"

# Dev-room labels outside the 7 rooms that have an unambiguous equivalent; the rest (e.g.
# stairwell, conference room) are left out. A room with two labels ("dining room;kitchen")
# counts as right for either.
DEV_ROOM_MAP = {
    "lounge": "living room",
    "familyroom": "living room",
    "tv": "living room",
    "toilet": "bathroom",
    "entryway/foyer/lobby": "hallway",
}
PROCTHOR_ROOM_MAP = {
    "LivingRoom": "living room",
    "Bedroom": "bedroom",
    "Bathroom": "bathroom",
    "Kitchen": "kitchen",
    "DiningRoom": "dining room",
    "Office": "office",
    "Hallway": "hallway",
}
# Objaverse object types in procthor-large carry this prefix ("ObjaTrashCan").
OBJAVERSE_PREFIX = re.compile(r"^Obja(?=[A-Z])")

View = Literal["all", "agent"]
Split = Literal["tuning", "held-out"]


class MissingData(FileNotFoundError):
    """A data file or folder of a room set is absent; the message names it."""


@dataclass(frozen=True)
class LabelledRoom:
    truth: frozenset[str]  # acceptable true rooms (subset of DEFAULT_ROOMS, not empty)
    objects: tuple[str, ...]  # object names, one per object (repeats kept)
    where: str  # origin, e.g. "train.jsonl.gz#3/room|4"


@dataclass(frozen=True)
class RoomSet:
    name: str
    split: Split
    rooms: tuple[LabelledRoom, ...]
    about: str


def shared_data_dir(explicit: Path | None = None) -> Path:
    """The shared data folder: `explicit`, else $HRO_SHARED_DATA, else ../shared/data."""
    if explicit is not None:
        return explicit
    env = os.environ.get(SHARED_ENV)
    return Path(env) if env else DEFAULT_SHARED


def _need(path: Path) -> Path:
    if not path.exists():
        raise MissingData(f"room-set data not found: {path.resolve()}")
    return path


def dev_rooms(path: Path) -> list[LabelledRoom]:
    """Real rooms of dev_rooms.json whose label maps onto the 7 rooms."""
    entries = json.loads(_need(path).read_text())
    if not isinstance(entries, list):
        raise ValueError(f"{path}: expected a JSON list of rooms")
    rooms = []
    for k, entry in enumerate(entries):
        try:
            labels, objects = entry["room_type"], entry["objects"]
        except (KeyError, TypeError) as exc:
            raise ValueError(f"{path}: entry {k} needs 'room_type' and 'objects'") from exc
        truth = set()
        for label in str(labels).split(";"):
            label = DEV_ROOM_MAP.get(label.strip(), label.strip())
            if label in DEFAULT_ROOMS:
                truth.add(label)
        if truth and objects:
            rooms.append(LabelledRoom(frozenset(truth), tuple(objects), f"{path.name}#{k}"))
    return rooms


def inside_polygon(x: float, z: float, poly: list[dict]) -> bool:
    """Even-odd rule point-in-polygon test on the floor plane (x, z)."""
    inside = False
    n = len(poly)
    for i in range(n):
        x1, z1 = poly[i]["x"], poly[i]["z"]
        x2, z2 = poly[(i + 1) % n]["x"], poly[(i + 1) % n]["z"]
        if (z1 > z) != (z2 > z) and x < x1 + (z - z1) * (x2 - x1) / (z2 - z1):
            inside = not inside
    return inside


def walk_objects(objects: list[dict]) -> Iterator[dict]:
    """Every object of a ProcTHOR house and, depth first, its children."""
    for obj in objects:
        yield obj
        yield from walk_objects(obj.get("children") or [])


def asset_types(path: Path) -> dict[str, str]:
    """assetId -> objectType from the ProcTHOR asset database."""
    data = json.loads(_need(path).read_text())
    return {a["assetId"]: t for t, items in data.items() for a in items}


def agent_names() -> dict[str, str]:
    """ProcTHOR objectType -> the agent's category name (its category table)."""
    return dict(json.loads(CATEGORIES.read_text())["procthor_types"])


def object_words(object_type: str) -> str:
    """A ProcTHOR objectType as words (room_reasoner.labels.normalize_label after dropping the
    Objaverse prefix): "ObjaTrashCan" -> "trash can", "CounterTop" -> "counter top",
    "TVStand" -> "tvstand" (acronyms are not split)."""
    return normalize_label(OBJAVERSE_PREFIX.sub("", object_type))


def read_houses(path: Path) -> Iterator[tuple[str, dict]]:
    """(name, house) of a .jsonl.gz (one house a line), a house .json or a .json list."""
    _need(path)
    if path.name.endswith(".jsonl.gz"):
        with gzip.open(path, "rt") as fh:
            for k, line in enumerate(fh):
                if line.strip():
                    yield f"{path.name}#{k}", json.loads(line)
        return
    data = json.loads(path.read_text())
    if isinstance(data, list):
        for k, house in enumerate(data):
            yield f"{path.name}#{k}", house
    else:
        yield path.name, data


def house_rooms(
    houses: Iterable[tuple[str, dict]], types: dict[str, str], view: View
) -> list[LabelledRoom]:
    """Each typed room of the houses with the objects inside its floor polygon.

    An object's type comes from the asset database by assetId, else from its own objectType
    field (Objaverse objects); objects with neither are left out."""
    table = agent_names() if view == "agent" else {}
    rooms = []
    for name, house in houses:
        located = []
        for obj in walk_objects(house.get("objects") or []):
            obj_type = types.get(obj.get("assetId")) or obj.get("objectType")
            if not obj_type:
                continue
            label = table.get(obj_type) if view == "agent" else object_words(obj_type)
            if label:
                located.append((obj["position"]["x"], obj["position"]["z"], label))
        for room in house.get("rooms") or []:
            truth = PROCTHOR_ROOM_MAP.get(room.get("roomType"))
            if truth is None:
                continue
            poly = room["floorPolygon"]
            names = tuple(label for x, z, label in located if inside_polygon(x, z, poly))
            if names:
                rooms.append(LabelledRoom(frozenset({truth}), names, f"{name}/{room.get('id')}"))
    return rooms


def _procthor(files: list[Path], types: dict[str, str], view: View) -> tuple[LabelledRoom, ...]:
    houses = (item for f in files for item in read_houses(f))
    return tuple(house_rooms(houses, types, view))


def load_room_sets(shared: Path | None = None) -> list[RoomSet]:
    """Every labelled room set, tuning sets first. Raises MissingData when data is absent."""
    root = shared_data_dir(shared)
    types = asset_types(root / "procthor" / "asset-database.json")
    large = [root / "houses" / "procthor-large" / "train.jsonl.gz"]
    dev = root / "houses" / "procthor-dev"
    dev_train = [dev / "train.jsonl.gz"]
    dev_heldout = [dev / "val.jsonl.gz", dev / "test.jsonl.gz"]
    apache = sorted(_need(root / "houses" / "procthor-apache").glob("*.json"))
    if not apache:
        raise MissingData(f"no house .json under {root / 'houses' / 'procthor-apache'}")
    sets: list[RoomSet] = []
    for view, what in (("all", "all object types"), ("agent", "agent's categories")):
        sets += [
            RoomSet(
                f"large/{view}",
                "tuning",
                _procthor(large, types, view),
                f"procthor-large train, {what}",
            ),
            RoomSet(
                f"dev-train/{view}",
                "tuning",
                _procthor(dev_train, types, view),
                f"procthor-dev train, {what}",
            ),
        ]
    sets.append(
        RoomSet(
            "dev_rooms",
            "held-out",
            tuple(dev_rooms(root / "rooms" / "dev_rooms.json")),
            "real rooms (Hydra/Matterport3D), objects as annotated",
        )
    )
    for view, what in (("all", "all object types"), ("agent", "agent's categories")):
        sets += [
            RoomSet(
                f"dev-valtest/{view}",
                "held-out",
                _procthor(dev_heldout, types, view),
                f"procthor-dev val+test, {what}",
            ),
            RoomSet(
                f"apache/{view}",
                "held-out",
                _procthor(apache, types, view),
                f"procthor-apache, {what}",
            ),
        ]
    return sets


def load_room_sets_or_report(shared: Path | None = None) -> list[RoomSet] | None:
    """`load_room_sets` for a benchmark's main: None, with the reason on stderr, when the
    shared data is absent (the script then exits 1)."""
    try:
        return load_room_sets(shared)
    except MissingData as exc:
        print(f"{exc}; nothing to evaluate (set --data or HRO_SHARED_DATA)", file=sys.stderr)
        return None
