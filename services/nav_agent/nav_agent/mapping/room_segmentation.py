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
than `min_region_area_m2` of them is dropped, and every free cell without a region (those
dropped, the corners and slivers the opening took off) joins the nearest region through the
free space.

Regions are numbered 1..n in the raster order of their first cell; 0 is no region. All
arrays are in the coordinates of the array passed in (`segment_map_rooms` crops the agent's
map to its explored bounding box and reports the window).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import cv2
import numpy as np

from nav_agent.config import RoomSegmentationConfig
from nav_agent.grid import BoolGrid, Window
from nav_agent.mapping.semantic_map import SemanticMap
from nav_agent.morphology import label8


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


def _box(mask: np.ndarray) -> tuple[slice, slice] | None:
    """The bounding box of a mask's cells (None: empty)."""
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(mask.any(axis=0))
    return slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1)


def room_seeds(
    dist_m: np.ndarray, config: RoomSegmentationConfig, cell_area_m2: float
) -> np.ndarray:
    """Room seeds (int32 labels, 0 = none) from the distance transform in metres, by the
    erosion rule of the module docstring (step 2).

    A component dropped as too small leaves only smaller pieces at deeper erosions, so its
    cells are not looked at again, and each level works in the bounding box of the cells still
    undecided (raster order inside a box is the grid's, so the seeds' numbering is that of
    the whole grid)."""
    seeds = np.zeros(dist_m.shape, dtype=np.int32)
    levels = np.arange(config.erosion_step_m, config.max_erosion_m + 1e-9, config.erosion_step_m)
    undecided = dist_m > levels[0] if levels.size else np.zeros(dist_m.shape, dtype=bool)
    count = 0
    for k, radius in enumerate(levels):
        last = k == len(levels) - 1
        undecided &= dist_m > radius
        box = _box(undecided)
        if box is None:
            break
        labels, n = label8(undecided[box])
        area = np.bincount(labels.ravel(), minlength=n + 1) * cell_area_m2
        small = area < config.room_min_area_m2
        room = ~small
        if not last:
            room &= area <= config.room_max_area_m2
        room[0] = small[0] = False
        if small.any():
            undecided[box] &= ~small[labels]
        if not room.any():
            continue
        new_ids = np.zeros(n + 1, dtype=np.int32)
        new_ids[room] = np.arange(count + 1, count + 1 + int(room.sum()), dtype=np.int32)
        count += int(room.sum())
        ids = new_ids[labels]
        seeds[box] = np.where(ids > 0, ids, seeds[box])
        undecided[box] &= ids == 0
    return seeds


def grow_regions(free: BoolGrid, seeds: np.ndarray) -> np.ndarray:
    """Seeds grown over the free space by a wavefront (module docstring step 3): each round
    every unlabelled free cell next to (4-neighbourhood) a labelled one takes the largest
    neighbouring label, until no free cell next to a label is left (int32 labels, 0 where no
    seed reaches over free cells). Each round touches only the cells next to the last round's
    front (flat indices on a grid padded by one non-free cell), so the whole growth costs in
    proportion to the free cells rather than rounds x grid."""
    h, w = free.shape
    stride = w + 2
    open_cells = np.zeros((h + 2, stride), dtype=bool)
    open_cells[1:-1, 1:-1] = free
    labels = np.zeros((h + 2, stride), dtype=np.int32)
    labels[1:-1, 1:-1] = np.where(free, seeds, 0)
    open_flat, label_flat = open_cells.ravel(), labels.ravel()
    open_flat &= label_flat == 0
    front = np.flatnonzero(label_flat)
    steps = np.array([-1, 1, -stride, stride])
    largest = np.zeros_like(label_flat)
    while front.size:
        near = (front[:, None] + steps).ravel()
        values = np.repeat(label_flat[front], steps.size)
        ok = open_flat[near]
        if not ok.any():
            break
        np.maximum.at(largest, near[ok], values[ok])
        front = np.unique(near[ok])
        label_flat[front] = largest[front]
        open_flat[front] = False
    out: np.ndarray = labels[1:-1, 1:-1].copy()
    return out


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


def coarse_grid(mask: BoolGrid, factor: int, every: bool) -> BoolGrid:
    """A mask on cells `factor` times larger: a coarse cell is set when every (`every`) or any
    of its fine cells is; the grid is padded with unset cells to a multiple of `factor`."""
    h, w = mask.shape
    hc, wc = -(-h // factor), -(-w // factor)
    padded = np.zeros((hc * factor, wc * factor), dtype=bool)
    padded[:h, :w] = mask
    blocks = padded.reshape(hc, factor, wc, factor)
    reduce = np.all if every else np.any
    out: BoolGrid = np.asarray(reduce(blocks, axis=(1, 3)), dtype=bool)
    return out


def segment_explored_rooms(
    free: BoolGrid, explored: BoolGrid, config: RoomSegmentationConfig, cell_size_m: float
) -> RoomSegmentation:
    """Regions of a partly explored free-space grid, whose unexplored cells (`~explored`, and
    all beyond the grid) may be free (module docstring). With `config.downsample` > 1 the
    segmentation runs on cells that many times larger (`_segment_coarse`). With
    `unknown_margin_m` 0 and `downsample` 1 the same as `segment_rooms(free, ...)`."""
    if free.shape != explored.shape:
        raise ValueError(f"free {free.shape} and explored {explored.shape} differ in shape")
    free, explored = free.astype(bool), explored.astype(bool)
    if config.downsample > 1:
        return _segment_coarse(free, explored, config, cell_size_m)
    if config.unknown_margin_m <= 0:
        return segment_rooms(free, config, cell_size_m)
    return _segment_with_margin(free, explored, config, cell_size_m)


def _segment_coarse(
    free: BoolGrid, explored: BoolGrid, config: RoomSegmentationConfig, cell_size_m: float
) -> RoomSegmentation:
    """`segment_explored_rooms` on cells `config.downsample` times larger: a coarse cell is
    free when all of its cells are, blocked when one is explored and not free, else possibly
    free; the map's free cells take the region of their coarse cell or, where that is not
    free, of the nearest region through the free space."""
    factor = config.downsample
    coarse_free = coarse_grid(free, factor, every=True)
    coarse_blocked = coarse_grid(explored & ~free, factor, every=False)
    coarse = segment_explored_rooms(
        coarse_free,
        coarse_free | coarse_blocked,
        dataclasses.replace(config, downsample=1),
        cell_size_m * factor,
    ).labels
    labels = np.repeat(np.repeat(coarse, factor, axis=0), factor, axis=1)
    labels = grow_regions(free, np.where(free, labels[: free.shape[0], : free.shape[1]], 0))
    out, count = renumber(labels)
    return RoomSegmentation(out, count)


def _segment_with_margin(
    free: BoolGrid, explored: BoolGrid, config: RoomSegmentationConfig, cell_size_m: float
) -> RoomSegmentation:
    """`segment_explored_rooms` on the grid's own cells with the unexplored ones within
    `unknown_margin_m` of the free space possibly free (module docstring)."""
    margin = config.unknown_margin_m / cell_size_m
    pad = int(np.ceil(margin)) + 1
    free_p = np.pad(free, pad, constant_values=False)
    unknown = np.pad(~explored, pad, constant_values=True)
    near = unknown & (_distance_to_zero(~free_p, outside=1) <= margin)
    # Possibly free pieces without an explored free cell (behind walls) cannot change the
    # regions of the free cells: they are apart from them, and the seeds left keep their
    # order. They are dropped and the rest is cropped to its box, to save work.
    pieces, _ = label8(free_p | near)
    keep = np.zeros(int(pieces.max()) + 1, dtype=bool)
    keep[pieces[free_p]] = True
    keep[0] = False
    maybe = keep[pieces]
    labels = np.zeros(maybe.shape, dtype=np.int32)
    box = _box(maybe)
    if box is not None:
        labels[box] = segment_rooms(maybe[box], config, cell_size_m).labels
    labels = np.where(free, labels[pad:-pad, pad:-pad], 0)
    area = np.bincount(labels.ravel()) * cell_size_m * cell_size_m
    small = area < config.min_region_area_m2
    small[0] = False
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
