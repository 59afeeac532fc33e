"""Fast Marching Method (scikit-fmm) geodesic distance fields on a traversable grid.

`traversable_map` is the one traversable grid, used by the agent's planner and by the tests:
obstacles are inflated by a disc (the agent's radius plus margin); collision marks are added
without inflation (they already lie where the body was stopped); unknown cells are
traversable (optimistic planning, as in SemExp); the agent's own surroundings are cleared of
inflation (but not of real obstacles beyond its footprint) so that an agent standing close to
a wall still has a defined distance; a coarse cell is traversable when any of its fine cells
is (so narrow doors stay open after downsampling).
"""

from __future__ import annotations

from typing import cast

import numpy as np
import skfmm

from nav_agent.grid import disc, disc_in_window
from nav_agent.morphology import binary_dilation


def downsample_any(mask: np.ndarray, factor: int) -> np.ndarray:
    """Block-wise logical or; the array is padded with False up to a multiple of `factor`."""
    if factor == 1:
        same: np.ndarray = mask.astype(bool)
        return same
    h, w = mask.shape
    ph, pw = -h % factor, -w % factor
    m = np.pad(mask.astype(bool), ((0, ph), (0, pw)))
    blocks = m.reshape(m.shape[0] // factor, factor, m.shape[1] // factor, factor)
    return cast(np.ndarray, blocks.any(axis=(1, 3)))


class InflatedObstacles:
    """Obstacles dilated by a disc, kept for the whole map and refreshed only around the
    windows that changed, so inflating costs the same in a small flat and a 48 m house."""

    def __init__(self, shape: tuple[int, int], radius_cells: float) -> None:
        self.radius_cells = radius_cells
        self.structure = disc(radius_cells)
        self.pad = self.structure.shape[0] // 2
        self.mask = np.zeros(shape, dtype=bool)

    def reset(self) -> None:
        self.mask[:] = False

    def refresh(self, window: tuple[int, int, int, int], *layers: np.ndarray) -> None:
        """Recompute the inflation of the cells that obstacle cells inside `window` can reach;
        the obstacles are the union of `layers` (full-map arrays)."""
        h, w = self.mask.shape
        r0, r1, c0, c1 = window
        p = self.pad
        tr0, tr1, tc0, tc1 = max(r0 - p, 0), min(r1 + p, h), max(c0 - p, 0), min(c1 + p, w)
        sr0, sr1, sc0, sc1 = max(tr0 - p, 0), min(tr1 + p, h), max(tc0 - p, 0), min(tc1 + p, w)
        src = np.zeros((sr1 - sr0, sc1 - sc0), dtype=bool)
        for layer in layers:
            src |= layer[sr0:sr1, sc0:sc1].astype(bool)
        dil = binary_dilation(src, self.structure) if p > 0 else src
        self.mask[tr0:tr1, tc0:tc1] = dil[tr0 - sr0 : tr1 - sr0, tc0 - sc0 : tc1 - sc0]


def clear_around_agent(
    blocked: np.ndarray,
    obstacles: np.ndarray,
    agent: tuple[int, int],
    clear_radius_cells: float,
    footprint_cells: float,
) -> None:
    """In place: drop inflation within `clear_radius_cells` of the agent (not real obstacles)
    and everything within `footprint_cells` (the agent stands there)."""
    for radius, keep_obstacles in ((clear_radius_cells, True), (footprint_cells, False)):
        if radius <= 0:
            continue
        (r0, r1, c0, c1), sub = disc_in_window(agent, radius, blocked.shape)
        if keep_obstacles:
            sub = sub & ~obstacles[r0:r1, c0:c1].astype(bool)
        blocked[r0:r1, c0:c1] &= ~sub


def traversable_map(
    obstacles: np.ndarray,
    inflation_cells: float,
    agent: tuple[int, int] | None = None,
    clear_radius_cells: float = 0.0,
    footprint_cells: float = 0.0,
    *,
    inflated: np.ndarray | None = None,
    collision_marks: np.ndarray | None = None,
    downsample: int = 1,
) -> np.ndarray:
    """Cells the agent's centre may plan through (see the module docstring).

    `inflated`: the obstacles already inflated by `inflation_cells` (the planner keeps them
    for the whole map, `InflatedObstacles`), else they are inflated here. `collision_marks`
    are obstacles that are not inflated. Around `agent`, inflation is removed within
    `clear_radius_cells` and even obstacles within `footprint_cells` (the agent stands there,
    so they are mapping errors or collision marks under its own body). `downsample`: block
    size of the returned coarse grid (any traversable fine cell makes its block traversable).
    """
    obstacles = obstacles.astype(bool)
    if inflated is not None:
        blocked = inflated.astype(bool)  # a copy: cleared around the agent below
    elif inflation_cells > 0:
        blocked = binary_dilation(obstacles, disc(inflation_cells))
    else:
        blocked = obstacles.copy()
    if collision_marks is not None:
        blocked |= collision_marks
        obstacles = obstacles | collision_marks
    if agent is not None:
        clear_around_agent(blocked, obstacles, agent, clear_radius_cells, footprint_cells)
    return downsample_any(~blocked, downsample)


def distance_field(traversable: np.ndarray, goal: np.ndarray, cell_size_m: float) -> np.ndarray:
    """Geodesic distance (metres) from the goal cells through traversable cells.

    Goal cells are always passable. Returns inf for cells that cannot reach the goal and for
    every cell when the goal is empty.
    """
    goal = goal.astype(bool)
    out = np.full(goal.shape, np.inf)
    if not goal.any():
        return out
    blocked = ~traversable.astype(bool) & ~goal
    if blocked.all():
        return out
    phi = np.where(goal, -1.0, 1.0)
    try:
        d = skfmm.distance(np.ma.MaskedArray(phi, blocked), dx=cell_size_m)
    except ValueError:  # no zero contour: every non-goal cell is blocked
        out[goal] = 0.0
        return out
    data = np.ma.getdata(d).astype(np.float64)
    mask = np.ma.getmaskarray(d) | blocked
    out = np.where(mask, np.inf, np.maximum(data, 0.0))
    # skfmm masks the cells that the front cannot reach (disconnected from the goal)
    out[goal] = 0.0
    return out
