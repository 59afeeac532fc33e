"""Fast Marching Method (scikit-fmm) geodesic distance fields on a traversable grid.

Obstacles are inflated by a disc (the agent's radius plus margin). Unknown cells are
traversable (optimistic planning, as in SemExp). The agent's own surroundings are cleared of
inflation (but not of real obstacles beyond its footprint) so that an agent standing close
to a wall still has a defined distance.
"""

from __future__ import annotations

import numpy as np
import skfmm
from scipy import ndimage

from nav_agent.frontiers import disc


def downsample_any(mask: np.ndarray, factor: int) -> np.ndarray:
    """Block-wise logical or; the array is padded with False up to a multiple of `factor`."""
    if factor == 1:
        return mask.astype(bool)
    h, w = mask.shape
    ph, pw = -h % factor, -w % factor
    m = np.pad(mask.astype(bool), ((0, ph), (0, pw)))
    return m.reshape(m.shape[0] // factor, factor, m.shape[1] // factor, factor).any(axis=(1, 3))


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
        dil = ndimage.binary_dilation(src, structure=self.structure) if p > 0 else src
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
    h, w = blocked.shape
    r, c = agent
    for radius, keep_obstacles in ((clear_radius_cells, True), (footprint_cells, False)):
        if radius <= 0:
            continue
        d = disc(radius)
        rad = d.shape[0] // 2
        r0, r1 = max(r - rad, 0), min(r + rad + 1, h)
        c0, c1 = max(c - rad, 0), min(c + rad + 1, w)
        sub = d[r0 - (r - rad) : r1 - (r - rad), c0 - (c - rad) : c1 - (c - rad)]
        if keep_obstacles:
            sub = sub & ~obstacles[r0:r1, c0:c1].astype(bool)
        blocked[r0:r1, c0:c1] &= ~sub


def traversable_map(
    obstacles: np.ndarray,
    inflation_cells: float,
    agent: tuple[int, int] | None = None,
    clear_radius_cells: float = 0.0,
    footprint_cells: float = 0.0,
) -> np.ndarray:
    """Cells the agent's centre may plan through. Around `agent`, inflation is removed within
    `clear_radius_cells` and even mapped obstacles within `footprint_cells` (the agent stands
    there, so they are mapping errors or collision marks under its own body)."""
    obstacles = obstacles.astype(bool)
    inflated = (
        ndimage.binary_dilation(obstacles, structure=disc(inflation_cells))
        if inflation_cells > 0
        else obstacles.copy()
    )
    if agent is not None:
        clear_around_agent(inflated, obstacles, agent, clear_radius_cells, footprint_cells)
    return ~inflated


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
