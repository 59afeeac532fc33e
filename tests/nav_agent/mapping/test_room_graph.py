"""The room graph: regions, their doorways, their objects and their frontier share."""

from __future__ import annotations

import numpy as np
import pytest

from nav_agent.config import MapConfig, RoomSegmentationConfig
from nav_agent.contracts import SensorSpec
from nav_agent.mapping import AgentPose, SemanticMap
from nav_agent.mapping.room_graph import build_room_graph, connections, map_room_graph, object_owner
from nav_agent.mapping.room_segmentation import RoomSegmentation, segment_rooms

RES = 0.05
NAMES = ["none", "bed", "sofa", "toilet"]


def two_rooms() -> np.ndarray:
    """Two 4 m x 4 m rooms, a 10 cm wall with a 0.9 m door between them (as the
    segmentation tests)."""
    free = np.zeros((90, 170), dtype=bool)
    free[5:85, 5:85] = True
    free[5:85, 87:167] = True
    free[36:54, 85:87] = True
    return free


def graph_of_two_rooms(open_right: bool = False):
    free = two_rooms()
    seg = segment_rooms(free, RoomSegmentationConfig(), RES)
    seg = RoomSegmentation(seg.labels, seg.count, window=(100, 190, 200, 370))
    explored = np.ones(free.shape, dtype=bool)
    if open_right:
        explored[:, 167:] = False  # past the right room's far side: unknown
    channels = np.zeros((3, *free.shape), dtype=np.uint8)
    channels[0, 10:30, 0:5] = 1  # a bed (id 1) in the left wall's obstacle cells
    channels[2, 60:64, 160:170] = 1  # a toilet (id 3) at the right room's far side
    channels[1, 60:62, 100:104] = 1  # a sofa (id 2) on free cells of the right room
    return seg, build_room_graph(seg, explored, channels, NAMES, RES)


def test_regions_objects_and_the_doorway():
    _, graph = graph_of_two_rooms()
    assert [r.id for r in graph.regions] == [1, 2]
    left, right = graph.region(1), graph.region(2)
    assert left.area_m2 == pytest.approx(16.0, rel=0.06)
    assert left.objects == ("bed",) and left.object_cells == (100,)
    assert right.objects == ("toilet", "sofa") and right.object_cells == (40, 8)
    (door,) = graph.connections
    assert (door.a, door.b) == (1, 2) and graph.neighbours(1) == [2]
    # the doorway cells lie in the door (map cells: offset 100 rows, 200 columns)
    rows, cols = door.cells[:, 0] - 100, door.cells[:, 1] - 200
    assert rows.min() >= 36 and rows.max() < 54 and door.width_cells <= 18
    assert np.all(np.abs(cols - 86) <= 45)
    assert graph.region_at((100 + 45, 200 + 40)) == 1 and graph.region_at((0, 0)) == 0
    with pytest.raises(KeyError, match="no region 5"):
        graph.region(5)


def test_frontier_share_counts_boundary_cells_next_to_unknown():
    _, closed = graph_of_two_rooms()
    assert closed.region(2).frontier_share == 0.0
    _, opened = graph_of_two_rooms(open_right=True)
    share = opened.region(2).frontier_share
    assert opened.region(1).frontier_share == 0.0
    # one of the right room's four 4 m sides touches the unknown: about a quarter
    assert 0.15 < share < 0.35


def test_object_reach_and_connection_helpers():
    labels = np.zeros((5, 12), dtype=np.int32)
    labels[:, 0:3] = 1
    labels[:, 3:6] = 2
    owner = object_owner(labels, 2.0)
    assert owner[0, 7] == 2 and owner[0, 8] == 0  # 2 cells from region 2, then 3
    (c,) = connections(labels, (10, 20))
    assert (c.a, c.b) == (1, 2) and c.cells.shape == (10, 2)
    assert set(c.cells[:, 1].tolist()) == {22, 23}
    assert object_owner(np.zeros((3, 3), dtype=np.int32), 5.0).max() == 0


def test_layers_must_match_the_window():
    seg, _ = graph_of_two_rooms()
    with pytest.raises(ValueError, match="do not match"):
        build_room_graph(seg, np.ones((3, 3), bool), np.zeros((3, 3, 3), np.uint8), NAMES, RES)


def test_graph_of_the_agents_map():
    smap = SemanticMap(MapConfig(map_size_m=12.0), SensorSpec(width=160, height=120), 5)
    names = ["none", "a", "b", "c", "d", "e"]
    assert map_room_graph(smap, RoomSegmentationConfig(), names) is None
    depth = np.full((120, 160, 1), 3.0, dtype=np.float32)
    smap.update(depth, None, AgentPose(0.0, 0.0, 0.0))
    graph = map_room_graph(smap, RoomSegmentationConfig(), names)
    assert graph is not None and len(graph.regions) >= 1
    assert graph.origin == (smap.bbox[0], smap.bbox[2])  # type: ignore[index]
    # the agent stands in a region that is open to the unknown (a fresh map)
    here = graph.region_at(smap.pose_cell(AgentPose(0.0, 0.0, 0.0)))
    assert here > 0 and graph.region(here).frontier_share > 0
