"""The agent's planner: FMM distances on the map's traversable grid (one grid, `traversable_map`)
for the frontier decision and for each step toward the current goal.

- Crop: planning works on the explored bounding box (and the agent) plus `crop_margin_m`,
  aligned to the `downsample` factor, so it does not grow with the map size.
- Inflation: the obstacles inflated by `inflation_m` are kept for the whole map and refreshed
  only where the map changed (`InflatedObstacles`); a narrower inflation (`min_inflation_m`)
  is computed on the crop when needed.
- Frontier distances: FMM from the agent; with no frontier reachable at `inflation_m`, the
  decision retries with `min_inflation_m` (narrow doors), and steps toward the chosen
  frontier use the inflation it was found reachable with.
- Goal approach: a frontier goal is its cells; a target goal is its cells dilated by the
  inflation + one coarse cell, retried with `min_inflation_m`, then as the cells within
  `target_reach_m` (a plant in the middle of a table).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from nav_agent.config import PlannerConfig
from nav_agent.frontiers import Frontier, frontier_distance
from nav_agent.grid import BoolGrid, Cells, FloatGrid, Window, crop, disc
from nav_agent.mapping.semantic_map import SemanticMap
from nav_agent.morphology import binary_dilation
from nav_agent.planning.fmm import InflatedObstacles, distance_field, traversable_map
from nav_agent.planning.local_policy import local_action

FOOTPRINT_M = 0.1  # cells this close to the agent's centre are free for planning (its body)
CLEAR_MARGIN_CELLS = 1.0  # inflation is cleared within inflation + this around the agent


@dataclass(frozen=True)
class GoalPath:
    """The FMM field toward a goal, on the coarse planning grid of one crop."""

    distance_m: float  # from the agent to the goal region
    field: FloatGrid
    traversable: BoolGrid
    agent: tuple[int, int]  # the agent's coarse cell
    cell_m: float  # coarse cell size


class GoalPlanner:
    def __init__(self, semantic_map: SemanticMap, config: PlannerConfig) -> None:
        self.map = semantic_map
        self.config = config
        self.cell_size_m = semantic_map.config.cell_size_m
        self.inflated = InflatedObstacles(
            (semantic_map.cells, semantic_map.cells), config.inflation_m / self.cell_size_m
        )
        self.frontier_inflation_m = config.inflation_m  # of the last frontier decision

    def reset(self) -> None:
        self.inflated.reset()
        self.frontier_inflation_m = self.config.inflation_m

    def refresh(self) -> None:
        """Re-inflate the obstacles where the map changed since the last refresh."""
        window = self.map.take_changed_window()
        if window is not None:
            self.inflated.refresh(window, self.map.obstacles)

    def crop(self, agent: tuple[int, int]) -> Window:
        """The planning window: explored bounding box and agent, plus the margin."""
        f = self.config.downsample
        margin = math.ceil(self.config.crop_margin_m / self.cell_size_m)
        ar, ac = agent
        b = self.map.bbox or (ar, ar + 1, ac, ac + 1)
        r0 = max(min(b[0], ar) - margin, 0) // f * f
        c0 = max(min(b[2], ac) - margin, 0) // f * f
        r1 = min(max(b[1], ar + 1) + margin, self.map.cells)
        c1 = min(max(b[3], ac + 1) + margin, self.map.cells)
        return r0, r1, c0, c1

    def traversable(self, window: Window, agent: tuple[int, int], inflation_m: float) -> BoolGrid:
        """The coarse traversable grid of a crop (`traversable_map`) for this inflation."""
        res = self.cell_size_m
        r0, _, c0, _ = window
        kept = inflation_m == self.config.inflation_m
        return traversable_map(
            self.map.obstacle_mask(window),
            inflation_m / res,
            (agent[0] - r0, agent[1] - c0),
            inflation_m / res + CLEAR_MARGIN_CELLS,
            FOOTPRINT_M / res,
            inflated=crop(self.inflated.mask, window) if kept else None,
            collision_marks=self.map.blocked_mask(window),
            downsample=self.config.downsample,
        )

    def _coarse(self, cell: tuple[int, int], window: Window) -> tuple[int, int]:
        f = self.config.downsample
        return (cell[0] - window[0]) // f, (cell[1] - window[2]) // f

    def reachable(
        self, found: list[Frontier], window: Window, agent: tuple[int, int]
    ) -> list[Frontier]:
        """Set each frontier's FMM path distance from the agent and keep the reachable ones;
        with none reachable at the normal inflation, try the narrow one (remembered for the
        steps toward the chosen frontier)."""
        reachable: list[Frontier] = []
        for inflation in (self.config.inflation_m, self.config.min_inflation_m):
            self.frontier_inflation_m = inflation
            reachable = self._with_distances(found, window, agent, inflation)
            if reachable or not found:
                break
        return reachable

    def _with_distances(
        self, found: list[Frontier], window: Window, agent: tuple[int, int], inflation_m: float
    ) -> list[Frontier]:
        f = self.config.downsample
        trav = self.traversable(window, agent, inflation_m)
        start = np.zeros_like(trav)
        start[self._coarse(agent, window)] = True
        from_agent = distance_field(trav, start, self.cell_size_m * f)
        for fr in found:
            point = self._coarse(fr.point, window)
            cells = (fr.cells - np.array([window[0], window[2]])) // f
            fr.distance_m = frontier_distance(point, cells, from_agent)
        return [fr for fr in found if np.isfinite(fr.distance_m)]

    def _attempts(self, kind: Literal["frontier", "target"]) -> list[tuple[float, float]]:
        """(inflation, reach) pairs tried in turn: reach > 0 dilates the goal by that much."""
        p = self.config
        if kind == "frontier":
            return [(self.frontier_inflation_m, 0.0)]
        coarse = self.cell_size_m * p.downsample
        return [
            (p.inflation_m, p.inflation_m + coarse),
            (p.min_inflation_m, p.min_inflation_m + coarse),
            (p.min_inflation_m, max(p.target_reach_m, p.min_inflation_m + coarse)),
        ]

    def path_to(
        self, kind: Literal["frontier", "target"], cells: Cells, agent: tuple[int, int]
    ) -> GoalPath | None:
        """The field toward the goal cells from the first attempt that reaches the agent;
        None when none does (the map closed the way)."""
        window = self.crop(agent)
        r0, r1, c0, c1 = window
        f = self.config.downsample
        coarse_m = self.cell_size_m * f
        inside = (cells[:, 0] >= r0) & (cells[:, 0] < r1) & (cells[:, 1] >= c0) & (cells[:, 1] < c1)
        here = self._coarse(agent, window)
        for inflation, reach_m in self._attempts(kind):
            trav = self.traversable(window, agent, inflation)
            goal = np.zeros_like(trav)
            goal[(cells[inside, 0] - r0) // f, (cells[inside, 1] - c0) // f] = True
            if reach_m > 0:
                goal = binary_dilation(goal, disc(reach_m / coarse_m))
            field = distance_field(trav, goal, coarse_m)
            distance = float(field[here])
            if math.isfinite(distance):
                return GoalPath(distance, field, trav, here, coarse_m)
        return None

    def next_action(self, path: GoalPath, heading_rad: float) -> int:
        """The local policy's action along the path (STOP: no lower cell within reach)."""
        p = self.config
        action, _ = local_action(
            path.field,
            path.traversable,
            path.agent,
            heading_rad,
            p.lookahead_m / path.cell_m,
            p.turn_threshold_deg,
        )
        return action
