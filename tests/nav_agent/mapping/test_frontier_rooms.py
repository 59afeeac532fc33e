"""Same room or new room past a frontier: doorways and narrow passages vs open sides."""

from __future__ import annotations

import numpy as np
import pytest

from nav_agent.config import FrontierConfig, RoomSegmentationConfig
from nav_agent.frontiers import extract_frontiers
from nav_agent.mapping.frontier_rooms import frontier_rooms
from nav_agent.mapping.room_graph import build_room_graph
from nav_agent.mapping.room_segmentation import segment_rooms

RES = 0.05


def explored_left_room(door_m: float, half_seen: bool):
    """Walls of two 4 m rooms with a door of `door_m` between them. Explored: the left room
    and the first 0.3 m past the door; with `half_seen` only the left room's left half."""
    walls = np.zeros((90, 175), dtype=bool)
    walls[0:5, :] = walls[85:, :] = True
    walls[:, 0:5] = walls[:, 170:] = True
    walls[:, 85:87] = True
    half = round(door_m / RES / 2)
    walls[45 - half : 45 + half, 85:87] = False
    explored = np.zeros(walls.shape, dtype=bool)
    if half_seen:
        explored[:, :45] = True
    else:
        explored[:, :93] = True
        explored[:, 87:93] &= np.abs(np.arange(90) - 45)[:, None] < half + 4
    free = explored & ~walls
    seg = segment_rooms(free, RoomSegmentationConfig(), RES)
    channels = np.zeros((1, *walls.shape), dtype=np.uint8)
    graph = build_room_graph(seg, explored, channels, ["none", "x"], RES)
    fronts = extract_frontiers(explored, walls, FrontierConfig(), RES)
    return graph, walls, fronts


def test_a_frontier_in_a_doorway_opens_a_new_room():
    graph, walls, fronts = explored_left_room(0.9, half_seen=False)
    assert fronts
    calls = frontier_rooms(graph, walls, [f.cells for f in fronts], RES)
    big = max(range(len(fronts)), key=lambda i: fronts[i].area)
    assert calls[big].opening == "new-room"
    assert calls[big].width_m == pytest.approx(0.9, abs=0.25)
    assert calls[big].region > 0


def test_the_open_side_of_a_half_seen_room_continues_it():
    graph, walls, fronts = explored_left_room(0.9, half_seen=True)
    calls = frontier_rooms(graph, walls, [f.cells for f in fronts], RES)
    big = max(range(len(fronts)), key=lambda i: fronts[i].area)
    assert calls[big].opening == "same-room" and calls[big].width_m > 2.0
    assert calls[big].region == graph.region_at((45, 20))
    # a wider passage threshold turns it into a new room
    wide = frontier_rooms(graph, walls, [fronts[big].cells], RES, passage_width_m=10.0)
    assert wide[0].opening == "new-room"


def test_frontiers_away_from_every_region_and_bad_input():
    graph, walls, _ = explored_left_room(0.9, half_seen=True)
    far = np.array([[45, 150], [46, 150]])  # in the unexplored right room
    (call,) = frontier_rooms(graph, walls, [far], RES)
    assert call.region == 0 and call.opening == "new-room"
    with pytest.raises(ValueError, match="do not match"):
        frontier_rooms(graph, walls[:10], [far], RES)
    with pytest.raises(ValueError, match="passage_width_m"):
        frontier_rooms(graph, walls, [far], RES, passage_width_m=0.0)
