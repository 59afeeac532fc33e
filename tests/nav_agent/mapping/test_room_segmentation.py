"""Rooms on the agent's map: regions split at doorways, grown back over the free space."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from nav_agent.config import AgentConfig, ConfigError, MapConfig, RoomSegmentationConfig
from nav_agent.contracts import SensorSpec
from nav_agent.mapping import AgentPose, SemanticMap
from nav_agent.mapping.room_segmentation import (
    coarse_grid,
    distance_to_blocked,
    grow_regions,
    map_free_space,
    open_free_space,
    renumber,
    room_seeds,
    segment_explored_rooms,
    segment_map_rooms,
    segment_rooms,
)

RES = 0.05
CFG = RoomSegmentationConfig()
FINE = dataclasses.replace(CFG, downsample=1)  # the map's own cells


def two_rooms(door_m: float = 0.9) -> tuple[np.ndarray, np.ndarray]:
    """Two 4 m x 4 m rooms side by side, a 10 cm wall between them with a door of `door_m`
    in its middle; the free grid and the true room of each cell (1 left, 2 right)."""
    free = np.zeros((90, 170), dtype=bool)
    free[5:85, 5:85] = True
    free[5:85, 87:167] = True
    half = round(door_m / RES / 2)
    free[45 - half : 45 + half, 85:87] = True  # the doorway through the wall
    truth = np.zeros(free.shape, dtype=np.int32)
    truth[:, :86] = 1
    truth[:, 86:] = 2
    return free, truth * free


def region_of(labels: np.ndarray, truth: np.ndarray, room: int) -> tuple[int, float]:
    """The region covering most of a true room, and its IoU with the room."""
    ids, counts = np.unique(labels[truth == room], return_counts=True)
    best = int(ids[np.argmax(counts)])
    inter = np.sum((labels == best) & (truth == room))
    union = np.sum((labels == best) | (truth == room))
    return best, float(inter / union)


def test_a_doorway_separates_two_rooms():
    free, truth = two_rooms()
    seg = segment_rooms(free, CFG, RES)
    assert seg.count == 2
    left, iou_left = region_of(seg.labels, truth, 1)
    right, iou_right = region_of(seg.labels, truth, 2)
    assert left != right
    assert iou_left > 0.95 and iou_right > 0.95
    assert np.all(seg.labels[~free] == 0)
    assert seg.region_areas_m2(RES) == pytest.approx([16.0, 16.0], rel=0.05)


def test_a_wide_opening_does_not_separate():
    # the wall is gone over 3 m of its 4 m: one room
    free, _ = two_rooms(door_m=3.0)
    assert segment_rooms(free, CFG, RES).count == 1


def test_a_corridor_between_rooms_is_cut_at_its_narrow_ends():
    free = np.zeros((60, 220), dtype=bool)
    free[5:55, 5:75] = True  # room A, 2.5 m x 3.5 m
    free[25:35, 75:145] = True  # a 0.5 m wide, 3.5 m long passage
    free[5:55, 145:215] = True  # room B
    seg = segment_rooms(free, CFG, RES)
    a, b = seg.labels[30, 40], seg.labels[30, 180]
    assert a > 0 and b > 0 and a != b
    # the passage joins one of the rooms or its own region, never both rooms at once
    assert set(np.unique(seg.labels[free])) >= {a, b}


def test_the_erosion_rule_seeds_rooms_and_drops_small_pockets():
    free, _ = two_rooms()
    dist_m = distance_to_blocked(free) * RES
    seeds = room_seeds(dist_m, CFG, RES * RES)
    assert len(np.unique(seeds[seeds > 0])) == 2
    # a maximum above both rooms together seeds them as one before the doorway closes (at
    # 0.45 m of erosion): 2 x (4 - 2r)^2 falls under 30 m2 at r = 0.1
    merged = dataclasses.replace(CFG, room_min_area_m2=20.0, room_max_area_m2=30.0)
    assert np.unique(room_seeds(dist_m, merged, RES * RES)).tolist() == [0, 1]
    # a minimum above every eroded area: no seed at all (each room is 4 m2 at the deepest)
    none = dataclasses.replace(CFG, room_min_area_m2=20.0, room_max_area_m2=20.0)
    assert not room_seeds(dist_m, none, RES * RES).any()


def test_unseeded_free_components_become_regions_from_the_minimum_area():
    free = np.zeros((60, 60), dtype=bool)
    free[2:42, 2:42] = True  # a 2 m x 2 m room
    free[50:58, 2:30] = True  # a 0.4 m wide strip of 0.56 m2: never a seed, apart
    seg = segment_rooms(free, CFG, RES)
    assert seg.count == 2 and seg.labels[54, 10] > 0
    dropped = segment_rooms(free, dataclasses.replace(CFG, min_region_area_m2=1.0), RES)
    assert dropped.count == 1 and dropped.labels[54, 10] == 0


def test_growth_stays_on_free_cells_and_reaches_only_connected_ones():
    free = np.zeros((20, 40), dtype=bool)
    free[2:18, 2:18] = True
    free[2:18, 22:38] = True  # apart from the first
    seeds = np.zeros(free.shape, dtype=np.int32)
    seeds[10, 10] = 3
    grown = grow_regions(free, seeds)
    assert np.all(grown[2:18, 2:18] == 3)
    assert np.all(grown[:, 20:] == 0)


def test_opening_drops_slivers_and_keeps_rooms():
    free = np.zeros((40, 60), dtype=bool)
    free[5:35, 5:35] = True
    free[18:20, 35:58] = True  # a 10 cm sliver
    opened = open_free_space(free, 3.0)
    assert not opened[18:20, 40:58].any()
    assert opened[10:30, 10:30].all()


def test_renumber_orders_by_first_cell():
    labels = np.array([[0, 7, 7], [3, 3, 0], [9, 0, 0]])
    out, n = renumber(labels)
    assert n == 3
    assert out.tolist() == [[0, 1, 1], [2, 2, 0], [3, 0, 0]]


def half_seen_room(walls_at_neck: bool) -> tuple[np.ndarray, np.ndarray]:
    """Two 3 m x 3 m explored free areas joined by an explored 0.6 m x 0.5 m neck; around the
    neck either walls (a doorway between two rooms) or unexplored cells (one room, seen in
    part: the agent saw a strip of its middle). Free and explored grids."""
    free = np.zeros((80, 150), dtype=bool)
    free[10:70, 10:70] = True
    free[10:70, 80:140] = True
    free[34:46, 70:80] = True  # the neck
    explored = np.zeros(free.shape, dtype=bool)
    explored[5:75, 5:145] = True  # walls around both areas are seen
    if not walls_at_neck:
        explored[10:34, 70:80] = False  # beside the neck: not seen yet
        explored[46:70, 70:80] = False
    return free, explored


@pytest.mark.parametrize("config", [CFG, FINE], ids=["default", "map-cells"])
def test_the_edge_of_what_was_seen_does_not_cut_a_room(config):
    free, explored = half_seen_room(walls_at_neck=False)
    assert segment_rooms(free, CFG, RES).count == 2  # a neck is a doorway to the plain rule
    seg = segment_explored_rooms(free, explored, config, RES)
    assert seg.count == 1 and np.all(seg.labels[free] == 1) and np.all(seg.labels[~free] == 0)
    off = dataclasses.replace(FINE, unknown_margin_m=0.0)
    assert np.array_equal(
        segment_explored_rooms(free, explored, off, RES).labels,
        segment_rooms(free, CFG, RES).labels,
    )


def test_a_doorway_between_seen_walls_still_separates():
    free, explored = half_seen_room(walls_at_neck=True)
    seg = segment_explored_rooms(free, explored, CFG, RES)
    assert seg.count == 2 and seg.labels[40, 40] != seg.labels[40, 110]
    assert np.all(seg.labels[~free] == 0)


def test_regions_mostly_in_the_unexplored_are_dropped_and_regrown():
    # a 3 m x 3 m room, all its walls seen, with a 0.4 m lip through its right wall and nothing
    # seen past it: the possibly free floor past the lip seeds its own region, which holds only
    # a few of the lip's explored cells; it is dropped and the lip joins the room
    free = np.zeros((80, 120), dtype=bool)
    free[10:70, 10:70] = True
    free[36:44, 70:76] = True
    explored = np.zeros(free.shape, dtype=bool)
    explored[5:75, 5:76] = True
    kept = segment_explored_rooms(
        free, explored, dataclasses.replace(FINE, min_region_area_m2=0), RES
    )
    assert kept.count == 2 and 0 < np.sum(kept.labels == 2) < 40  # the lip's far end
    seg = segment_explored_rooms(free, explored, FINE, RES)
    assert seg.count == 1 and np.all(seg.labels[free] == 1)


def test_coarse_cells_are_set_when_all_or_when_any_of_their_cells_are():
    mask = np.zeros((5, 5), dtype=bool)
    mask[0:2, 0:2] = True  # one whole block
    mask[2, 2] = True  # one cell of a block
    mask[4, 4] = True  # in the padded last block
    every = coarse_grid(mask, 2, every=True)
    anyone = coarse_grid(mask, 2, every=False)
    assert every.shape == anyone.shape == (3, 3)
    assert every.tolist() == [[True, False, False], [False, False, False], [False, False, False]]
    assert anyone[0, 0] and anyone[1, 1] and anyone[2, 2] and anyone.sum() == 3


@pytest.mark.parametrize("walls_at_neck", [False, True])
def test_a_coarser_grid_keeps_the_rooms_and_labels_every_connected_free_cell(walls_at_neck):
    free, explored = half_seen_room(walls_at_neck)
    free[20:30, 70] = True  # a 5 cm sliver along room A's side: no coarse cell is free there
    explored[20:30, 70] = True
    fine = segment_explored_rooms(free, explored, FINE, RES)
    coarse = segment_explored_rooms(free, explored, dataclasses.replace(CFG, downsample=2), RES)
    assert coarse.count == fine.count == (2 if walls_at_neck else 1)
    assert np.all(coarse.labels[~free] == 0)
    assert np.all(coarse.labels[10:70, 10:70] == coarse.labels[40, 40])
    assert np.all(coarse.labels[10:70, 80:140] == coarse.labels[40, 110])
    assert np.all(coarse.labels[free] > 0)  # the neck and the sliver joined a region


def test_a_thin_wall_survives_the_coarser_grid():
    free, truth = two_rooms()  # a 10 cm wall: no coarse cell across it is free
    seg = segment_explored_rooms(free, np.ones(free.shape, dtype=bool), CFG, RES)
    assert CFG.downsample == 2 and seg.count == 2
    assert region_of(seg.labels, truth, 1)[1] > 0.9 and region_of(seg.labels, truth, 2)[1] > 0.9


def test_room_config_is_validated_by_name():
    with pytest.raises(ConfigError, match=r"rooms\.room_max_area_m2"):
        AgentConfig.from_dict({"rooms": {"room_min_area_m2": 6.0, "room_max_area_m2": 2.0}})
    with pytest.raises(ConfigError, match=r"rooms\.erosion_step_m"):
        AgentConfig.from_dict({"rooms": {"erosion_step_m": 0.0}})
    with pytest.raises(ConfigError, match=r"rooms\.free_opening_m"):
        AgentConfig.from_dict({"rooms": {"free_opening_m": -0.1}})
    with pytest.raises(ConfigError, match=r"rooms\.downsample"):
        AgentConfig.from_dict({"rooms": {"downsample": 0}})
    with pytest.raises(ConfigError, match=r"rooms\.unknown_margin_m"):
        AgentConfig.from_dict({"rooms": {"unknown_margin_m": -1.0}})
    assert AgentConfig.from_dict({"rooms": {"room_max_area_m2": 8}}).rooms.room_max_area_m2 == 8.0


def test_the_agent_map_is_segmented_in_its_explored_box():
    smap = SemanticMap(MapConfig(map_size_m=12.0), SensorSpec(width=160, height=120), 5)
    assert map_free_space(smap) is None and segment_map_rooms(smap, CFG) is None
    depth = np.full((120, 160, 1), 3.0, dtype=np.float32)  # a wall 3 m ahead, floor below
    smap.update(depth, None, AgentPose(0.0, 0.0, 0.0))
    window, free = map_free_space(smap)  # type: ignore[misc]
    assert window == smap.bbox and free.any()
    assert not (free & smap.obstacle_mask(window)).any()
    seg = segment_map_rooms(smap, CFG)
    assert seg is not None and seg.window == window and seg.labels.shape == free.shape
    assert seg.count >= 1 and np.all(seg.labels[~free] == 0)
