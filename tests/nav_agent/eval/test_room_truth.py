"""True rooms from the polygons and the IoU matching of the room segmentation."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from nav_agent.eval.room_truth import (
    NoRoomPolygons,
    agent_cells_rooms,
    iou_matrix,
    match_rooms,
    room_grid,
)
from nav_agent.sim import Episode, Scene
from nav_agent.sim.geometry import GridFrame


def square(x0: float, z0: float, x1: float, z1: float) -> np.ndarray:
    return np.array([[x0, z0], [x1, z0], [x1, z1], [x0, z1]], dtype=float)


def house() -> Scene:
    """A bedroom at z in [-10, -4) and a kitchen at z in [-4, 4), x in [-5, 5), 5 cm grid."""
    rooms = [("Bedroom", square(-5, -10, 5, -4)), ("Kitchen", square(-5, -4, 5, 4))]
    frame = GridFrame(x0=-5.5, z0=-10.5, res=0.05, shape=(220, 300))
    geo = SimpleNamespace(frame=frame, navigable=np.ones(frame.shape, dtype=bool))
    return Scene("h", "procthor", "test", build=lambda: geo, rooms=rooms)  # type: ignore[arg-type,return-value]


def test_room_grid_rasterises_each_polygon():
    grid = room_grid(house())
    # cell (i, j) centre: x = -5.5 + 0.05 (i + 0.5), z = -10.5 + 0.05 (j + 0.5)
    assert grid[110, 50] == 1  # z = -7.975: bedroom
    assert grid[110, 200] == 2  # z = -0.475: kitchen
    assert grid[5, 50] == 0  # x = -5.225: outside
    assert (grid == 1).sum() == pytest.approx(200 * 120, rel=0.02)


def test_agent_cells_take_the_start_pose():
    scene = house()
    grid = room_grid(scene)
    # heading 0 looks along -z: forward 6 m from z = 0 is z = -6 (bedroom); back 2 m: kitchen
    ep = Episode("e", "h", goal=3, start_position=(0.0, 0.0, 0.0), start_heading=0.0)
    out = agent_cells_rooms(grid, scene, ep, np.array([6.0, -2.0]), np.array([0.0, 0.0]))
    assert out.tolist() == [1, 2]
    # heading pi/2: forward f -> x = -f; the bedroom is to the right (left = -6 -> z = -6)
    turned = Episode("e", "h", goal=3, start_position=(0.0, 0.0, 0.0), start_heading=np.pi / 2)
    out = agent_cells_rooms(grid, scene, turned, np.array([0.0, 0.0]), np.array([-6.0, 2.0]))
    assert out.tolist() == [1, 2]


def test_gibson_scenes_have_no_rooms():
    scene = Scene("g", "gibson", "test", build=lambda: None, rooms=None)  # type: ignore[arg-type,return-value]
    with pytest.raises(NoRoomPolygons, match="no room polygons"):
        room_grid(scene)


def test_iou_and_precision_recall():
    rooms = np.zeros((10, 10), dtype=np.int32)
    rooms[:, :5] = 1
    rooms[:, 5:] = 2
    regions = np.zeros_like(rooms)
    regions[:, :4] = 1  # 40 of room 1's 50 cells: IoU 0.8
    regions[:, 4:] = 2  # room 2's 50 cells + 10 of room 1: IoU 50 / 60
    evaluated = np.ones(rooms.shape, dtype=bool)
    iou = iou_matrix(regions, rooms, evaluated)
    assert iou[0, 0] == pytest.approx(0.8)
    assert iou[1, 1] == pytest.approx(50 / 60)
    assert iou[0, 1] == pytest.approx(10 / 100)
    m = match_rooms(regions, rooms, evaluated, min_room_cells=1)
    assert m.best_iou == pytest.approx((0.8, 50 / 60))
    assert (m.rooms, m.matched_rooms, m.regions, m.matched_regions) == (2, 2, 2, 2)
    # one region for both rooms: IoU 0.5 each, matched at the threshold; one region of two
    merged = match_rooms(np.ones_like(rooms), rooms, evaluated, min_room_cells=1)
    assert merged.best_iou == pytest.approx((0.5, 0.5))
    assert merged.recall == 1.0 and merged.precision == 1.0
    strict = match_rooms(np.ones_like(rooms), rooms, evaluated, 1, threshold=0.6)
    assert strict.recall == 0.0 and strict.precision == 0.0


def test_only_evaluated_cells_and_big_enough_rooms_count():
    rooms = np.zeros((10, 10), dtype=np.int32)
    rooms[:, :5] = 1
    rooms[:, 5:] = 2
    evaluated = np.zeros(rooms.shape, dtype=bool)
    evaluated[:, :5] = True
    evaluated[0, 5:7] = True  # 2 cells of room 2
    regions = np.where(evaluated, 1, 0)
    m = match_rooms(regions, rooms, evaluated, min_room_cells=5)
    assert m.rooms == 1  # room 2 has only 2 evaluated cells
    assert m.best_iou == pytest.approx((50 / 52,))
    none = match_rooms(np.zeros_like(rooms), rooms, evaluated, min_room_cells=5)
    assert none.best_iou == (0.0,) and none.regions == 0
    with pytest.raises(ValueError, match="shapes differ"):
        iou_matrix(regions[:5], rooms, evaluated)
