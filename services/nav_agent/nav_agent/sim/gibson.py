"""Gibson SemExp top-down maps (``{split}_info.pbz2``) -> 3-D scenes.

The 2-D maps carry no heights, so the 3-D world uses these choices:
- floor at y = 0, a ceiling at ``WALL_HEIGHT_M``;
- cells farther than ``WALL_OFFSET_CELLS`` from the traversable map are full-height walls
  (the traversable map is channel 0 dilated by 2 cells, the benchmark's definition);
- object cells (channels 1..15) are boxes between the heights in ``OBJECT_HEIGHTS_M``;
  where channels overlap, the lower channel (the goal categories first) is drawn.
Collisions, geodesic distances and success use the traversable map, as the benchmark does.
"""

from __future__ import annotations

import bz2
import pickle
from pathlib import Path

import numpy as np
from scipy import ndimage

from ..categories import load_categories
from .config import GRID_RESOLUTION_M
from .errors import SceneError
from .geometry import GridFrame, MeshBuilder, disk
from .palette import CEILING_RGB, FLOOR_RGB, WALL_RGB, category_colors
from .scene import Scene, SceneGeometry

MAP_CELLS_PER_M = 20  # SemExp maps: 5 cm cells
TRAVERSABLE_DILATION_CELLS = 2  # benchmark: traversable = channel 0 dilated by a 2-cell disk
WALL_OFFSET_CELLS = 3  # walls start this far (15 cm) beyond the traversable map
WALL_HEIGHT_M = 2.5
MAP_CHANNELS = 16
# (bottom, top) in metres per Gibson channel category: furniture stands on the floor, small
# things stand on a table-height surface, clocks and tvs hang at eye height.
OBJECT_HEIGHTS_M: dict[str, tuple[float, float]] = {
    "chair": (0.0, 0.9),
    "sofa": (0.0, 0.85),
    "potted plant": (0.0, 1.0),
    "bed": (0.0, 0.6),
    "toilet": (0.0, 0.75),
    "tv": (0.5, 1.3),
    "dining table": (0.0, 0.75),
    "oven": (0.0, 0.9),
    "sink": (0.0, 0.9),
    "refrigerator": (0.0, 1.8),
    "book": (0.0, 1.0),
    "clock": (1.3, 1.7),
    "vase": (0.6, 0.9),
    "cup": (0.7, 0.82),
    "bottle": (0.7, 0.95),
}


def read_maps_file(path: str | Path) -> dict:
    path = Path(path)
    try:
        with bz2.open(path, "rb") as fh:
            raw = pickle.load(fh)
    except FileNotFoundError as exc:
        raise SceneError(path, "maps file not found") from exc
    except (OSError, EOFError, pickle.UnpicklingError, ValueError) as exc:
        raise SceneError(
            path, f"cannot read maps (corrupt or truncated bz2 pickle?): {exc}"
        ) from exc
    if not isinstance(raw, dict) or not raw:
        raise SceneError(path, "expected a dict scene -> floor -> map")
    return raw


def _floor_map(
    path: Path, scene: str, floor: object, entry: object
) -> tuple[np.ndarray, GridFrame, float]:
    where = f"scene {scene!r} floor {floor!r}"
    try:
        sem = np.asarray(entry["sem_map"])  # type: ignore[index]
        origin = np.asarray(entry["origin"], dtype=np.float64).reshape(2)  # type: ignore[index]
        floor_height = float(entry.get("floor_height", 0.0))  # type: ignore[attr-defined]
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise SceneError(
            path, f"{where}: needs sem_map, origin and floor_height ({exc!r})"
        ) from exc
    if sem.ndim != 3 or sem.shape[0] != MAP_CHANNELS:
        raise SceneError(path, f"{where}: sem_map must be ({MAP_CHANNELS}, H, W), got {sem.shape}")
    min_x, min_y = origin / 100.0
    # Rows run along world x from min_y, columns along world z from min_x.
    frame = GridFrame(float(min_y), float(min_x), GRID_RESOLUTION_M, (sem.shape[1], sem.shape[2]))
    return sem > 0, frame, floor_height


def _build_floor(sem: np.ndarray, frame: GridFrame) -> SceneGeometry:
    table = load_categories()
    colors = category_colors()
    start_cells = sem[0]
    traversable = ndimage.binary_dilation(start_cells, structure=disk(TRAVERSABLE_DILATION_CELLS))
    labels = np.zeros(frame.shape, dtype=np.int16)
    for channel in range(MAP_CHANNELS - 1, 0, -1):  # lower channels overwrite higher ones
        labels[sem[channel]] = table.id_of(table.gibson_channels[channel - 1])
    near = ndimage.binary_dilation(traversable, structure=disk(WALL_OFFSET_CELLS))
    walls = ~near & (labels == 0)

    mesh = MeshBuilder()
    x0, z0 = frame.x0, frame.z0
    x1, z1 = x0 + frame.shape[0] * frame.res, z0 + frame.shape[1] * frame.res
    mesh.add_quads(np.array([[[x0, 0, z0], [x1, 0, z0], [x1, 0, z1], [x0, 0, z1]]]), FLOOR_RGB, 0)
    mesh.add_quads(
        np.array(
            [
                [
                    [x0, WALL_HEIGHT_M, z0],
                    [x1, WALL_HEIGHT_M, z0],
                    [x1, WALL_HEIGHT_M, z1],
                    [x0, WALL_HEIGHT_M, z1],
                ]
            ]
        ),
        CEILING_RGB,
        0,
    )
    mesh.add_grid_walls(walls, frame, 0.0, WALL_HEIGHT_M, WALL_RGB, 0)
    for name in table.gibson_channels:
        cat = table.id_of(name)
        mask = labels == cat
        if not mask.any():
            continue
        bottom, top = OBJECT_HEIGHTS_M[name]
        mesh.add_grid_walls(mask, frame, bottom, top, colors[cat], cat)
        mesh.add_grid_tops(mask, frame, top, colors[cat], cat)
        if bottom > 0:
            mesh.add_grid_tops(mask, frame, bottom, colors[cat], cat)
    goal_cells = {
        g: sem[1 + table.gibson_channels.index(table.goal_names[g])].copy()
        for g in range(len(table.goal_names))
    }
    vertices, vcats = mesh.build()
    return SceneGeometry(
        frame,
        traversable,
        traversable,
        start_cells,
        labels,
        goal_cells,
        vertices,
        vcats,
        WALL_HEIGHT_M,
    )


def load_gibson_maps(maps_file: str | Path) -> list[Scene]:
    """One scene per (Gibson scene, floor) of a SemExp ``*_info.pbz2`` file."""
    path = Path(maps_file)
    raw = read_maps_file(path)
    scenes = []
    for name in sorted(raw):
        floors = raw[name]
        if not isinstance(floors, dict) or not floors:
            raise SceneError(path, f"scene {name!r}: expected a dict floor -> map")
        for floor in sorted(floors):
            sem, frame, height = _floor_map(path, str(name), floor, floors[floor])
            if not sem[0].any():
                raise SceneError(path, f"scene {name!r} floor {floor}: no navigable cell")

            def build(sem: np.ndarray = sem, frame: GridFrame = frame) -> SceneGeometry:
                return _build_floor(sem, frame)

            scenes.append(
                Scene(
                    str(name), "gibson", str(path), build, floor_id=int(floor), floor_height=height
                )
            )
    return scenes
