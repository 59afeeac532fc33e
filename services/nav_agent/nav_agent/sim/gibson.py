"""Gibson SemExp top-down maps (``{split}_info.pbz2``) -> 3-D scenes.

The 2-D maps carry no heights, so the 3-D world uses these choices:
- floor at y = 0, a ceiling at ``WALL_HEIGHT_M``;
- cells farther than ``WALL_OFFSET_CELLS`` from the traversable map are full-height walls
  (the traversable map is channel 0 dilated by 2 cells, the benchmark's definition), except
  support cells (below);
- support: many objects (most tvs, many plants and toilets) sit a few cells away from the
  floor, on cells that carry no label and no floor: the furniture they stand on (a tv stand, a
  cabinet, a shelf) as the map's projection saw it. The unlabelled non-floor cells *between*
  an object and the floor (``d_object + d_floor <= gap + SUPPORT_SLACK_CELLS``, gap = the
  object's distance to the traversable map, at most ``SUPPORT_MAX_GAP_M``) and the cells under
  objects that stand on something (``STACKED``) are support: no wall stands there, and
  beyond the ``WALL_OFFSET_CELLS`` margin (which stays empty, as beside any wall) and under
  stacked objects they are boxes ``SUPPORT_HEIGHT_M`` high, so the camera sees the object over
  them instead of a full-height wall in front of it;
- object cells: each channel (1..15) gets its own boxes between the heights in
  ``OBJECT_HEIGHTS_M``, so overlapping channels do not hide each other (a tv whose cells lie
  inside a chair's is still drawn). A ``STACKED`` object whose cells lie on another object's
  stands on top of it (its box moves up to that object's top, per connected component).
Collisions use the traversable map, as the benchmark does; the distance to a goal may also cross
object and support cells on its last metre (``SceneGeometry.reach``), never walls.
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
from .palette import CEILING_RGB, FLOOR_RGB, SUPPORT_RGB, WALL_RGB, category_colors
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
    "tv": (0.4, 1.1),  # on its support (SUPPORT_HEIGHT_M), 0.7 m tall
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
SUPPORT_HEIGHT_M = 0.4  # unlabelled furniture between an object and the floor
SUPPORT_MAX_GAP_M = 1.0  # objects farther than this from the traversable map get no support
SUPPORT_SLACK_CELLS = 3.0  # support cells: d_object + d_floor <= gap + this (cells)
# Categories that stand on other furniture: a component lying on another channel's cells
# moves up to that channel's top; one lying on bare cells gets a support box under it.
STACKED = frozenset({"tv", "vase", "cup", "bottle"})
_EIGHT = np.ones((3, 3), dtype=bool)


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


def support_cells(objects: np.ndarray, traversable: np.ndarray, res: float) -> np.ndarray:
    """Unlabelled non-floor cells between each object (8-connected component of ``objects``)
    and the traversable map: ``d_object + d_floor <= gap + SUPPORT_SLACK_CELLS`` with gap the
    component's distance to the floor, for components with gap <= ``SUPPORT_MAX_GAP_M`` (a
    component touching the floor still gets the slits of up to ``SUPPORT_SLACK_CELLS``)."""
    d_floor = ndimage.distance_transform_edt(~traversable)
    dark = ~traversable & ~objects
    support = np.zeros(objects.shape, dtype=bool)
    max_gap = SUPPORT_MAX_GAP_M / res
    lab, _ = ndimage.label(objects, structure=_EIGHT)
    for k, box in enumerate(ndimage.find_objects(lab), start=1):
        if box is None:
            continue
        comp = lab[box] == k
        gap = float(d_floor[box][comp].min())
        if gap > max_gap:  # gap 0 (touching the floor somewhere) still fills narrow slits
            continue
        pad = int(np.ceil(gap + SUPPORT_SLACK_CELLS)) + 1
        r0, c0 = max(0, box[0].start - pad), max(0, box[1].start - pad)
        r1 = min(objects.shape[0], box[0].stop + pad)
        c1 = min(objects.shape[1], box[1].stop + pad)
        mine = lab[r0:r1, c0:c1] == k
        d_obj = ndimage.distance_transform_edt(~mine)
        lens = d_obj + d_floor[r0:r1, c0:c1] <= gap + SUPPORT_SLACK_CELLS
        support[r0:r1, c0:c1] |= lens & dark[r0:r1, c0:c1]
    return support


def _object_boxes(sem: np.ndarray) -> tuple[list[tuple[str, np.ndarray, float, float]], np.ndarray]:
    """(category, cells, bottom, top) boxes of every channel and the cells under stacked
    objects that stand on nothing labelled (they get a support box)."""
    table = load_categories()
    boxes: list[tuple[str, np.ndarray, float, float]] = []
    under_stacked = np.zeros(sem.shape[1:], dtype=bool)
    base_top = np.zeros(sem.shape[1:], dtype=np.float32)  # top of the non-stacked objects
    for channel, name in enumerate(table.gibson_channels, start=1):
        if name not in STACKED and sem[channel].any():
            base_top[sem[channel]] = np.maximum(base_top[sem[channel]], OBJECT_HEIGHTS_M[name][1])
    for channel, name in enumerate(table.gibson_channels, start=1):
        mask = sem[channel]
        if not mask.any():
            continue
        bottom, top = OBJECT_HEIGHTS_M[name]
        if name not in STACKED:
            boxes.append((name, mask, bottom, top))
            continue
        lab, n = ndimage.label(mask, structure=_EIGHT)
        for k in range(1, n + 1):
            comp = lab == k
            below = float(base_top[comp].max())
            if below > bottom:  # stands on another object
                boxes.append((name, comp, below, below + top - bottom))
            else:
                boxes.append((name, comp, bottom, top))
                under_stacked |= comp & (base_top == 0)
    return boxes, under_stacked


def _build_floor(sem: np.ndarray, frame: GridFrame) -> SceneGeometry:
    table = load_categories()
    colors = category_colors()
    start_cells = sem[0]
    traversable = ndimage.binary_dilation(start_cells, structure=disk(TRAVERSABLE_DILATION_CELLS))
    labels = np.zeros(frame.shape, dtype=np.int16)
    for channel in range(MAP_CHANNELS - 1, 0, -1):  # top-down map: lower channels on top
        labels[sem[channel]] = table.id_of(table.gibson_channels[channel - 1])
    objects = np.asarray(sem[1:].any(axis=0), dtype=bool)
    boxes, under_stacked = _object_boxes(sem)
    support = support_cells(objects, traversable, frame.res) | under_stacked
    near = ndimage.binary_dilation(traversable, structure=disk(WALL_OFFSET_CELLS))
    walls = ~near & ~objects & ~support
    # Boxes only where walls could stand (and under stacked objects): the 15 cm margin beside
    # the traversable map stays empty as before, so no new obstacle narrows a passage.
    support_boxes = support & (~near | under_stacked)

    mesh = MeshBuilder()
    x0, z0 = frame.x0, frame.z0
    x1, z1 = x0 + frame.shape[0] * frame.res, z0 + frame.shape[1] * frame.res
    for y, rgb in ((0.0, FLOOR_RGB), (WALL_HEIGHT_M, CEILING_RGB)):
        mesh.add_quads(np.array([[[x0, y, z0], [x1, y, z0], [x1, y, z1], [x0, y, z1]]]), rgb, 0)
    mesh.add_grid_walls(walls, frame, 0.0, WALL_HEIGHT_M, WALL_RGB, 0)
    mesh.add_grid_walls(support_boxes, frame, 0.0, SUPPORT_HEIGHT_M, SUPPORT_RGB, 0)
    mesh.add_grid_tops(support_boxes, frame, SUPPORT_HEIGHT_M, SUPPORT_RGB, 0)
    for name, mask, bottom, top in boxes:
        cat = table.id_of(name)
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
        objects | support,  # the distance to a goal crosses objects and their support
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
