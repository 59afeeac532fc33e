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
    if agent is not None and clear_radius_cells > 0:
        d = disc(clear_radius_cells)
        rad = d.shape[0] // 2
        r, c = agent
        h, w = obstacles.shape
        r0, r1 = max(r - rad, 0), min(r + rad + 1, h)
        c0, c1 = max(c - rad, 0), min(c + rad + 1, w)
        sub = d[r0 - (r - rad) : r1 - (r - rad), c0 - (c - rad) : c1 - (c - rad)]
        inflated[r0:r1, c0:c1] &= ~(sub & ~obstacles[r0:r1, c0:c1])
        fp = disc(footprint_cells)
        frad = fp.shape[0] // 2
        for dr, dc in np.argwhere(fp) - frad:
            if 0 <= r + dr < h and 0 <= c + dc < w:
                inflated[r + dr, c + dc] = False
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
