"""FMM distance fields, the deterministic local policy and the stop rule."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nav_agent.contracts import MOVE_FORWARD, STOP, TURN_LEFT, TURN_RIGHT
from nav_agent.planning import (
    distance_field,
    downsample_any,
    local_action,
    stop_check,
    traversable_map,
)

RES = 0.1


def test_fmm_goes_around_a_wall_and_marks_unreachable_inf():
    obst = np.zeros((40, 40), bool)
    obst[5:40, 20] = True  # wall with a gap at the top (rows 0..4)
    trav = traversable_map(obst, inflation_cells=1.0)
    goal = np.zeros_like(obst)
    goal[30, 30] = True
    d = distance_field(trav, goal, RES)
    assert d[30, 30] == 0.0
    straight = math.hypot(0, 20) * RES
    assert d[30, 10] > straight + 2.0  # must go up through the gap and back down
    closed = obst.copy()
    closed[:, 20] = True
    d2 = distance_field(traversable_map(closed, 1.0), goal, RES)
    assert np.isinf(d2[30, 10]) and np.isfinite(d2[30, 35])
    assert np.isinf(distance_field(trav, np.zeros_like(goal), RES)).all()


def test_inflation_and_agent_clearing():
    obst = np.zeros((20, 20), bool)
    obst[10, :] = True
    trav = traversable_map(obst, inflation_cells=2.0)
    assert not trav[8, 5] and trav[7, 5]
    cleared = traversable_map(obst, inflation_cells=2.0, agent=(8, 5), clear_radius_cells=3.0)
    assert cleared[8, 5] and cleared[9, 5] and not cleared[10, 5]  # real obstacle stays


def test_downsample_any():
    m = np.zeros((5, 5), bool)
    m[4, 4] = True
    d = downsample_any(m, 2)
    assert d.shape == (3, 3) and d[2, 2] and d.sum() == 1


def field_to(goal_rc: tuple[int, int], shape=(60, 60)) -> tuple[np.ndarray, np.ndarray]:
    trav = np.ones(shape, bool)
    goal = np.zeros(shape, bool)
    goal[goal_rc] = True
    return distance_field(trav, goal, RES), trav


@pytest.mark.parametrize(
    ("goal", "heading_deg", "expected"),
    [
        ((30, 50), 0.0, MOVE_FORWARD),  # goal straight ahead (+columns)
        ((30, 50), 10.0, MOVE_FORWARD),  # 10 degrees off: within the 15 degree band
        ((30, 50), -20.0, TURN_LEFT),  # heading right of the goal: turn left (CCW)
        ((10, 30), 0.0, TURN_LEFT),  # goal at smaller rows = to the left
        ((50, 30), 0.0, TURN_RIGHT),
        ((30, 5), 170.0, MOVE_FORWARD),  # facing back toward the goal
    ],
)
def test_local_action(goal, heading_deg, expected):
    d, trav = field_to(goal)
    action, sub = local_action(d, trav, (30, 30), math.radians(heading_deg), 5.0, 15.0)
    assert action == expected
    assert sub is not None and d[sub] < d[30, 30]


def test_local_action_stops_at_the_goal_and_avoids_a_wall():
    d, trav = field_to((30, 30))
    assert local_action(d, trav, (30, 30), 0.0, 5.0, 15.0) == (STOP, None)
    trav = np.ones((60, 60), bool)
    trav[20:40, 33] = False  # wall between the agent and a goal straight ahead
    goal = np.zeros_like(trav)
    goal[30, 50] = True
    d = distance_field(trav, goal, RES)
    action, sub = local_action(d, trav, (30, 30), 0.0, 5.0, 15.0)
    assert action in (TURN_LEFT, TURN_RIGHT)  # it must head for an end of the wall
    assert abs(sub[0] - 30) >= 2


def test_stop_rule_distance_and_line_of_sight():
    res = 0.05
    target = np.zeros((60, 60), bool)
    obst = np.zeros((60, 60), bool)
    target[30, 42] = True  # 12 cells = 0.6 m to the right of the agent at (30, 30)
    obst |= target
    ok, dist = stop_check(target, obst, (30, 30), res, 0.7)
    assert ok and dist == pytest.approx(0.6)
    far = np.zeros_like(target)
    far[30, 49] = True  # 0.95 m: inside the 1 m success radius but beyond 0.7 m
    assert stop_check(far, far.copy(), (30, 30), res, 0.7)[0] is False
    wall = obst.copy()
    wall[25:35, 36] = True  # an obstacle between agent and target
    ok, _ = stop_check(target, wall, (30, 30), res, 0.7)
    assert not ok
    assert stop_check(np.zeros_like(target), obst, (30, 30), res, 0.7) == (False, math.inf)


def test_local_action_breaks_distance_ties_in_row_major_order():
    """Equal distances (common on a grid) are ordered by a stable sort: the first tied cell in
    row-major order wins on every CPU (numpy's default argsort orders ties differently with
    and without AVX2)."""
    rng = np.random.default_rng(3)
    dist = rng.integers(5, 8, size=(41, 41)).astype(np.float64)  # many ties at 5, 6 and 7
    dist[20, 20] = 9.0  # the agent
    traversable = np.ones_like(dist, dtype=bool)
    lookahead = 12.0
    _, sub = local_action(dist, traversable, (20, 20), 0.0, lookahead, 15.0)
    lowest = [
        (r, c)
        for r in range(41)
        for c in range(41)
        if dist[r, c] == 5.0 and math.hypot(r - 20, c - 20) <= lookahead
    ]
    assert sub == min(lowest)  # the first of the tied lowest cells in row-major order


def _map_with_target_beyond(obstacle_top_m: float, target_top_m: float) -> tuple:
    """A map with the agent at the centre, a mapped target cell 0.6 m to its right and one
    unlabelled obstacle column between them whose highest point is `obstacle_top_m`."""
    from nav_agent.config import MapConfig
    from nav_agent.contracts import SensorSpec
    from nav_agent.mapping import SemanticMap

    m = SemanticMap(MapConfig(map_size_m=6.0), SensorSpec(width=160, height=120), 5)
    step = m.config.top_height_step_m
    c = m.centre
    m.grid[0, c - 5 : c + 6, c + 6] = 1  # the stand / wall, 0.3 m ahead
    m.tops.obstacle[c - 5 : c + 6, c + 6] = round(obstacle_top_m / step)
    m.grid[0, c, c + 12] = 1  # the target's own cell is an obstacle too
    m.tops.target[c, c + 12] = round(target_top_m / step)
    return m, (c, c), np.array([[c, c + 12]])


def test_low_obstacles_do_not_hide_a_target_above_them_but_walls_do():
    from nav_agent.config import PlannerConfig
    from nav_agent.planning.stop_rule import StopRule

    on, off = PlannerConfig(), PlannerConfig(stop_sight_over_low_obstacles=False)
    stand, agent, target = _map_with_target_beyond(obstacle_top_m=0.4, target_top_m=1.1)
    assert StopRule(stand, on).holds(agent, target)  # a tv over its 0.4 m stand
    assert not StopRule(stand, off).holds(agent, target)  # the earlier rule
    wall, agent, target = _map_with_target_beyond(obstacle_top_m=1.38, target_top_m=1.1)
    assert not StopRule(wall, on).holds(agent, target)  # taller than the camera: a wall
    shelf, agent, target = _map_with_target_beyond(obstacle_top_m=0.6, target_top_m=0.4)
    assert not StopRule(shelf, on).holds(agent, target)  # a low target behind a taller box
    unseen, agent, target = _map_with_target_beyond(obstacle_top_m=0.1, target_top_m=0.0)
    assert not StopRule(unseen, on).holds(agent, target)  # no target height: all obstacles


def test_sight_block_height_is_the_lower_of_camera_and_target_top():
    from nav_agent.planning.stop_rule import sight_block_height_m, sight_blocking_obstacles

    assert sight_block_height_m(0.88, np.array([0.3, 1.1])) == pytest.approx(0.88)
    assert sight_block_height_m(0.88, np.array([0.3, 0.5])) == pytest.approx(0.5)
    assert sight_block_height_m(0.88, np.array([])) == 0.0
    obstacles = np.array([True, True, False])
    tops = np.array([0.4, 0.9, 0.0], dtype=np.float32)
    assert sight_blocking_obstacles(obstacles, tops, 0.5).tolist() == [False, True, False]


@pytest.mark.parametrize("offset", [(4, 0), (-4, 0), (0, 4), (0, -4)])
def test_stop_rule_reaches_exactly_the_stop_distance(offset) -> None:
    """A target cell exactly stop_distance away (1 m = 4 cells of 25 cm, exact in binary,
    straight along a row or column: the edge of the searched window) is within reach; one
    cell further is not."""
    res, agent = 0.25, (10, 10)
    for cells, expected in ((4, True), (5, False)):
        target = np.zeros((21, 21), dtype=bool)
        dr, dc = (np.sign(offset[0]) * cells, np.sign(offset[1]) * cells)
        target[agent[0] + dr, agent[1] + dc] = True
        ok, dist = stop_check(target, np.zeros_like(target), agent, res, 1.0)
        assert ok is expected, (offset, cells)
        assert dist == (cells * res if expected else math.inf), (offset, cells)


def test_stop_rule_at_the_map_edge_and_the_distance_reported_behind_a_wall() -> None:
    res = 0.05
    target = np.zeros((40, 40), dtype=bool)
    target[0, 0] = True  # the map's corner cell, 2 cells diagonally from the agent
    assert stop_check(target, np.zeros_like(target), (2, 2), res, 0.7) == (
        True,
        pytest.approx(math.hypot(2, 2) * res),
    )
    # two target cells behind a wall: no stop, the distance is the nearer one's
    target = np.zeros((40, 40), dtype=bool)
    target[20, 26] = target[20, 28] = True
    wall = np.zeros_like(target)
    wall[:, 23] = True
    ok, dist = stop_check(target, wall, (20, 20), res, 0.7)
    assert ok is False and dist == pytest.approx(6 * res)
