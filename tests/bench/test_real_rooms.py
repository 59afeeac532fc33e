"""The real-room sets (bench/real_rooms.py) and the default classifier on them: the split is
by building and fixed, and the default recalls every one of the 7 rooms on the real tuning
rooms (the eligibility condition it was chosen under)."""

from __future__ import annotations

import hashlib

import pytest
from eval_real_rooms import metrics, service_classify, subject
from real_rooms import (
    SPLIT_SEED,
    TUNING_BUILDINGS,
    load_real_rooms,
    real_room_sets,
    split_buildings,
)
from room_sets import MissingData

from room_reasoner.config import DEFAULT_ROOMS, Settings
from room_reasoner.inprocess import InProcessReasoner

# sha256 of the sorted tuning building names joined by ",", for SPLIT_SEED = 20261222
TUNING_SHA = "db89d159eb70462c"


@pytest.fixture(scope="module")
def rooms() -> list[dict]:
    try:
        return load_real_rooms()
    except MissingData as exc:
        pytest.skip(f"real rooms need ../shared (or HRO_SHARED_DATA): {exc}")


def test_split_is_by_building_and_fixed(rooms: list[dict]) -> None:
    tuning, validation = split_buildings([r["building"] for r in rooms])
    assert len(tuning) == TUNING_BUILDINGS and len(validation) == 92 - TUNING_BUILDINGS
    assert not tuning & validation
    assert SPLIT_SEED == 20261222
    digest = hashlib.sha256(",".join(sorted(tuning)).encode()).hexdigest()
    assert digest.startswith(TUNING_SHA), digest
    sets = {s.name: s for s in real_room_sets()}
    assert len(sets["real-tuning"].rooms) == 673 and len(sets["real-validation"].rooms) == 383
    assert {r.where for r in sets["real-tuning"].rooms} <= tuning
    assert all(r.truth <= set(DEFAULT_ROOMS) for r in sets["real-tuning"].rooms)


def test_metrics_count_hits_recall_and_calibration() -> None:
    from room_sets import LabelledRoom, RoomSet

    rooms = (
        LabelledRoom(frozenset({"a"}), ("x",), "b1"),
        LabelledRoom(frozenset({"b"}), ("y",), "b1"),
    )
    m = metrics([[0.9, 0.1], [0.6, 0.4]], RoomSet("s", "tuning", rooms, ""), ["a", "b"])
    assert m["top1"] == 0.5 and m["hits"] == [1, 0]
    assert m["recall"] == {"a": 1.0, "b": 0.0}
    assert m["p_true"] == pytest.approx(0.65)
    # bins: 0.9 (right) and 0.6 (wrong): |1 - 0.9| / 2 + |0 - 0.6| / 2
    assert m["ece"] == pytest.approx(0.35)


def test_default_recalls_every_room_on_real_tuning_rooms(rooms: list[dict]) -> None:
    tuning = next(s for s in real_room_sets() if s.name == "real-tuning")
    with InProcessReasoner(Settings(rate_limit_rps=0, score_tables=False)) as reasoner:
        dists = service_classify(reasoner)(
            [subject(r.objects) for r in tuning.rooms], list(DEFAULT_ROOMS)
        )
    m = metrics(dists, tuning, list(DEFAULT_ROOMS))
    assert min(m["recall"].values()) >= 0.40, m["recall"]
    assert m["top1"] > 0.8, m["top1"]
