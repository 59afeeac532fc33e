"""The stop rule: stop only when a mapped target cell is within reach and in sight.

The agent believes it is next to the target when the nearest mapped target cell with a
straight line of sight (no obstacle cell between, target cells themselves excluded) is
within `stop_distance_m` (0.7 m by default, well inside the benchmark's 1 m success radius).

`stop_check` is the rule on arrays; `StopRule` applies it to the agent's map: with
`stop_sight_through_objects` only unlabelled obstacle cells (walls) block the line of sight,
not cells labelled with an object (the table the target stands on) nor collision marks;
with `stop_sight_over_low_obstacles` only obstacle cells at least as tall as
`sight_block_height_m` block it (`sight_blocking_obstacles`): an obstacle lower than both the
camera and the target's highest mapped point lies under the sight line from the camera to
that point (the line never drops below the lower of its two ends), so the unlabelled stand
under a tv or the low shelf before a plant does not hide it, while a wall does.
"""

from __future__ import annotations

import math

import numpy as np

from nav_agent.config import PlannerConfig
from nav_agent.grid import Cells
from nav_agent.mapping.semantic_map import SemanticMap
from nav_agent.planning.local_policy import line_of_sight


def stop_check(
    target: np.ndarray,
    obstacles: np.ndarray,
    agent: tuple[int, int],
    cell_size_m: float,
    stop_distance_m: float,
) -> tuple[bool, float]:
    """(stop?, distance in metres to the nearest target cell in sight, or else to the
    nearest target cell within reach; inf when there is none)."""
    rad = math.ceil(stop_distance_m / cell_size_m)
    r, c = agent
    h, w = target.shape
    r0, r1 = max(r - rad, 0), min(r + rad + 1, h)
    c0, c1 = max(c - rad, 0), min(c + rad + 1, w)
    tr, tc = np.nonzero(target[r0:r1, c0:c1])
    if tr.size == 0:
        return False, math.inf
    tr, tc = tr + r0, tc + c0
    d = np.hypot(tr - r, tc - c) * cell_size_m
    order = np.argsort(d, kind="stable")  # ties: row-major order on every CPU
    free = ~(obstacles[r0:r1, c0:c1].astype(bool) & ~target[r0:r1, c0:c1].astype(bool))
    for i in order[:64]:
        if d[i] > stop_distance_m:
            break
        if line_of_sight(free, (r - r0, c - c0), (int(tr[i]) - r0, int(tc[i]) - c0)):
            return True, float(d[i])
    return False, float(d[order[0]])


def sight_block_height_m(camera_height_m: float, target_tops_m: np.ndarray) -> float:
    """Height from which an obstacle cell may hide the target: min(camera height, the highest
    mapped point of the target cells in view); 0 (every obstacle blocks) without any."""
    if target_tops_m.size == 0:
        return 0.0
    return min(camera_height_m, float(target_tops_m.max()))


def sight_blocking_obstacles(
    obstacles: np.ndarray, tops_m: np.ndarray, block_m: float
) -> np.ndarray:
    """The obstacle cells that block the sight line: those whose highest mapped point is at
    least `block_m` (see `sight_block_height_m`)."""
    blocking: np.ndarray = obstacles & (tops_m >= np.float32(block_m))
    return blocking


class StopRule:
    """The stop rule on the agent's map, around its cell."""

    def __init__(self, semantic_map: SemanticMap, config: PlannerConfig) -> None:
        self.map = semantic_map
        self.config = config

    def holds(
        self, agent: tuple[int, int], target: Cells, stop_distance_m: float | None = None
    ) -> bool:
        """Whether a target cell is within `stop_distance_m` (default: the config's) in
        sight of the agent's cell."""
        m, p = self.map, self.config
        distance_m = p.stop_distance_m if stop_distance_m is None else stop_distance_m
        res = m.config.cell_size_m
        window = m.window_around(agent, math.ceil(distance_m / res) + 1)
        r0, r1, c0, c1 = window
        mask = np.zeros((r1 - r0, c1 - c0), dtype=bool)
        near = (
            (target[:, 0] >= r0) & (target[:, 0] < r1) & (target[:, 1] >= c0) & (target[:, 1] < c1)
        )
        mask[target[near, 0] - r0, target[near, 1] - c0] = True
        obstacles = m.obstacle_mask(window)
        if p.stop_sight_over_low_obstacles:
            tops = m.top_heights_m(window, of="target")[mask]
            block_m = sight_block_height_m(m.camera.camera_height_m, tops)
            obstacles = sight_blocking_obstacles(obstacles, m.top_heights_m(window), block_m)
        if p.stop_sight_through_objects:
            obstacles &= ~m.labelled_mask(window)
        else:
            obstacles |= m.blocked_mask(window)
        local = (agent[0] - r0, agent[1] - c0)
        return stop_check(mask, obstacles, local, res, distance_m)[0]
