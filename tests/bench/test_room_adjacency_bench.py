"""bench/eval_room_adjacency.py's pieces on hand-made houses: which doors count, the fitted
tables, the restriction to ProcTHOR's 4 types, the per-door NLL and the bootstrap."""

from __future__ import annotations

import math

import eval_room_adjacency as ev
import numpy as np
import pytest

from room_reasoner.config import DEFAULT_ROOMS
from room_reasoner.domain import equations

HOUSE = {
    "rooms": [
        {"id": "room|1", "roomType": "Kitchen"},
        {"id": "room|2", "roomType": "LivingRoom"},
        {"id": "room|3", "roomType": "Bedroom"},
        {"id": "room|4", "roomType": "Garage"},
    ],
    "doors": [
        {"room0": "room|1", "room1": "room|2"},
        {"room0": "room|2", "room1": "room|2"},  # the entrance: one room on both sides
        {"room0": "room|3", "room1": "room|2"},
        {"room0": "room|3", "room1": "room|4"},  # a type the service does not map
        {"room0": "room|3", "room1": "room|9"},  # no such room
    ],
}


def test_only_doors_between_two_known_rooms_count() -> None:
    doors = ev.house_doors("h", HOUSE)
    assert doors == [ev.Door("h", "kitchen", "living room"), ev.Door("h", "bedroom", "living room")]
    assert ev.cases(doors[:1]) == [("kitchen", "living room"), ("living room", "kitchen")]


def test_marginal_and_door_statistics_tables() -> None:
    doors = ev.house_doors("h", HOUSE)
    # cases: kitchen->living, living->kitchen, bedroom->living, living->bedroom
    marginal = ev.marginal_table(doors)
    assert marginal["bathroom"] == pytest.approx([0.25, 0.5, 0.25, 0.0])
    stats = ev.door_statistics_table(doors)
    assert stats["living room"] == pytest.approx([2 / 6, 1 / 6, 2 / 6, 1 / 6])
    assert stats["kitchen"] == pytest.approx([1 / 5, 2 / 5, 1 / 5, 1 / 5])


def test_restriction_renormalises_over_the_four_types_in_their_order() -> None:
    dist = [0.1, 0.2, 0.3, 0.1, 0.1, 0.1, 0.1]  # DEFAULT_ROOMS order
    out = ev.restricted(dist, DEFAULT_ROOMS)
    # TYPES order: kitchen, living room, bedroom, bathroom
    assert out == pytest.approx([0.1 / 0.7, 0.1 / 0.7, 0.2 / 0.7, 0.3 / 0.7])


def test_door_nll_is_the_mean_of_both_directions() -> None:
    table = {a: [0.25] * 4 for a in ev.TYPES}
    table["kitchen"] = [0.1, 0.6, 0.2, 0.1]
    door = ev.Door("h", "kitchen", "living room")
    (nll,) = ev.door_nll(table, [door])
    assert nll == pytest.approx(0.5 * (-math.log(0.6) - math.log(0.25)))


def test_bootstrap_interval_of_a_constant_and_by_groups() -> None:
    lo, hi = ev.bootstrap_interval(np.full(10, 0.3), [str(i) for i in range(10)], 200, 1)
    assert lo == pytest.approx(0.3) and hi == pytest.approx(0.3)
    diff = np.array([1.0, 1.0, -1.0, -1.0])
    lo, hi = ev.bootstrap_interval(diff, ["a", "a", "b", "b"], 2000, 1)
    assert lo == pytest.approx(-1.0) and hi == pytest.approx(1.0)  # two houses, all or none


def test_lm_table_follows_the_service_steps() -> None:
    rng = np.random.default_rng(0)
    matrix = rng.normal(size=(7, 7)).tolist()
    free = rng.normal(size=7).tolist()
    c = ev.Candidate("connected", True, True, 0.55)
    table = ev.lm_table((matrix, free), c)
    pooled = equations.symmetric_adjacency(
        [equations.adjacency_scores(row, free, 0.55) for row in matrix]
    )
    k = DEFAULT_ROOMS.index("kitchen")
    expected = ev.restricted(equations.softmax(pooled[k]), DEFAULT_ROOMS)
    assert table["kitchen"] == pytest.approx(expected)
    one_way = ev.lm_table((matrix, free), ev.Candidate("connected", True, False, 0.55))
    assert one_way["kitchen"] != pytest.approx(expected)
    assert c.name == "connected debiased+sym k=0.55"
