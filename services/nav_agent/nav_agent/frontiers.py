"""Frontier extraction, path distances and the objects around each frontier.

- Frontier cells: explored cells that are not in the obstacle map dilated by
  `obstacle_dilation_m` and that touch an unexplored cell (8-neighbourhood).
- Clusters: 8-connected components; clusters under `min_cluster_cells` cells are removed.
- Frontier point: the cluster cell nearest the cluster's centroid (it lies on the frontier).
- Path distance: the FMM distance from the agent to the frontier point (or, when that point
  is unreachable, to the nearest reachable cell of the cluster).
- Objects of a frontier: categories with a mapped cell in a window_w_m x window_h_m window
  (3 m x 3 m by default) centred on the frontier point, most cells first.

The scores (S_MC, eq. 1, and the final score, eq. 8) are in `nav_agent.scoring`.

All arrays here are in the coordinates of the array passed in (callers pass crops and add
the crop offset back).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from nav_agent.config import FrontierConfig
from nav_agent.grid import disc
from nav_agent.morphology import binary_dilation, label8

_EIGHT = np.ones((3, 3), dtype=bool)


@dataclass
class Frontier:
    """One frontier cluster. `cells` is (N, 2) rows/cols; `point` the frontier point."""

    cells: np.ndarray
    point: tuple[int, int]
    area: int
    distance_m: float = float("inf")
    objects: list[str] = field(default_factory=list)
    mc_score: float = 0.0
    affinity: float | None = None  # raw reasoner affinity (rt: 1/0 room match)
    score: float = 0.0
    position_m: tuple[float, float] | None = None  # the point in start-frame metres (fwd, left)
    # set by the agent for hro-rooms / oracle-beyond (nav_agent.room_beyond): the region the
    # frontier borders (0: none), its same-room / new-room call, and the points of the area
    # beyond it (1-2 m past the point, start-frame metres; None: no outward direction)
    region: int = 0
    opening: str | None = None
    beyond_m: list[tuple[float, float]] | None = None

    def shifted(self, dr: int, dc: int) -> Frontier:
        return Frontier(
            cells=self.cells + np.array([dr, dc]),
            point=(self.point[0] + dr, self.point[1] + dc),
            area=self.area,
            distance_m=self.distance_m,
            objects=list(self.objects),
            mc_score=self.mc_score,
            affinity=self.affinity,
            score=self.score,
            position_m=self.position_m,
            region=self.region,
            opening=self.opening,
            beyond_m=None if self.beyond_m is None else list(self.beyond_m),
        )


def frontier_cells(
    explored: np.ndarray, obstacles: np.ndarray, dilation_cells: float
) -> np.ndarray:
    """Boolean mask of frontier cells (see module docstring)."""
    explored = explored.astype(bool)
    obstacles = obstacles.astype(bool)
    if dilation_cells > 0:
        obstacles = binary_dilation(obstacles, disc(dilation_cells))
    free = explored & ~obstacles
    unknown_next = binary_dilation(~explored, _EIGHT)
    # cells on the array border touch the unknown world outside the array
    border = np.zeros_like(free)
    border[[0, -1], :] = True
    border[:, [0, -1]] = True
    mask: np.ndarray = free & (unknown_next | border)
    return mask


def extract_frontiers(
    explored: np.ndarray, obstacles: np.ndarray, config: FrontierConfig, cell_size_m: float
) -> list[Frontier]:
    mask = frontier_cells(explored, obstacles, config.obstacle_dilation_m / cell_size_m)
    labels, count = label8(mask)
    if count == 0:
        return []
    sizes = np.bincount(labels.ravel(), minlength=count + 1)
    keep = np.flatnonzero(sizes >= config.min_cluster_cells)
    keep = keep[keep > 0]
    if keep.size == 0:
        return []
    rows, cols = np.nonzero(np.isin(labels, keep))
    lab = labels[rows, cols]
    order = np.argsort(lab, kind="stable")
    rows, cols, lab = rows[order], cols[order], lab[order]
    splits = np.flatnonzero(np.diff(lab)) + 1
    out: list[Frontier] = []
    for r, c in zip(np.split(rows, splits), np.split(cols, splits), strict=True):
        cr, cc = r.mean(), c.mean()
        i = int(np.argmin((r - cr) ** 2 + (c - cc) ** 2))
        out.append(
            Frontier(cells=np.stack([r, c], axis=1), point=(int(r[i]), int(c[i])), area=r.size)
        )
    return out


def frontier_distance(point: tuple[int, int], cells: np.ndarray, dist_field: np.ndarray) -> float:
    """Distance of a frontier in an FMM field from the agent (inf = unreachable): that of its
    point or, if the point is unreachable, of the nearest reachable cell of the cluster."""
    d = float(dist_field[point])
    if not np.isfinite(d):
        cell_d = dist_field[cells[:, 0], cells[:, 1]]
        d = float(np.min(cell_d)) if cell_d.size else float("inf")
    return d


def frontier_distances(frontiers: Sequence[Frontier], dist_field: np.ndarray) -> None:
    """Set each frontier's `distance_m` from an FMM distance field from the agent."""
    for f in frontiers:
        f.distance_m = frontier_distance(f.point, f.cells, dist_field)


def window_objects(
    category_channels: np.ndarray,
    point: tuple[int, int],
    config: FrontierConfig,
    cell_size_m: float,
    names: Sequence[str],
    exclude: Sequence[int] = (),
) -> list[str]:
    """Names of categories mapped in the w x h window around `point`, most cells first.

    `category_channels[i]` is the channel of category id i + 1; `names[id]` its name.
    Categories in `exclude` (ids) are left out.
    """
    half_h = round(config.window_h_m / cell_size_m / 2)
    half_w = round(config.window_w_m / cell_size_m / 2)
    r, c = point
    _, h, w = category_channels.shape
    win = category_channels[
        :, max(r - half_h, 0) : min(r + half_h + 1, h), max(c - half_w, 0) : min(c + half_w + 1, w)
    ]
    counts = win.reshape(win.shape[0], -1).sum(axis=1, dtype=np.int64)
    ids = [i + 1 for i in np.flatnonzero(counts) if (i + 1) not in exclude]
    ids.sort(key=lambda cid: (-counts[cid - 1], cid))
    return [names[int(cid)] for cid in ids[: config.max_objects_per_frontier]]
