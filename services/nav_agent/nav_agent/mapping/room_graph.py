"""The room graph of the agent's map: regions, the doorways between them, the objects mapped
in each region and how much of each region's boundary is still frontier.

Built from a `RoomSegmentation` (mapping/room_segmentation.py) and the map layers of the same
window; a pure data structure (no reasoner, no simulator):

- `Region`: id (the segmentation's label), area, centroid cell, the objects in it (category
  names, most cells first, with their cell counts) and its boundary: boundary cells (region
  cells with an 8-neighbour outside the region), how many of them touch unexplored space, and
  `frontier_share` = the latter / the former (0: closed by walls and other regions, 1: open
  on every side).
- Objects lie on obstacle cells, outside every region: a mapped category cell belongs to the
  nearest region cell within `object_reach_m` (nearest by Euclidean distance; ties to the
  first in scan order).
- `Connection`: two regions that touch (4-neighbourhood), with the cells on both sides of
  their shared border (the doorway cells).

Cells are map cells (the window's offset added back), so they can be compared with frontier
cells and the agent's position.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from nav_agent.config import RoomSegmentationConfig
from nav_agent.grid import Cells, crop
from nav_agent.mapping.room_segmentation import RoomSegmentation, segment_map_rooms
from nav_agent.mapping.semantic_map import SemanticMap
from nav_agent.morphology import binary_dilation

_EIGHT = np.ones((3, 3), dtype=bool)
OBJECT_REACH_M = 0.5  # a mapped object cell belongs to the nearest region this close


@dataclass(frozen=True)
class Region:
    id: int
    area_m2: float
    centroid: tuple[int, int]  # map cell (row, column), the region cell nearest the mean
    objects: tuple[str, ...]  # categories in the region, most cells first
    object_cells: tuple[int, ...]  # ... their cell counts
    boundary_cells: int
    frontier_cells: int  # boundary cells that touch unexplored space

    @property
    def frontier_share(self) -> float:
        return self.frontier_cells / self.boundary_cells if self.boundary_cells else 0.0


@dataclass(frozen=True)
class Connection:
    a: int  # a < b
    b: int
    cells: Cells  # (N, 2) map cells on both sides of the shared border

    @property
    def width_cells(self) -> int:
        """Cells along the border on one side (the doorway's length in cells)."""
        return int(np.ceil(self.cells.shape[0] / 2))


@dataclass(frozen=True)
class RoomGraph:
    regions: tuple[Region, ...]
    connections: tuple[Connection, ...]
    labels: np.ndarray  # the segmentation's labels over `origin`'s window
    origin: tuple[int, int]  # map cell of labels[0, 0]

    def region(self, region_id: int) -> Region:
        for r in self.regions:
            if r.id == region_id:
                return r
        raise KeyError(f"no region {region_id} (regions: {[r.id for r in self.regions]})")

    def neighbours(self, region_id: int) -> list[int]:
        out = [c.b for c in self.connections if c.a == region_id]
        out += [c.a for c in self.connections if c.b == region_id]
        return sorted(out)

    def region_at(self, cell: tuple[int, int]) -> int:
        """Region id of a map cell (0: none or outside the window)."""
        r, c = cell[0] - self.origin[0], cell[1] - self.origin[1]
        if 0 <= r < self.labels.shape[0] and 0 <= c < self.labels.shape[1]:
            return int(self.labels[r, c])
        return 0


def connections(labels: np.ndarray, origin: tuple[int, int]) -> tuple[Connection, ...]:
    """Pairs of regions with 4-adjacent cells, and those cells (both sides), in map cells."""
    pairs: dict[tuple[int, int], list[np.ndarray]] = {}
    for axis in (0, 1):
        here = labels[:-1, :] if axis == 0 else labels[:, :-1]
        there = labels[1:, :] if axis == 0 else labels[:, 1:]
        touch = (here > 0) & (there > 0) & (here != there)
        rows, cols = np.nonzero(touch)
        step = np.array([1, 0]) if axis == 0 else np.array([0, 1])
        a, b = here[rows, cols], there[rows, cols]
        for k in range(rows.size):
            key = (int(min(a[k], b[k])), int(max(a[k], b[k])))
            cell = np.array([rows[k], cols[k]])
            pairs.setdefault(key, []).extend([cell, cell + step])
    out = []
    for (lo, hi), cells in sorted(pairs.items()):
        uniq = np.unique(np.stack(cells), axis=0) + np.array(origin)
        out.append(Connection(lo, hi, uniq.astype(np.int64)))
    return tuple(out)


def object_owner(labels: np.ndarray, reach_cells: float) -> np.ndarray:
    """The region each cell belongs to for object counting: its own, else the nearest region
    cell's within `reach_cells`, else 0."""
    if not labels.any():
        return np.zeros(labels.shape, dtype=np.int32)
    dist, (ri, ci) = ndimage.distance_transform_edt(labels == 0, return_indices=True)
    owner: np.ndarray = labels[ri, ci].astype(np.int32)
    owner[dist > reach_cells] = 0
    return owner


def near_unknown(explored: np.ndarray) -> np.ndarray:
    """Cells that are unexplored or have an unexplored 8-neighbour."""
    out: np.ndarray = binary_dilation(~explored.astype(bool), _EIGHT)
    return out


def boundary_counts(
    labels: np.ndarray, near: np.ndarray, count: int
) -> tuple[np.ndarray, np.ndarray]:
    """Per region (index = id, 0..count): boundary cells (an 8-neighbour of another label or
    outside the array), and those of them in `near` (`near_unknown`: touching unexplored
    space)."""
    padded = np.pad(labels, 1)
    boundary = np.zeros(labels.shape, dtype=bool)
    h, w = labels.shape
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr or dc:
                boundary |= padded[1 + dr : 1 + dr + h, 1 + dc : 1 + dc + w] != labels
    boundary &= labels > 0
    total = np.bincount(labels[boundary], minlength=count + 1)
    frontier = np.bincount(labels[boundary & near], minlength=count + 1)
    return total, frontier


def build_room_graph(
    segmentation: RoomSegmentation,
    explored: np.ndarray,
    category_channels: np.ndarray,
    names: Sequence[str],
    cell_size_m: float,
    object_reach_m: float = OBJECT_REACH_M,
) -> RoomGraph:
    """The graph of a segmentation; `explored` and `category_channels` (index i = category id
    i + 1; `names[id]` its name) over the segmentation's window."""
    labels = segmentation.labels
    if explored.shape != labels.shape or category_channels.shape[1:] != labels.shape:
        raise ValueError(
            f"map layers {explored.shape} / {category_channels.shape[1:]} do not match the "
            f"segmentation's window {labels.shape}"
        )
    origin = (0, 0) if segmentation.window is None else segmentation.window[0::2]
    n = segmentation.count
    owner = object_owner(labels, object_reach_m / cell_size_m)
    ids = np.arange(category_channels.shape[0]) + 1
    # per region x category: mapped category cells owned by the region
    counts = np.zeros((n + 1, ids.size), dtype=np.int64)
    for i in np.flatnonzero(category_channels.reshape(ids.size, -1).any(axis=1)):
        counts[:, i] = np.bincount(owner[category_channels[i] > 0], minlength=n + 1)
    total, frontier = boundary_counts(labels, near_unknown(explored), n)
    sizes = np.bincount(labels.ravel(), minlength=n + 1)
    regions = []
    for rid in range(1, n + 1):
        rows, cols = np.nonzero(labels == rid)
        k = int(np.argmin((rows - rows.mean()) ** 2 + (cols - cols.mean()) ** 2))
        order = [i for i in np.argsort(-counts[rid], kind="stable") if counts[rid, i] > 0]
        regions.append(
            Region(
                id=rid,
                area_m2=float(sizes[rid]) * cell_size_m * cell_size_m,
                centroid=(int(rows[k]) + origin[0], int(cols[k]) + origin[1]),
                objects=tuple(names[int(ids[i])] for i in order),
                object_cells=tuple(int(counts[rid, i]) for i in order),
                boundary_cells=int(total[rid]),
                frontier_cells=int(frontier[rid]),
            )
        )
    return RoomGraph(
        tuple(regions), connections(labels, origin), labels, (int(origin[0]), int(origin[1]))
    )


def map_room_graph(
    semantic_map: SemanticMap, config: RoomSegmentationConfig, names: Sequence[str]
) -> RoomGraph | None:
    """The room graph of the agent's map (None before anything is explored); `names[id]` is
    category id's name (the category table's names)."""
    return segmentation_graph(semantic_map, segment_map_rooms(semantic_map, config), names)


def segmentation_graph(
    semantic_map: SemanticMap, seg: RoomSegmentation | None, names: Sequence[str]
) -> RoomGraph | None:
    """The room graph of a segmentation of the agent's map (over its window), with the map's
    explored layer and objects; None without a segmentation."""
    if seg is None or seg.window is None:
        return None
    explored = semantic_map.explored_mask(seg.window)
    channels = crop(semantic_map.category_channels, seg.window)
    return build_room_graph(seg, explored, channels, names, semantic_map.config.cell_size_m)
