"""The K x M x M semantic map (K = C + 2) built from depth, semantic labels and pose.

Channels: 0 obstacles, 1 explored, 1 + c for category id c (1..C, contract 1). Cells are
`MapConfig.cell_size_m` (5 cm); the agent starts at cell (M // 2, M // 2) facing +columns.
Map axes: column = centre + forward / cell, row = centre - left / cell, so an image of a
channel (row 0 at the top) is a top-down view with the start heading pointing right.

Each update touches only the local window the camera can reach (max depth + margin around
the agent), so the cost does not grow with the map size. In that window the point cloud is
binned into cell x height-band voxels (np.bincount, no per-point Python loop):

- obstacles: points between `obstacle_min_height_m` and camera height +
  `obstacle_above_camera_m`;
- explored: every point's cell (all heights, closed by one 3 x 3 step to fill the gaps of
  distant floor points) plus the free space swept by rays from the camera to the first
  obstacle (or, with no obstacle, the farthest point) in each `ray_bin_deg` bearing bin;
  readings at the max depth (farther hits clipped by the sensor) only extend these rays.
- category c: cells with at least `category_min_points` points labelled c.
- top heights (`tops`, mapping/top_heights.py): the highest obstacle point and the highest
  point of the counted category (the agent's target) seen in each cell.

The new window is fused with the previous map by a cell-wise max (logical or). A separate
`blocked` layer holds cells found blocked by collisions; planners treat it as obstacles.

Readers use the query methods (`obstacle_mask`, `explored_mask`, `blocked_mask`,
`labelled_mask`, `counted_cells`, `occupied_count`, `take_changed_window`) rather than the
arrays: `grid`, `blocked` and `hit_frames` are for reading whole (the video, tests).
"""

from __future__ import annotations

import math
from typing import cast

import numpy as np

from nav_agent.config import MapConfig
from nav_agent.contracts import SensorSpec
from nav_agent.grid import AnyArray, BoolGrid, Cells, Window, crop, disc_in_window, square_window
from nav_agent.mapping.free_space import free_ray_cells
from nav_agent.mapping.projection import (
    AgentPose,
    camera_points,
    point_labels,
    rectangle_ahead,
)
from nav_agent.mapping.top_heights import TopHeights, TopLayer, cell_max, height_steps
from nav_agent.morphology import binary_closing

OBSTACLES = 0
EXPLORED = 1
CATEGORY_OFFSET = 1  # channel of category id c is c + CATEGORY_OFFSET (c >= 1)
_CLOSE = np.ones((3, 3), dtype=bool)


def _mark_disc(mask: BoolGrid, r: int, c: int, radius_cells: float) -> None:
    # tolerance 0: this disc was drawn without the rounding allowance (see grid.py)
    (r0, r1, c0, c1), sub = disc_in_window((r, c), radius_cells, mask.shape, tolerance=0.0)
    mask[r0:r1, c0:c1] |= sub


class SemanticMap:
    def __init__(self, config: MapConfig, camera: SensorSpec, num_categories: int) -> None:
        self.config = config
        self.camera = camera
        self.num_categories = num_categories
        self.cells = config.map_cells
        self.centre = self.cells // 2
        reach_m = camera.max_depth_m + config.window_margin_m
        self.window_radius = math.ceil(reach_m / config.cell_size_m)
        self.grid = np.zeros((num_categories + 2, self.cells, self.cells), dtype=np.uint8)
        self.blocked = np.zeros((self.cells, self.cells), dtype=bool)
        self.bbox: Window | None = None  # explored rows/cols [r0, r1, c0, c1)
        self.mapped_categories: set[int] = set()
        self._changed: Window | None = None  # cells the last change touched, until taken
        # frames in which each cell was labelled the counted category (the agent's target),
        # so that a one-frame false detection can be told from a repeatedly seen object
        self._counted: int | None = None
        self.hit_frames = np.zeros((self.cells, self.cells), dtype=np.uint8)
        self.tops = TopHeights(self.cells, config.top_height_step_m)

    # ----------------------------------------------------------------- coordinates
    def reset(self, counted_category: int | None = None) -> None:
        """Empty the map; `counted_category` (a category id, the agent's target) gets its
        frames counted per cell (`hit_frames`, `counted_cells`)."""
        self.grid[:] = 0
        self.blocked[:] = False
        self.bbox = None
        self.mapped_categories.clear()
        self._changed = None
        self.hit_frames[:] = 0
        self.tops.reset()
        self._counted = counted_category

    def count_category(self, category_id: int | None) -> None:
        """Count the frames of this category from now on (the target became known)."""
        self._counted = category_id

    @property
    def obstacles(self) -> AnyArray:
        channel: AnyArray = self.grid[OBSTACLES]
        return channel

    @property
    def explored(self) -> AnyArray:
        channel: AnyArray = self.grid[EXPLORED]
        return channel

    @property
    def category_channels(self) -> AnyArray:
        """Channels of category ids 1..C (index i holds id i + 1), a view."""
        channels: AnyArray = self.grid[CATEGORY_OFFSET + 1 :]
        return channels

    # ----------------------------------------------------------------- queries
    def window_around(self, cell: tuple[int, int], radius: int) -> Window:
        return square_window(cell, radius, (self.cells, self.cells))

    def obstacle_mask(self, window: Window, with_blocked: bool = False) -> BoolGrid:
        """Obstacle cells of the window (a new array); with the collision marks if asked."""
        mask: BoolGrid = crop(self.obstacles, window).astype(bool)
        if with_blocked:
            mask |= crop(self.blocked, window)
        return mask

    def top_heights_m(self, window: Window, of: TopLayer = "obstacle") -> np.ndarray:
        """Highest mapped point (metres, rounded up to 2 cm; 0 where none) of each cell of
        the window: of the obstacle points or of the counted category's points."""
        return self.tops.metres(window, of)

    def explored_mask(self, window: Window) -> BoolGrid:
        mask: BoolGrid = crop(self.explored, window).astype(bool)
        return mask

    def blocked_mask(self, window: Window) -> BoolGrid:
        """Cells marked blocked by collisions in the window (a new array)."""
        mask: BoolGrid = crop(self.blocked, window).copy()
        return mask

    def labelled_mask(self, window: Window) -> BoolGrid:
        """Cells of the window labelled with any object category."""
        mask = cast(BoolGrid, crop(self.category_channels, window).any(axis=0))
        return mask

    def counted_cells(self, min_frames: int, exclude: Cells | None = None) -> Cells:
        """(N, 2) cells (row-major order) labelled the counted category in at least
        `min_frames` frames, without the cells in `exclude`."""
        if (
            self._counted is None
            or self._counted not in self.mapped_categories
            or self.bbox is None
        ):
            return np.zeros((0, 2), dtype=np.int64)
        r0, r1, c0, c1 = self.bbox
        seen = self.hit_frames[r0:r1, c0:c1] >= min_frames
        if exclude is not None and exclude.shape[0]:
            seen[exclude[:, 0] - r0, exclude[:, 1] - c0] = False
        rows, cols = np.nonzero(seen)
        return np.stack([rows + r0, cols + c0], axis=1)

    def occupied_count(self, rows: Cells, cols: Cells) -> int:
        """How many of these cells (those inside the map) are obstacles or collision marks."""
        ok = (rows >= 0) & (rows < self.cells) & (cols >= 0) & (cols < self.cells)
        r, c = rows[ok], cols[ok]
        return int((self.obstacles[r, c].astype(bool) | self.blocked[r, c]).sum())

    def take_changed_window(self) -> Window | None:
        """The window the last update or collision mark changed, once (then None)."""
        window, self._changed = self._changed, None
        return window

    def category(self, category_id: int) -> np.ndarray:
        if not 1 <= category_id <= self.num_categories:
            raise ValueError(f"category id {category_id} outside 1..{self.num_categories}")
        channel: AnyArray = self.grid[category_id + CATEGORY_OFFSET]
        return channel

    def to_cells(self, forward: np.ndarray, left: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        res = self.config.cell_size_m
        rows = np.floor(-np.asarray(left) / res + 0.5).astype(np.int64) + self.centre
        cols = np.floor(np.asarray(forward) / res + 0.5).astype(np.int64) + self.centre
        return rows, cols

    def to_metres(self, rows: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cell centres -> (forward, left) metres in the start frame."""
        res = self.config.cell_size_m
        fwd = (np.asarray(cols, dtype=np.float64) - self.centre) * res
        left = -(np.asarray(rows, dtype=np.float64) - self.centre) * res
        return fwd, left

    def pose_cell(self, pose: AgentPose) -> tuple[int, int]:
        rows, cols = self.to_cells(np.array(pose.forward_m), np.array(pose.left_m))
        r = int(np.clip(rows, 0, self.cells - 1))
        c = int(np.clip(cols, 0, self.cells - 1))
        return r, c

    def _grow_bbox(self, r0: int, r1: int, c0: int, c1: int) -> None:
        if self.bbox is None:
            self.bbox = (r0, r1, c0, c1)
        else:
            b = self.bbox
            self.bbox = (min(b[0], r0), max(b[1], r1), min(b[2], c0), max(b[3], c1))

    # ----------------------------------------------------------------- update
    def update(
        self,
        depth: np.ndarray,
        semantic: np.ndarray | None,
        pose: AgentPose,
        tilt_rad: float = 0.0,
    ) -> None:
        cfg, cam = self.config, self.camera
        res = cfg.cell_size_m
        stride = cfg.pixel_stride
        pc = camera_points(depth, cam, tilt_rad, pose, stride, cfg.far_margin_m)
        ar, ac = self.pose_cell(pose)
        r0, r1, c0, c1 = self.window_around((ar, ac), self.window_radius)
        wh, ww = r1 - r0, c1 - c0
        n = wh * ww

        rows, cols = self.to_cells(pc.forward, pc.left)
        in_window = (rows >= r0) & (rows < r1) & (cols >= c0) & (cols < c1)
        inside = in_window & ~pc.far  # surface points
        local = (rows - r0) * ww + (cols - c0)
        band = (pc.up >= cfg.obstacle_min_height_m) & (
            pc.up <= cam.camera_height_m + cfg.obstacle_above_camera_m
        )
        obs_pts = inside & band
        obstacle = np.bincount(local[obs_pts], minlength=n) >= cfg.obstacle_min_points
        heights = height_steps(pc.up, cfg.top_height_step_m)
        obstacle_top = cell_max(local[obs_pts], heights[obs_pts], n)
        obstacle_top[~obstacle] = 0
        explored = np.bincount(local[inside], minlength=n) > 0
        explored = binary_closing(explored.reshape(wh, ww), _CLOSE)
        explored |= free_ray_cells(
            pc.range_m,
            pc.bearing,
            band & ~pc.far,
            pose,
            (r0, r1, c0, c1),
            cfg,
            self.window_radius + 1,
            self.to_cells,
        )
        _mark_disc(explored, ar - r0, ac - c0, cfg.agent_clear_radius_m / res)

        self._changed = (r0, r1, c0, c1)
        win = np.s_[r0:r1, c0:c1]
        np.bitwise_or(self.grid[OBSTACLES][win], obstacle.reshape(wh, ww), out=self.grid[0][win])
        np.bitwise_or(self.grid[EXPLORED][win], explored, out=self.grid[EXPLORED][win])
        self.tops.fuse("obstacle", (r0, r1, c0, c1), obstacle_top.reshape(wh, ww))

        if semantic is not None:
            self._update_categories(
                semantic, pc.pixel_index, inside, local, heights, (r0, r1, c0, c1)
            )

        er = np.flatnonzero(explored.any(axis=1))
        ec = np.flatnonzero(explored.any(axis=0))
        if er.size:
            self._grow_bbox(r0 + er[0], r0 + er[-1] + 1, c0 + ec[0], c0 + ec[-1] + 1)

    def _update_categories(
        self,
        semantic: np.ndarray,
        pixel_index: np.ndarray,
        inside: np.ndarray,
        local: np.ndarray,
        heights: np.ndarray,
        window: tuple[int, int, int, int],
    ) -> None:
        labels = point_labels(semantic, self.camera, self.config.pixel_stride, pixel_index)
        sel = inside & (labels > 0) & (labels <= self.num_categories)
        if not sel.any():
            return
        labels = labels[sel]
        loc = local[sel]
        point_steps = heights[sel]
        r0, r1, c0, c1 = window
        wh, ww = r1 - r0, c1 - c0
        for cid in np.unique(labels):  # loop over the few categories in view, not points
            counts = np.bincount(loc[labels == cid], minlength=wh * ww)
            hit = (counts >= self.config.category_min_points).reshape(wh, ww)
            if hit.any():
                ch = self.grid[int(cid) + CATEGORY_OFFSET]
                np.bitwise_or(ch[r0:r1, c0:c1], hit, out=ch[r0:r1, c0:c1])
                self.mapped_categories.add(int(cid))
                if int(cid) == self._counted:
                    frames = self.hit_frames[r0:r1, c0:c1]
                    frames[hit & (frames < 255)] += 1
                    mine = labels == cid
                    top = cell_max(loc[mine], point_steps[mine], wh * ww).reshape(wh, ww)
                    self.tops.fuse("target", window, np.where(hit, top, np.uint8(0)))

    def mark_blocked(
        self, pose: AgentPose, depth_m: float, width_m: float, start_m: float = 0.0
    ) -> None:
        """Mark a depth x width rectangle from `start_m` in front of the agent as blocked
        (after a collision)."""
        spacing = self.config.cell_size_m / 2
        fwd, left = rectangle_ahead(pose, start_m, depth_m, width_m, spacing)
        rows, cols = self.to_cells(fwd, left)
        ok = (rows >= 0) & (rows < self.cells) & (cols >= 0) & (cols < self.cells)
        self.blocked[rows[ok], cols[ok]] = True
        if ok.any():
            self._changed = (
                int(rows[ok].min()),
                int(rows[ok].max()) + 1,
                int(cols[ok].min()),
                int(cols[ok].max()) + 1,
            )
