"""The agent's planner uses the one traversable grid (`traversable_map`) and retries a
frontier decision with the narrow inflation when a door is too narrow for the normal one."""

from __future__ import annotations

import numpy as np

from nav_agent.config import MapConfig, PlannerConfig
from nav_agent.contracts import SensorSpec
from nav_agent.frontiers import Frontier
from nav_agent.mapping import SemanticMap
from nav_agent.planning import traversable_map
from nav_agent.planning.goal_planner import CLEAR_MARGIN_CELLS, FOOTPRINT_M, GoalPlanner

RES = 0.05
AGENT = (80, 40)


def door_map(gap_cells: int) -> tuple[SemanticMap, GoalPlanner]:
    """An 8 m map, all of it explored, split by a wall at column 80 with a door of
    `gap_cells` cells around row 80; the agent is 2 m left of the wall."""
    m = SemanticMap(MapConfig(map_size_m=8.0), SensorSpec(80, 60), num_categories=3)
    m.grid[1] = 1
    m.grid[0, :, 80] = 1
    top = 80 - gap_cells // 2
    m.grid[0, top : top + gap_cells, 80] = 0
    m.bbox = (0, m.cells, 0, m.cells)
    planner = GoalPlanner(m, PlannerConfig(inflation_m=0.2, min_inflation_m=0.1))
    planner.inflated.refresh((0, m.cells, 0, m.cells), m.obstacles)
    return m, planner


def test_the_planner_grid_is_traversable_map_of_the_crop():
    m, planner = door_map(gap_cells=10)
    m.blocked[60, 50] = True  # a collision mark: blocks its cell, is not inflated
    window = planner.crop(AGENT)
    for inflation_m in (0.2, 0.1):
        got = planner.traversable(window, AGENT, inflation_m)
        r0, r1, c0, c1 = window
        expected = traversable_map(
            m.obstacles[r0:r1, c0:c1],
            inflation_m / RES,
            (AGENT[0] - r0, AGENT[1] - c0),
            inflation_m / RES + CLEAR_MARGIN_CELLS,
            FOOTPRINT_M / RES,
            collision_marks=m.blocked[r0:r1, c0:c1],
            downsample=2,
        )
        # the crop holds the whole map here, so inflating the crop equals the kept inflation
        assert np.array_equal(got, expected), inflation_m


def test_collision_marks_are_not_inflated_and_coarse_cells_keep_doors_open():
    obst = np.zeros((20, 20), bool)
    marks = np.zeros_like(obst)
    marks[10, 10] = True
    fine = traversable_map(obst, 2.0, collision_marks=marks)
    assert not fine[10, 10] and fine[10, 11] and fine[9, 10]
    wall = np.zeros((20, 20), bool)
    wall[:, 9] = True
    wall[4, 9] = False  # a one-cell door
    coarse = traversable_map(wall, 0.0, downsample=2)
    assert coarse.shape == (10, 10) and coarse[2, 4]  # block (4..5, 8..9) has a free cell


def test_a_narrow_door_is_retried_with_the_narrow_inflation():
    frontier = Frontier(cells=np.array([[r, 120] for r in range(70, 91)]), point=(80, 120), area=21)
    _, planner = door_map(gap_cells=6)  # 0.3 m: closed by 0.2 m of inflation, not by 0.1 m
    window = planner.crop(AGENT)
    found = planner.reachable([frontier], window, AGENT)
    assert found == [frontier] and planner.frontier_inflation_m == 0.1
    # straight through the door on the agent's row: 4 m; FMM on the 10 cm grid is within two
    # coarse cells of it (the point's own cell and the start cell's half-cell offsets)
    assert abs(frontier.distance_m - 4.0) <= 0.2
    path = planner.path_to("frontier", frontier.cells, AGENT)
    assert path is not None and abs(path.distance_m - frontier.distance_m) < 0.5
    _, planner2 = door_map(gap_cells=0)
    assert planner2.reachable([frontier], planner2.crop(AGENT), AGENT) == []
    assert planner2.path_to("frontier", frontier.cells, AGENT) is None
