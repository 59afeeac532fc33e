"""True rooms of a ProcTHOR house for measuring the agent's room segmentation.

- `room_grid(scene)`: the room of every cell of the scene's grid (`rooms[].floorPolygon`
  rasterised at the cell centres; 1 + index into `scene.rooms`, 0 outside every room).
- `swept_free_space(scene)`: the fully explored free space at the grid's resolution (5 cm,
  the agent's map resolution): the cells the agent's body can cover, i.e. the navigable
  cells of its centre dilated by the clearance the simulator eroded them by.
- `agent_cells_rooms(...)`: the true room under each cell of the agent's map (its cell
  centres taken to world x, z through the episode's start pose).
- `match_rooms(regions, rooms, ...)`: per true room the best region's IoU, and room
  precision / recall at an IoU threshold.

IoU of room i and region j over the evaluated cells (the free cells that were segmented):
|i & j| / |i | j|; a room's cells are its evaluated cells, a region's all its cells (also
those outside every polygon). Rooms with fewer evaluated cells than `min_room_cells` are
not counted (a room the agent has barely seen, or a polygon with no free floor).
Recall = share of counted rooms whose best IoU >= threshold; precision = share of regions
whose best IoU with a counted room >= threshold (with IoU > 0.5 a region matches at most one
room and a room at most one region).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from matplotlib.path import Path as PolygonPath
from scipy import ndimage

from nav_agent.eval.episode_loop import start_frame_to_world
from nav_agent.grid import disc
from nav_agent.sim import Episode, Scene
from nav_agent.sim.config import AGENT_RADIUS_M

MATCH_IOU = 0.5


class NoRoomPolygons(ValueError):
    """The scene has no room polygons (a Gibson map)."""


def room_grid(scene: Scene) -> np.ndarray:
    """int32 grid of the scene's frame: 1 + room index at each cell centre, 0 outside."""
    if not scene.rooms:
        raise NoRoomPolygons(f"scene {scene.name!r} ({scene.kind}) has no room polygons")
    frame = scene.geometry.frame
    xs, zs = frame.cell_centers()
    centres = np.stack(np.meshgrid(xs, zs, indexing="ij"), axis=-1).reshape(-1, 2)
    out = np.zeros(frame.shape, dtype=np.int32)
    for k, (_, polygon) in enumerate(scene.rooms):
        inside = PolygonPath(np.asarray(polygon)).contains_points(centres).reshape(frame.shape)
        out[inside & (out == 0)] = k + 1
    return out


def swept_free_space(scene: Scene) -> np.ndarray:
    """Cells the agent's body can cover: navigable cells dilated by the clearance (agent
    radius + half a cell, as the simulator's erosion), on the floor."""
    geo = scene.geometry
    clearance = (AGENT_RADIUS_M + geo.frame.res / 2) / geo.frame.res
    swept = ndimage.binary_dilation(geo.navigable, structure=disc(clearance))
    out: np.ndarray = np.asarray(swept & geo.floor, dtype=bool)
    return out


def world_to_scene_cells(scene: Scene, xs: np.ndarray, zs: np.ndarray) -> np.ndarray:
    """(N,) world x, z -> (N, 2) scene cells, clipped into the grid."""
    frame = scene.geometry.frame
    cells = frame.cells_of(np.stack([xs, zs], axis=1))
    cells[:, 0] = np.clip(cells[:, 0], 0, frame.shape[0] - 1)
    cells[:, 1] = np.clip(cells[:, 1], 0, frame.shape[1] - 1)
    return cells


def agent_cells_rooms(
    rooms: np.ndarray,
    scene: Scene,
    episode: Episode,
    forward_m: np.ndarray,
    left_m: np.ndarray,
) -> np.ndarray:
    """True room (1 + index, 0 none) at agent start-frame points (forward, left metres)."""
    xs, zs = start_frame_to_world(episode, np.asarray(forward_m), np.asarray(left_m))
    cells = world_to_scene_cells(scene, xs, zs)
    out: np.ndarray = rooms[cells[:, 0], cells[:, 1]]
    return out


@dataclass(frozen=True)
class RoomMatch:
    """Per counted room its best IoU; the counts behind precision and recall."""

    best_iou: tuple[float, ...]  # one per counted room
    regions: int  # regions segmented
    matched_regions: int  # regions with IoU >= threshold with a counted room
    threshold: float = MATCH_IOU

    @property
    def rooms(self) -> int:
        return len(self.best_iou)

    @property
    def matched_rooms(self) -> int:
        return sum(1 for v in self.best_iou if v >= self.threshold)

    @property
    def recall(self) -> float:
        return self.matched_rooms / self.rooms if self.rooms else float("nan")

    @property
    def precision(self) -> float:
        return self.matched_regions / self.regions if self.regions else float("nan")


def iou_matrix(regions: np.ndarray, rooms: np.ndarray, evaluated: np.ndarray) -> np.ndarray:
    """IoU[i, j] of room i + 1 and region j + 1 over the evaluated cells (module doc)."""
    if regions.shape != rooms.shape or evaluated.shape != rooms.shape:
        raise ValueError(f"shapes differ: {regions.shape}, {rooms.shape}, {evaluated.shape}")
    reg = np.where(evaluated, regions, 0).astype(np.int64).ravel()
    room = np.where(evaluated, rooms, 0).astype(np.int64).ravel()
    n_reg, n_room = int(reg.max(initial=0)), int(room.max(initial=0))
    joint = np.bincount(room * (n_reg + 1) + reg, minlength=(n_room + 1) * (n_reg + 1))
    joint = joint.reshape(n_room + 1, n_reg + 1).astype(np.float64)
    inter = joint[1:, 1:]
    room_size = joint[1:, :].sum(axis=1)  # a room's evaluated cells
    region_size = joint[:, 1:].sum(axis=0)  # a region's cells, also outside every room
    union = room_size[:, None] + region_size[None, :] - inter
    with np.errstate(invalid="ignore", divide="ignore"):
        iou = np.where(union > 0, inter / union, 0.0)
    return iou


def match_rooms(
    regions: np.ndarray,
    rooms: np.ndarray,
    evaluated: np.ndarray,
    min_room_cells: int,
    threshold: float = MATCH_IOU,
) -> RoomMatch:
    """Best IoU per counted room, precision and recall (module docstring)."""
    iou = iou_matrix(regions, rooms, evaluated)
    room_cells = np.bincount(np.where(evaluated, rooms, 0).ravel(), minlength=iou.shape[0] + 1)[
        1 : iou.shape[0] + 1
    ]
    counted = room_cells >= max(min_room_cells, 1)
    ids = np.unique(np.where(evaluated, regions, 0))
    n_regions = int((ids > 0).sum())
    if iou.shape[1] == 0:
        return RoomMatch(tuple(0.0 for _ in range(int(counted.sum()))), n_regions, 0, threshold)
    best = iou[counted].max(axis=1) if counted.any() else np.zeros(0)
    per_region = iou[counted].max(axis=0) if counted.any() else np.zeros(iou.shape[1])
    matched_regions = int((per_region >= threshold).sum())
    return RoomMatch(tuple(float(v) for v in best), n_regions, matched_regions, threshold)
