"""P(room beyond) per frontier: the look-ahead equation, the explored-type discount, the
outward direction and the estimator over a room graph (fake reasoner clients)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from cue_rooms import ROOMS, cue_distributions

from nav_agent.mapping.frontier_rooms import (
    P_NEW_IF_NARROW,
    P_NEW_IF_WIDE,
    FrontierRoom,
    new_room_probability,
)
from nav_agent.mapping.room_graph import Region, RoomGraph
from nav_agent.reasoner_client import ReasonerResponseError, ReasonerUnavailable
from nav_agent.region_rooms import RegionRoomClassifier, RoomBelief
from nav_agent.room_beyond import (
    BEYOND_M,
    RoomBeyondEstimator,
    adjacency_matrix,
    beyond_cells,
    expected_value,
    explored_room_types,
    mixed_beyond,
    outward_direction,
    room_beyond,
    target_values,
)

# P_adj(column | row): from a bedroom mostly a bathroom, from a kitchen mostly a bedroom
ADJ = [[0.1, 0.2, 0.7], [0.6, 0.2, 0.2], [0.5, 0.3, 0.2]]


class FakeReasoner:
    """/room-distribution (0.8 on the first cue object's room) and /room-adjacency (ADJ, its
    rooms in reverse order to check the reordering)."""

    def __init__(self, adjacency_fails: bool = False) -> None:
        self.adjacency_bodies: list[dict[str, Any]] = []
        self.adjacency_fails = adjacency_fails

    def room_distribution(self, body: dict[str, Any]) -> dict[str, Any]:
        return {"rooms": ROOMS, "distributions": cue_distributions(body["frontiers"])}

    def room_adjacency(self, body: dict[str, Any]) -> dict[str, Any]:
        self.adjacency_bodies.append(body)
        if self.adjacency_fails:
            raise ReasonerUnavailable("down")
        rev = ROOMS[::-1]
        dists = [[ADJ[ROOMS.index(a)][ROOMS.index(b)] for b in rev] for a in body["from_rooms"]]
        return {"rooms": rev, "distributions": dists, "model": "fake", "scoring": "fake"}


def region(rid: int, centroid: tuple[int, int], objects: tuple[str, ...], share: float) -> Region:
    return Region(rid, 4.0, centroid, objects, tuple(10 for _ in objects), 100, round(100 * share))


def three_regions() -> RoomGraph:
    """Regions 1 (bed, open), 2 (fridge, closed), 3 (no objects) side by side."""
    labels = np.zeros((10, 30), dtype=np.int32)
    labels[:, :10], labels[:, 10:20], labels[:, 20:] = 1, 2, 3
    regions = (
        region(1, (5, 5), ("bed",), 0.5),
        region(2, (5, 15), ("fridge",), 0.0),
        region(3, (5, 25), (), 0.5),
    )
    return RoomGraph(regions, (), labels, (0, 0))


def test_the_look_ahead_equation_mixes_the_adjacency_rows_by_the_region_belief():
    p = [0.5, 0.5, 0.0]
    out = room_beyond(p, np.array(ADJ))
    assert out == pytest.approx([0.35, 0.2, 0.45])  # 0.5 * row 0 + 0.5 * row 1
    assert room_beyond([1.0, 0, 0], np.array(ADJ)) == pytest.approx(ADJ[0])
    unnormalised = room_beyond([2.0, 0, 0], 2 * np.array(ADJ))
    assert unnormalised.sum() == pytest.approx(1.0)
    with pytest.raises(ValueError, match="does not match"):
        room_beyond([1.0, 0.0], np.array(ADJ))


def test_values_count_target_rooms_and_discount_explored_types():
    v = target_values(ROOMS, ["bedroom", "bathroom"], {"bathroom"}, 0.5)
    assert v == pytest.approx([1.0, 0.0, 0.5])
    assert expected_value([0.2, 0.5, 0.3], v) == pytest.approx(0.2 + 0.15)
    graph = three_regions()
    beliefs = {
        1: RoomBelief(tuple(ROOMS), (0.8, 0.1, 0.1), True, ("bed",)),
        2: RoomBelief(tuple(ROOMS), (0.1, 0.8, 0.1), True, ("fridge",)),
        3: RoomBelief(tuple(ROOMS), (0.1, 0.1, 0.8), False, ()),
    }
    # only region 2 is closed (share 0) and has objects; region 3 has none
    assert explored_room_types(graph, beliefs, 0.05) == {"kitchen"}
    assert explored_room_types(graph, beliefs, 0.5) == {"bedroom", "kitchen"}


def test_adjacency_answers_are_reordered_and_checked():
    fake = FakeReasoner()
    body = {"from_rooms": ROOMS, "rooms": ROOMS}
    assert adjacency_matrix(fake.room_adjacency(body), ROOMS) == pytest.approx(np.array(ADJ))
    with pytest.raises(ReasonerResponseError, match="distributions"):
        adjacency_matrix({"rooms": ROOMS, "distributions": [[1, 0, 0]]}, ROOMS)
    with pytest.raises(ReasonerResponseError, match="asked"):
        adjacency_matrix({"rooms": ["a", "b", "c"], "distributions": ADJ}, ROOMS)
    bad = [[0.5, -0.1, 0.6], *ADJ[1:]]
    with pytest.raises(ReasonerResponseError, match=">= 0"):
        adjacency_matrix({"rooms": ROOMS, "distributions": bad}, ROOMS)


def test_the_area_beyond_lies_away_from_the_explored_side():
    explored = np.zeros((200, 200), dtype=bool)
    explored[:, :100] = True  # explored on the left: unknown to the right
    d = outward_direction(explored, (100, 99), 20)
    assert d[1] > 0.99 and abs(d[0]) < 1e-6
    cells = beyond_cells(explored, (100, 99), 0.05)
    assert cells.shape == (len(BEYOND_M), 2)
    assert cells[:, 1] == pytest.approx(99 + np.array(BEYOND_M) / 0.05)
    assert outward_direction(np.ones((50, 50), dtype=bool), (25, 25), 5) is None
    # at the array's edge, outside counts as unexplored
    edge = outward_direction(np.ones((50, 50), dtype=bool), (0, 25), 5)
    assert edge[0] < -0.9


def calls() -> list[FrontierRoom]:
    return [
        FrontierRoom(1, "same-room", 3.0),  # continues the bedroom
        FrontierRoom(1, "new-room", 0.9),  # a door out of the bedroom
        FrontierRoom(0, "new-room", 0.0),  # borders no region: from the agent's (kitchen)
        FrontierRoom(3, "same-room", 3.0),  # a region without objects
    ]


def test_the_estimator_uses_the_region_the_adjacency_and_the_agents_region():
    fake = FakeReasoner()
    est = RoomBeyondEstimator(RegionRoomClassifier(fake), fake)
    out = est.estimate(three_regions(), calls(), agent_cell=(5, 15))
    assert out[0].probs == pytest.approx([0.8, 0.1, 0.1]) and out[0].source == "same-room"
    assert out[1].probs == pytest.approx(room_beyond([0.8, 0.1, 0.1], np.array(ADJ)))
    assert out[1].source == "new-room" and out[1].evidence
    assert out[2].probs == pytest.approx(room_beyond([0.1, 0.8, 0.1], np.array(ADJ)))
    assert out[2].source == "agent-region"
    assert out[3].probs == pytest.approx([1 / 3] * 3) and not out[3].evidence
    assert fake.adjacency_bodies == [
        {"from_rooms": ROOMS, "rooms": ROOMS, "seen_rooms": ["bedroom", "kitchen"]}
    ]
    est.estimate(three_regions(), calls(), agent_cell=(5, 15))
    assert len(fake.adjacency_bodies) == 1  # cached for the same seen rooms
    # the agent outside every region: a frontier bordering none is uniform
    lost = est.estimate(three_regions(), [FrontierRoom(0, "new-room", 0.0)], (50, 50))
    assert lost[0].source == "uniform" and not lost[0].evidence


def test_the_adjacency_is_asked_only_for_a_new_room_and_its_failure_raises():
    fake = FakeReasoner(adjacency_fails=True)
    est = RoomBeyondEstimator(RegionRoomClassifier(fake), fake)
    same = est.estimate(three_regions(), [FrontierRoom(1, "same-room", 3.0)], (5, 5))
    assert same[0].probs == pytest.approx([0.8, 0.1, 0.1]) and not fake.adjacency_bodies
    with pytest.raises(ReasonerUnavailable):
        est.estimate(three_regions(), calls(), (5, 5))
    none = RoomBeyondEstimator(RegionRoomClassifier(fake), None)
    with pytest.raises(ReasonerResponseError, match="room_adjacency"):
        none.estimate(three_regions(), calls(), (5, 5))


def test_a_failing_region_classifier_raises():
    class Down(FakeReasoner):
        def room_distribution(self, body: dict[str, Any]) -> dict[str, Any]:
            raise ReasonerUnavailable("down")

    est = RoomBeyondEstimator(RegionRoomClassifier(Down()), None)
    with pytest.raises(ReasonerResponseError, match="classifier failed"):
        est.estimate(three_regions(), calls(), (5, 5))


def test_the_calibrated_call_mixes_the_region_and_the_look_ahead_by_the_calls_odds():
    assert 0.0 < P_NEW_IF_WIDE < P_NEW_IF_NARROW < 1.0  # a weak call: neither is certain
    assert new_room_probability(FrontierRoom(1, "new-room", 0.9)) == P_NEW_IF_NARROW
    assert new_room_probability(FrontierRoom(1, "same-room", 3.0)) == P_NEW_IF_WIDE
    assert new_room_probability(FrontierRoom(0, "new-room", 0.0)) == 1.0
    own, adj = [0.8, 0.1, 0.1], np.array(ADJ)
    look = room_beyond(own, adj)
    assert mixed_beyond(own, adj, 0.25) == pytest.approx(0.75 * np.array(own) + 0.25 * look)
    assert mixed_beyond(own, adj, 0.0) == pytest.approx(own)
    assert mixed_beyond(own, adj, 1.0) == pytest.approx(look)
    told = FrontierRoom(1, "same-room", 3.0, p_new=1.0)  # a stage oracle's told call wins
    assert new_room_probability(told) == 1.0
    with pytest.raises(ValueError, match="p_new"):
        mixed_beyond(own, adj, 1.5)
    fake = FakeReasoner()
    est = RoomBeyondEstimator(RegionRoomClassifier(fake), fake)
    out = est.estimate(three_regions(), calls(), agent_cell=(5, 15), calibrated=True)
    assert out[0].source == out[1].source == "mixed" and out[0].evidence
    assert out[0].probs == pytest.approx(mixed_beyond(own, adj, P_NEW_IF_WIDE))
    assert out[1].probs == pytest.approx(mixed_beyond(own, adj, P_NEW_IF_NARROW))
    # without a region the frontier is looked past from the agent's, as without calibration
    assert out[2].source == "agent-region"
    assert out[2].probs == pytest.approx(room_beyond([0.1, 0.8, 0.1], adj))
    assert out[3].probs == pytest.approx(mixed_beyond([1 / 3] * 3, adj, P_NEW_IF_WIDE))
    assert not out[3].evidence  # a region without objects stays without evidence
