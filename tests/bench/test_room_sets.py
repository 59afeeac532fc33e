"""Room-set loaders of the room-classifier study (bench/room_sets.py)."""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import pytest
from room_sets import (
    MissingData,
    dev_rooms,
    house_rooms,
    inside_polygon,
    load_room_sets,
    object_words,
    read_houses,
    shared_data_dir,
)

SQUARE = [
    {"x": 0.0, "y": 0.0, "z": 0.0},
    {"x": 4.0, "y": 0.0, "z": 0.0},
    {"x": 4.0, "y": 0.0, "z": 4.0},
    {"x": 0.0, "y": 0.0, "z": 4.0},
]
SHIFTED = [{"x": p["x"] + 4.0, "y": 0.0, "z": p["z"]} for p in SQUARE]


def _obj(asset: str, x: float, z: float, **extra: object) -> dict:
    return {"assetId": asset, "position": {"x": x, "y": 0.5, "z": z}, **extra}


def _house() -> dict:
    bed = _obj("Bed_1", 1.0, 1.0, children=[_obj("Book_1", 1.1, 1.0)])
    return {
        "rooms": [
            {"id": "room|1", "roomType": "Bedroom", "floorPolygon": SQUARE},
            {"id": "room|2", "roomType": "Kitchen", "floorPolygon": SHIFTED},
            {"id": "room|3", "roomType": "Garage", "floorPolygon": SQUARE},  # not one of the 7
        ],
        "objects": [
            bed,
            _obj("abc123", 2.0, 2.0, objectType="ObjaTrashCan"),  # Objaverse: type field only
            _obj("unknown", 3.0, 3.0),  # neither a known asset nor a type: left out
            _obj("Fridge_1", 5.0, 1.0),
            _obj("Fridge_1", 9.0, 9.0),  # outside every room
        ],
    }


TYPES = {"Bed_1": "Bed", "Book_1": "Book", "Fridge_1": "Fridge"}


def test_object_words_split_camel_case_and_drop_objaverse_prefix() -> None:
    assert object_words("ObjaTrashCan") == "trash can"
    assert object_words("CounterTop") == "counter top"
    assert object_words("TVStand") == "tvstand"  # normalize_label does not split acronyms
    assert object_words("Objective") == "objective"  # "Obja" only before a capital


def test_inside_polygon_even_odd() -> None:
    assert inside_polygon(1.0, 1.0, SQUARE)
    assert not inside_polygon(5.0, 1.0, SQUARE)
    assert inside_polygon(5.0, 1.0, SHIFTED)


def test_house_rooms_all_types_view() -> None:
    rooms = house_rooms([("h", _house())], TYPES, "all")
    by_truth = {next(iter(r.truth)): r for r in rooms}
    assert set(by_truth) == {"bedroom", "kitchen"}  # the garage has no equivalent
    assert sorted(by_truth["bedroom"].objects) == ["bed", "book", "trash can"]
    assert by_truth["kitchen"].objects == ("fridge",)
    assert by_truth["bedroom"].where == "h/room|1"


def test_house_rooms_agent_view_uses_the_category_table() -> None:
    rooms = house_rooms([("h", _house())], TYPES, "agent")
    by_truth = {next(iter(r.truth)): r for r in rooms}
    # Objaverse types are not in the agent's table; Fridge is named as the agent names it.
    assert sorted(by_truth["bedroom"].objects) == ["bed", "book"]
    assert by_truth["kitchen"].objects == ("refrigerator",)


def test_rooms_without_named_objects_are_left_out() -> None:
    house = {
        "rooms": [{"id": "r", "roomType": "Bathroom", "floorPolygon": SQUARE}],
        "objects": [_obj("unknown", 1.0, 1.0)],
    }
    assert house_rooms([("h", house)], TYPES, "all") == []


def test_dev_rooms_maps_labels_and_skips_others(tmp_path: Path) -> None:
    path = tmp_path / "rooms.json"
    path.write_text(
        json.dumps(
            [
                {"room_type": "lounge;seminar room", "objects": ["sofa"]},
                {"room_type": "dining room;kitchen", "objects": ["table"]},
                {"room_type": "stairwell", "objects": ["stairs"]},
                {"room_type": "bedroom", "objects": []},
            ]
        )
    )
    rooms = dev_rooms(path)
    assert [set(r.truth) for r in rooms] == [{"living room"}, {"dining room", "kitchen"}]


def test_dev_rooms_bad_entry_names_the_file(tmp_path: Path) -> None:
    path = tmp_path / "rooms.json"
    path.write_text(json.dumps([{"objects": ["sofa"]}]))
    with pytest.raises(ValueError, match=r"rooms\.json: entry 0"):
        dev_rooms(path)


def test_read_houses_formats(tmp_path: Path) -> None:
    house = _house()
    gz = tmp_path / "a.jsonl.gz"
    with gzip.open(gz, "wt") as fh:
        fh.write(json.dumps(house) + "\n" + json.dumps(house) + "\n")
    (tmp_path / "one.json").write_text(json.dumps(house))
    (tmp_path / "many.json").write_text(json.dumps([house, house, house]))
    assert [n for n, _ in read_houses(gz)] == ["a.jsonl.gz#0", "a.jsonl.gz#1"]
    assert [n for n, _ in read_houses(tmp_path / "one.json")] == ["one.json"]
    assert len(list(read_houses(tmp_path / "many.json"))) == 3


def test_missing_data_names_the_path(tmp_path: Path) -> None:
    with pytest.raises(MissingData, match=r"asset-database\.json"):
        load_room_sets(tmp_path)


def test_real_sets_split_and_room_types() -> None:
    root = shared_data_dir()
    if not (root / "houses" / "procthor-large").is_dir():
        pytest.skip(f"shared data not present: {root} (set HRO_SHARED_DATA)")
    sets = {s.name: s for s in load_room_sets(root)}
    tuning = {n for n, s in sets.items() if s.split == "tuning"}
    assert tuning == {"large/all", "large/agent", "dev-train/all", "dev-train/agent"}
    for s in sets.values():
        assert s.rooms, s.name
    # ProcTHOR rooms only have 4 of the 7 types; dev_rooms has all 7.
    procthor = {r for n in tuning for room in sets[n].rooms for r in room.truth}
    assert procthor == {"living room", "bedroom", "bathroom", "kitchen"}
    assert len({r for room in sets["dev_rooms"].rooms for r in room.truth}) == 7
