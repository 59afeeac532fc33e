"""Free space from depth: the cells swept by rays from the camera to the first obstacle.

Points are binned by bearing (`MapConfig.ray_bin_deg`) and range (one cell); in each bearing
bin the ray is free up to the nearest obstacle point, or just past the farthest point when
the bin holds none (max-depth readings only extend rays, they are no surfaces).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from nav_agent.config import MapConfig
from nav_agent.grid import BoolGrid, Window
from nav_agent.mapping.projection import AgentPose

ToCells = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


def free_ray_cells(
    rng: np.ndarray,
    bearing: np.ndarray,
    obstacle_band: np.ndarray,
    pose: AgentPose,
    window: Window,
    cfg: MapConfig,
    range_bins: int,
    to_cells: ToCells,
) -> BoolGrid:
    """Cells of `window` swept by rays from the camera to the first obstacle point (or, with
    none, past the farthest point) in each `ray_bin_deg` bearing bin.

    `rng`, `bearing`: horizontal range (m) and bearing (rad, CCW from the heading) of each
    point; `obstacle_band`: the points in the obstacle height band (surfaces, not far
    readings); `range_bins`: length of the range histogram in cells; `to_cells`: start-frame
    (forward, left) metres -> map (rows, cols)."""
    res = cfg.cell_size_m
    r0, r1, c0, c1 = window
    out = np.zeros((r1 - r0, c1 - c0), dtype=bool)
    if rng.size == 0:
        return out
    bin_w = math.radians(cfg.ray_bin_deg)
    nbins = math.ceil(2 * math.pi / bin_w)
    nr = range_bins
    b = np.clip(((bearing + math.pi) / bin_w).astype(np.int64), 0, nbins - 1)
    rc = np.clip((rng / res).astype(np.int64), 0, nr - 1)
    flat = b * nr + rc
    any_hist = np.bincount(flat, minlength=nbins * nr).reshape(nbins, nr) > 0
    obs_hist = np.bincount(flat[obstacle_band], minlength=nbins * nr).reshape(nbins, nr) > 0
    has_any = any_hist.any(axis=1)
    has_obs = obs_hist.any(axis=1)
    first_obs = np.argmax(obs_hist, axis=1)
    farthest = nr - 1 - np.argmax(any_hist[:, ::-1], axis=1)
    free_cells = np.where(has_obs, first_obs, np.where(has_any, farthest + 1, 0))
    active = np.flatnonzero(free_cells > 0)
    if active.size == 0:
        return out
    free_m = free_cells[active] * res
    steps = np.arange(0.0, free_m.max(), res / 2.0)
    ang = (active + 0.5) * bin_w - math.pi + pose.heading_rad
    s = steps[None, :]
    keep = s < free_m[:, None]
    fwd = pose.forward_m + s * np.cos(ang)[:, None]
    left = pose.left_m + s * np.sin(ang)[:, None]
    rows, cols = to_cells(fwd[keep], left[keep])
    ok = (rows >= r0) & (rows < r1) & (cols >= c0) & (cols < c1)
    out[rows[ok] - r0, cols[ok] - c0] = True
    return out
