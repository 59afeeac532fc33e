"""Frontier extraction, cluster removal, frontier points and the object windows."""

from __future__ import annotations

import numpy as np

from nav_agent.config import FrontierConfig
from nav_agent.frontiers import extract_frontiers, frontier_cells, window_objects

RES = 0.05


def room_with_opening() -> tuple[np.ndarray, np.ndarray]:
    """A 40 x 40 explored room inside a 100 x 100 unknown map, walled except an opening
    of 20 cells on its right side."""
    explored = np.zeros((100, 100), bool)
    explored[30:70, 30:70] = True
    obstacles = np.zeros((100, 100), bool)
    obstacles[30, 30:70] = obstacles[69, 30:70] = True
    obstacles[30:70, 30] = obstacles[30:70, 69] = True
    obstacles[40:60, 69] = False  # the opening
    return explored, obstacles


def test_frontier_cells_are_the_open_explored_boundary():
    explored, obstacles = room_with_opening()
    mask = frontier_cells(explored, obstacles, dilation_cells=3)
    rows, cols = np.nonzero(mask)
    assert set(np.unique(cols)) == {69}  # only the boundary column of the opening
    # the dilated wall ends (3 cells) are cut away from the 20-cell opening
    assert rows.min() >= 43 and rows.max() <= 56
    assert not mask[50, 50]  # interior cells are not frontier


def test_clusters_small_ones_removed_and_points_on_the_frontier():
    explored, obstacles = room_with_opening()
    obstacles[30:70, 30] = False  # second opening on the left, 40 - 2 * dilation cells
    obstacles[32:68, 30] = True
    obstacles[48:51, 30] = False  # a tiny 3-cell gap that must not become a frontier
    cfg = FrontierConfig(obstacle_dilation_m=0.0, min_cluster_cells=10)
    found = extract_frontiers(explored, obstacles, cfg, RES)
    assert len(found) == 1
    f = found[0]
    assert f.area == 20 and f.point in {(r, 69) for r in range(40, 60)}
    assert f.point[0] in (49, 50)  # nearest cell to the centroid
    small = extract_frontiers(
        explored, obstacles, FrontierConfig(obstacle_dilation_m=0.0, min_cluster_cells=3), RES
    )
    assert sorted(x.area for x in small) == [3, 20]


def test_window_objects_counts_only_inside_the_window():
    names = ["none", "chair", "sofa", "bed", "toilet"]
    ch = np.zeros((4, 200, 200), np.uint8)  # channels of ids 1..4
    ch[1, 100:104, 100:104] = 1  # sofa: 16 cells at the frontier point
    ch[0, 128, 128] = 1  # chair 1.4 m away diagonally: inside a 3 m x 3 m window
    ch[2, 100, 131] = 1  # bed 1.55 m to the right: outside the 1.5 m half-width
    ch[3, 70, 100] = 1  # toilet 1.5 m above: on the window border (inside)
    cfg = FrontierConfig(window_w_m=3.0, window_h_m=3.0)
    objs = window_objects(ch, (100, 100), cfg, RES, names)
    assert objs == ["sofa", "chair", "toilet"]  # most cells first, then id order
    assert window_objects(ch, (100, 100), cfg, RES, names, exclude=[2]) == ["chair", "toilet"]
    narrow = FrontierConfig(window_w_m=1.0, window_h_m=1.0)
    assert window_objects(ch, (100, 100), narrow, RES, names) == ["sofa"]
