"""Rooms on the agent's map: the explored free space split into regions at doorways and
narrow passages (the morphological segmentation of Bormann et al. 2016, "Room segmentation:
survey, implementation, and analysis", with a wavefront for the growing step).

1. Free space: explored, not an obstacle, not a collision mark; opened by a disc of
   `free_opening_m` (slivers the agent's body cannot enter are dropped).
2. Seeds: the Euclidean distance transform `d` of the free space (OpenCV) gives every
   erosion at once: the free space eroded by a disc of radius r is `d > r`. For r = step,
   2 step, ... up to `max_erosion_m`, the 8-connected components of the eroded space that no
   seed covers yet are measured; one whose area lies in [room_min_area_m2, room_max_area_m2]
   becomes a room seed (a doorway closed at this radius and cut it off from the rest), a
   larger one is eroded further, a smaller one is dropped (furniture pockets). What is still
   unseeded and at least room_min_area_m2 at the deepest erosion is seeded there.
3. Regions: the seeds are grown back over the free space by a wavefront (repeated OpenCV
   dilations of the label image, confined to free cells), so each free cell joins the seed
   nearest to it through the free space; two seeds cut apart by a doorway meet in it. Free
   components that no seed reaches become regions of their own from `min_region_area_m2`.

On a partly explored map (`segment_explored_rooms`, the agent's map) the edge of what was seen
is no wall: a room seen in part narrows towards that edge, and the erosion would cut it there.
So the unexplored cells within `unknown_margin_m` of the explored free space count as possibly
free for steps 1-3; the regions are then kept on the explored free cells only, one with less
than `min_region_area_m2` of them is dropped, and its cells are grown from its neighbours.

Regions are numbered 1..n in the raster order of their first cell; 0 is no region. All
arrays are in the coordinates of the array passed in (`segment_map_rooms` crops the agent's
map to its explored bounding box and reports the window).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from nav_agent.config import RoomSegmentationConfig
from nav_agent.grid import BoolGrid, Window
from nav_agent.mapping.semantic_map import SemanticMap
from nav_agent.morphology import label8

_CROSS = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], dtype=bool)


@dataclass(frozen=True)
class RoomSegmentation:
    """Region labels (int32, 0 = none) of a window of the map, and their count."""

    labels: np.ndarray
    count: int
    window: Window | None = None  # where `labels` lies in the agent's map (None: the input's)

    def region_areas_m2(self, cell_size_m: float) -> np.ndarray:
        """Area of regions 1..count (index i = region i + 1)."""
        sizes = np.bincount(self.labels.ravel(), minlength=self.count + 1)[1:]
        return sizes.astype(np.float64) * cell_size_m * cell_size_m


def _distance_to_zero(mask: np.ndarray, outside: int) -> np.ndarray:
    """Euclidean distance (cells, float32) of each nonzero cell to the nearest zero cell,
    with the cells outside the grid set to `outside`."""
    padded = np.pad(np.ascontiguousarray(mask, dtype=np.uint8), 1, constant_values=outside)
    dist = cv2.distanceTransform(padded, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    out: np.ndarray = dist[1:-1, 1:-1]
    return out


def distance_to_blocked(free: BoolGrid) -> np.ndarray:
    """Euclidean distance (cells, float32) of each free cell to the nearest non-free cell;
    cells outside the grid count as non-free."""
    return _distance_to_zero(free, outside=0)


def open_free_space(free: BoolGrid, radius_cells: float) -> BoolGrid:
    """Morphological opening of the free space by a disc: the union of the discs of that
    radius that fit into it (through two distance transforms)."""
    if radius_cells <= 0:
        return free.astype(bool)
    core = distance_to_blocked(free) > radius_cells
    reach = _distance_to_zero(~core, outside=1)  # distance to the nearest core cell
    opened: BoolGrid = free & (reach <= radius_cells)
    return opened


def room_seeds(
    dist_m: np.ndarray, config: RoomSegmentationConfig, cell_area_m2: float
) -> np.ndarray:
    """Room seeds (int32 labels, 0 = none) from the distance transform in metres, by the
    erosion rule of the module docstring (step 2)."""
    seeds = np.zeros(dist_m.shape, dtype=np.int32)
    count = 0
    levels = np.arange(config.erosion_step_m, config.max_erosion_m + 1e-9, config.erosion_step_m)
    for k, radius in enumerate(levels):
        last = k == len(levels) - 1
        labels, n = label8((dist_m > radius) & (seeds == 0))
        if n == 0:
            break
        area = np.bincount(labels.ravel(), minlength=n + 1) * cell_area_m2
        room = area >= config.room_min_area_m2
        if not last:
            room &= area <= config.room_max_area_m2
        room[0] = False
        if not room.any():
            continue
        new_ids = np.zeros(n + 1, dtype=np.int32)
        new_ids[room] = np.arange(count + 1, count + 1 + int(room.sum()), dtype=np.int32)
        count += int(room.sum())
        seeds = np.where(new_ids[labels] > 0, new_ids[labels], seeds)
    return seeds


def grow_regions(free: BoolGrid, seeds: np.ndarray) -> np.ndarray:
    """Seeds grown over the free space by a wavefront (module docstring step 3): each round
    every unlabelled free cell next to (4-neighbourhood) a labelled one takes the largest
    neighbouring label, until no free cell next to a label is left (int32 labels, 0 where no
    seed reaches over free cells)."""
    labels = np.where(free, seeds, 0).astype(np.float32)  # float32: exact up to 2**24 labels
    open_cells = free & (labels == 0)
    kernel = _CROSS.astype(np.uint8)
    while open_cells.any():
        grown = cv2.dilate(labels, kernel, borderType=cv2.BORDER_CONSTANT, borderValue=0)
        reached = open_cells & (grown > 0)
        if not reached.any():
            break
        labels[reached] = grown[reached]
        open_cells &= ~reached
    return labels.astype(np.int32)


def renumber(labels: np.ndarray) -> tuple[np.ndarray, int]:
    """Labels renumbered 1..n in the raster order of each label's first cell (0 stays 0)."""
    flat = labels.ravel()
    cells = np.flatnonzero(flat)
    if cells.size == 0:
        return np.zeros(labels.shape, dtype=np.int32), 0
    values, first = np.unique(flat[cells], return_index=True)
    order = values[np.argsort(first, kind="stable")]
    lookup = np.zeros(int(values.max()) + 1, dtype=np.int32)
    lookup[order] = np.arange(1, order.size + 1, dtype=np.int32)
    return lookup[labels], int(order.size)


def segment_rooms(
    free: BoolGrid, config: RoomSegmentationConfig, cell_size_m: float
) -> RoomSegmentation:
    """Regions of a free-space grid (module docstring)."""
    free = open_free_space(free.astype(bool), config.free_opening_m / cell_size_m)
    dist_cells = distance_to_blocked(free)
    cell_area = cell_size_m * cell_size_m
    seeds = room_seeds(dist_cells * cell_size_m, config, cell_area)
    regions = grow_regions(free, seeds)
    rest, n = label8(free & (regions == 0))
    if n:
        area = np.bincount(rest.ravel(), minlength=n + 1) * cell_area
        big = area >= max(config.min_region_area_m2, cell_area)
        big[0] = False
        offset = int(regions.max())
        extra = np.where(big[rest], rest + offset, 0)
        regions = np.where(regions > 0, regions, extra).astype(np.int32)
    labels, count = renumber(regions)
    return RoomSegmentation(labels, count)


def segment_explored_rooms(
    free: BoolGrid, explored: BoolGrid, config: RoomSegmentationConfig, cell_size_m: float
) -> RoomSegmentation:
    """Regions of a partly explored free-space grid, whose unexplored cells (`~explored`, and
    all beyond the grid) may be free (module docstring); with `unknown_margin_m` 0 the same as
    `segment_rooms(free, ...)`."""
    if free.shape != explored.shape:
        raise ValueError(f"free {free.shape} and explored {explored.shape} differ in shape")
    margin = config.unknown_margin_m / cell_size_m
    if margin <= 0:
        return segment_rooms(free, config, cell_size_m)
    free = free.astype(bool)
    pad = int(np.ceil(margin)) + 1
    free_p = np.pad(free, pad, constant_values=False)
    unknown = np.pad(~explored.astype(bool), pad, constant_values=True)
    near = unknown & (_distance_to_zero(~free_p, outside=1) <= margin)
    labels = segment_rooms(free_p | near, config, cell_size_m).labels[pad:-pad, pad:-pad]
    labels = np.where(free, labels, 0)
    area = np.bincount(labels.ravel()) * cell_size_m * cell_size_m
    small = area < config.min_region_area_m2
    small[0] = False
    if small.any():
        labels = grow_regions(free, np.where(small[labels], 0, labels))
    out, count = renumber(labels)
    return RoomSegmentation(out, count)


def map_free_space(semantic_map: SemanticMap) -> tuple[Window, BoolGrid] | None:
    """The agent map's explored bounding box and its free cells (explored, no obstacle, no
    collision mark); None before anything is explored."""
    window = semantic_map.bbox
    if window is None:
        return None
    free = semantic_map.explored_mask(window) & ~semantic_map.obstacle_mask(
        window, with_blocked=True
    )
    return window, free


def segment_map_rooms(
    semantic_map: SemanticMap, config: RoomSegmentationConfig
) -> RoomSegmentation | None:
    """Regions of the agent's map, in its explored bounding box, the unexplored cells near its
    free space possibly free (`segment_explored_rooms`; None before any update)."""
    found = map_free_space(semantic_map)
    if found is None:
        return None
    window, free = found
    explored = semantic_map.explored_mask(window)
    seg = segment_explored_rooms(free, explored, config, semantic_map.config.cell_size_m)
    return RoomSegmentation(seg.labels, seg.count, window)
