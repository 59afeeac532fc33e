"""Frontier extraction, mixed-criteria scoring, frontier object windows and the final score.

- Frontier cells: explored cells that are not in the obstacle map dilated by
  `obstacle_dilation_m` and that touch an unexplored cell (8-neighbourhood).
- Clusters: 8-connected components; clusters under `min_cluster_cells` cells are removed.
- Frontier point: the cluster cell nearest the cluster's centroid (it lies on the frontier).
- Mixed criteria: S_MC = alpha * area / max area + beta * (1 - d / max d), with d the FMM
  path distance from the agent to the frontier point. Nearness, not distance, is scored, so a
  nearer frontier scores higher; both terms are in [0, 1] and normalised over the frontiers
  of one decision (linear in d: the farthest frontier gets nearness 0, so a single
  frontier scores alpha).
- Objects of a frontier: categories with a mapped cell in a window_w_m x window_h_m window
  (3 m x 3 m by default) centred on the frontier point, most cells first.
- Final score: a * affinity / max affinity + (1 - a) * S_MC (affinity term 0 when all are 0).

All arrays here are in the coordinates of the array passed in (callers pass crops and add
the crop offset back).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from nav_agent.config import FrontierConfig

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
        )


def disc(radius_cells: float) -> np.ndarray:
    rad = int(np.ceil(radius_cells))
    rr, cc = np.ogrid[-rad : rad + 1, -rad : rad + 1]
    return rr * rr + cc * cc <= radius_cells * radius_cells + 1e-9


def frontier_cells(
    explored: np.ndarray, obstacles: np.ndarray, dilation_cells: float
) -> np.ndarray:
    """Boolean mask of frontier cells (see module docstring)."""
    explored = explored.astype(bool)
    obstacles = obstacles.astype(bool)
    if dilation_cells > 0:
        obstacles = ndimage.binary_dilation(obstacles, structure=disc(dilation_cells))
    free = explored & ~obstacles
    unknown_next = ndimage.binary_dilation(~explored, structure=_EIGHT)
    # cells on the array border touch the unknown world outside the array
    border = np.zeros_like(free)
    border[[0, -1], :] = True
    border[:, [0, -1]] = True
    return free & (unknown_next | border)


def extract_frontiers(
    explored: np.ndarray, obstacles: np.ndarray, config: FrontierConfig, cell_size_m: float
) -> list[Frontier]:
    mask = frontier_cells(explored, obstacles, config.obstacle_dilation_m / cell_size_m)
    labels, count = ndimage.label(mask, structure=_EIGHT)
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


def frontier_distances(frontiers: Sequence[Frontier], dist_field: np.ndarray) -> None:
    """Set `distance_m` from an FMM distance field from the agent (inf = unreachable).

    The frontier point's distance is used; if that point is unreachable the nearest reachable
    cell of the cluster is used instead.
    """
    for f in frontiers:
        d = float(dist_field[f.point])
        if not np.isfinite(d):
            cell_d = dist_field[f.cells[:, 0], f.cells[:, 1]]
            d = float(np.min(cell_d)) if cell_d.size else float("inf")
        f.distance_m = d


def mixed_criteria(
    areas: Sequence[float], distances: Sequence[float], config: FrontierConfig
) -> np.ndarray:
    """alpha * area / max area + beta * (1 - d / max d); nearer and larger score higher."""
    a = np.asarray(areas, dtype=np.float64)
    d = np.asarray(distances, dtype=np.float64)
    if a.size == 0:
        return a
    if not np.all(np.isfinite(d)):
        raise ValueError("mixed criteria needs finite distances (drop unreachable frontiers)")
    area_term = a / a.max() if a.max() > 0 else np.zeros_like(a)
    near_term = 1.0 - d / d.max() if d.max() > 0 else np.ones_like(d)
    return config.area_weight * area_term + config.distance_weight * near_term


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
    return [names[cid] for cid in ids[: config.max_objects_per_frontier]]


def normalised_affinity(affinities: Sequence[float]) -> np.ndarray:
    aff = np.asarray(affinities, dtype=np.float64)
    if aff.size == 0:
        return aff
    top = aff.max()
    return aff / top if top > 0 else np.zeros_like(aff)


def final_scores(
    affinities: Sequence[float], mc_scores: Sequence[float], affinity_weight: float
) -> np.ndarray:
    """a * affinity / max affinity + (1 - a) * mixed criteria."""
    mc = np.asarray(mc_scores, dtype=np.float64)
    aff = normalised_affinity(affinities)
    if aff.shape != mc.shape:
        raise ValueError(f"{aff.size} affinities for {mc.size} frontiers")
    return affinity_weight * aff + (1.0 - affinity_weight) * mc
