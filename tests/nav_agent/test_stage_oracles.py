"""The stage oracles' side of a decision: oracle-map-rooms' true segmentation (the room polygons
the client names for each free cell become the regions), and what each stage oracle's room
context carries (beyond points, region sample points, whose graph)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from nav_agent.agent.decisions import FrontierDecider
from nav_agent.config import FrontierConfig, MapConfig, PolicyConfig, RoomSegmentationConfig
from nav_agent.contracts import SensorSpec
from nav_agent.frontiers import Frontier
from nav_agent.mapping import AgentPose, SemanticMap
from nav_agent.mapping.room_graph import map_room_graph
from nav_agent.policies import FrontierSelector
from nav_agent.reasoner_client import ReasonerResponseError
from nav_agent.stage_oracles import true_room_graph, true_segmentation

NAMES = ["none", "bed", "sofa", "toilet"]
MAP_NAMES = [*NAMES, "d", "e"]  # the 5 channels of the decision test's map
WINDOW = (100, 190, 200, 370)  # rows 100-190, columns 200-370 of the agent's map


class FakeMap:
    """Two 4 m rooms joined by a door (free cells), everything explored, a bed by the left
    room's wall; the attributes `map_free_space` and `true_room_graph` read."""

    config = MapConfig()
    bbox = WINDOW

    def __init__(self) -> None:
        free = np.zeros((90, 170), dtype=bool)
        free[5:85, 5:85] = True
        free[5:85, 87:167] = True
        free[36:54, 85:87] = True
        self.free = free
        self.category_channels = np.zeros((3, 400, 400), dtype=np.uint8)
        self.category_channels[0, 110:130, 200:205] = 1  # a bed (id 1), left room's wall

    def explored_mask(self, window: tuple[int, int, int, int]) -> np.ndarray:
        assert window == WINDOW
        return np.ones(self.free.shape, dtype=bool)

    def obstacle_mask(self, window: tuple[int, int, int, int], with_blocked: bool) -> np.ndarray:
        return ~self.free

    def to_metres(self, rows: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return rows * 1.0, cols * 1.0  # map cells as they are, to read the fake's answer


class FakeTruth:
    """Polygon 7 left of map column 285, polygon 3 right of 286, the door strip in none."""

    def __init__(self, short: bool = False) -> None:
        self.short = short

    def cell_rooms(self, body: dict[str, Any]) -> dict[str, Any]:
        cols = np.asarray(body["points_m"])[:, 1]
        ids = np.where(cols < 285, 7, np.where(cols > 286, 3, -1))
        return {"room_ids": ids[:-1] if self.short else ids}


def test_the_polygons_become_the_regions_of_the_room_graph():
    seg = true_segmentation(FakeTruth(), FakeMap())  # type: ignore[arg-type]
    assert seg is not None and seg.count == 2 and seg.window == WINDOW
    assert seg.labels[45, 40] == 1 and seg.labels[45, 120] == 2  # first seen: polygon 7
    assert seg.labels[45, 85] == 0 and seg.labels[0, 0] == 0  # the door strip, a wall
    graph = true_room_graph(FakeTruth(), FakeMap(), NAMES)  # type: ignore[arg-type]
    assert graph is not None and [r.id for r in graph.regions] == [1, 2]
    assert graph.region(1).objects == ("bed",) and graph.region(2).objects == ()
    assert graph.region(1).area_m2 == pytest.approx(80 * 80 * 0.05**2)


def test_a_client_without_cell_rooms_or_with_a_short_answer_is_an_error():
    with pytest.raises(ReasonerResponseError, match="cell_rooms"):
        true_segmentation(object(), FakeMap())  # type: ignore[arg-type]
    with pytest.raises(ReasonerResponseError, match="ids for"):
        true_segmentation(FakeTruth(short=True), FakeMap())  # type: ignore[arg-type]


class TwoPolygons:
    """Free cells to the agent's left in polygon 4, the others in polygon 2; region_rooms and
    room_beyond are not asked by the room context."""

    def cell_rooms(self, body: dict[str, Any]) -> dict[str, Any]:
        left = np.asarray(body["points_m"])[:, 1]
        return {"room_ids": np.where(left > 0, 4, 2)}


@pytest.mark.parametrize(
    ("policy", "beyond", "points", "graph_from_truth"),
    [
        ("hro-rooms", False, False, False),
        ("oracle-region-rooms", False, True, False),
        ("oracle-openings", True, True, False),
        ("oracle-map-rooms", True, True, True),
        ("oracle-segmentation", False, False, True),
    ],
)
def test_each_stage_oracle_gets_what_it_asks_the_truth_with(
    policy, beyond, points, graph_from_truth
):
    smap = SemanticMap(MapConfig(map_size_m=12.0), SensorSpec(width=160, height=120), 5)
    smap.update(np.full((120, 160, 1), 3.0, dtype=np.float32), None, AgentPose(0.0, 0.0, 0.0))
    selector = FrontierSelector(PolicyConfig(name=policy), FrontierConfig(), TwoPolygons())
    decider = FrontierDecider(smap, None, None, selector, FrontierConfig(), MAP_NAMES)  # type: ignore[arg-type]
    agent = smap.pose_cell(AgentPose(0.0, 0.0, 0.0))
    frontier = Frontier(cells=np.array([agent]), point=agent, area=10, distance_m=1.0)
    context = decider.room_context([frontier], agent)
    assert context.graph is not None and context.error is None
    assert (frontier.beyond_m is not None) == beyond
    if not points:
        assert context.region_points_m is None
    else:
        assert context.region_points_m is not None
        assert set(context.region_points_m) == {r.id for r in context.graph.regions}
    own = map_room_graph(smap, RoomSegmentationConfig(), MAP_NAMES)
    assert own is not None
    assert len(own.regions) != 2  # the agent's segmentation differs from the truth here
    expected = 2 if graph_from_truth else len(own.regions)
    assert len(context.graph.regions) == expected
    assert graph_from_truth or np.array_equal(context.graph.labels, own.labels)
