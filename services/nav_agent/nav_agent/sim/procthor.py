"""ProcTHOR houses -> scenes: floors from room polygons, walls with door and window holes cut,
objects (and their children) as oriented boxes sized from the asset table.

Coordinates are taken as they stand in the house JSON (x, z on the floor, y up, floor at y = 0)
and read as the simulator's right-handed world frame; this mirrors the house relative to Unity,
which changes nothing for navigation. Object yaw follows Unity's rotation about +y.
"""

from __future__ import annotations

import gzip
import itertools
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.path import Path as PolygonPath
from scipy import ndimage

from ..categories import load_categories
from .assets import AssetTable, load_asset_table
from .config import AGENT_RADIUS_M, GRID_RESOLUTION_M
from .errors import SceneError
from .geometry import GridFrame, MeshBuilder, disk
from .palette import CEILING_RGB, FLOOR_RGB, WALL_RGB, category_colors
from .scene import LoadReport, Scene, SceneGeometry

GRID_MARGIN_M = 0.5  # empty border around the house on the grid
DEFAULT_WALL_HEIGHT_M = 2.5  # used when a house has no wall polygons
DOOR_SILL_MAX_M = 0.1  # a hole whose bottom is below this is walkable (a door, not a window)
OBSTACLE_MAX_BOTTOM_M = 0.88  # objects starting above the agent's height do not block it
OBSTACLE_MIN_TOP_M = 0.03  # flat things lower than this (rugs) do not block it
WALL_SAMPLE_FRACTION = 0.25  # wall rasterisation samples every res * fraction metres
PLAIN_OBJECT_RGB = (0.6, 0.6, 0.62)  # objects of types outside the category table
HOUSE_SUFFIXES = (".json", ".jsonl", ".json.gz", ".jsonl.gz")


@dataclass(frozen=True)
class WallSpec:
    p0: tuple[float, float]
    p1: tuple[float, float]
    height: float
    holes: tuple[tuple[float, float, float, float], ...]  # (x0, x1, y0, y1) in the wall frame


@dataclass(frozen=True)
class BoxSpec:
    center: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw: float
    category: int
    object_type: str


# ----------------------------------------------------------------------------- parsing


def _xz(point: object, where: str, source: str) -> tuple[float, float]:
    try:
        return float(point["x"]), float(point["z"])  # type: ignore[index]
    except (KeyError, TypeError, ValueError) as exc:
        raise SceneError(source, f"{where}: expected a point with numeric x and z") from exc


def _list_field(house: dict, key: str, source: str, required: bool) -> list:
    value = house.get(key)
    if value is None:
        if required:
            raise SceneError(source, f"missing field {key!r}")
        return []
    if not isinstance(value, list):
        raise SceneError(source, f"field {key!r} must be a list")
    return value


def _parse_walls(house: dict, source: str) -> list[WallSpec]:
    walls_raw = _list_field(house, "walls", source, required=False)
    bases: dict[str, tuple[tuple[float, float], tuple[float, float], float]] = {}
    for k, wall in enumerate(walls_raw):
        where = f"walls[{k}]"
        if not isinstance(wall, dict) or not isinstance(wall.get("polygon"), list):
            raise SceneError(source, f"{where}: expected an object with a polygon list")
        poly = wall["polygon"]
        try:
            ys = [float(p["y"]) for p in poly]
        except (KeyError, TypeError, ValueError) as exc:
            raise SceneError(source, f"{where}.polygon: points need numeric y") from exc
        if len(poly) < 3:
            raise SceneError(source, f"{where}.polygon: needs at least 3 corners")
        height = max(ys)
        base = [_xz(p, f"{where}.polygon", source) for p, y in zip(poly, ys, strict=True)]
        base = [b for b, y in zip(base, ys, strict=True) if y < height / 2]
        if len(base) < 2 or height <= 0:
            raise SceneError(source, f"{where}.polygon: needs two floor corners and a height")
        bases[str(wall.get("id", k))] = (base[0], base[1], height)
    holes: dict[str, list[tuple[float, float, float, float]]] = {w: [] for w in bases}
    for key in ("doors", "windows"):
        for k, item in enumerate(_list_field(house, key, source, required=False)):
            where = f"{key}[{k}]"
            try:
                (a, b) = item["holePolygon"][:2]
                hx0, hx1 = sorted((float(a["x"]), float(b["x"])))
                hy0, hy1 = sorted((float(a["y"]), float(b["y"])))
            except (KeyError, TypeError, ValueError) as exc:
                raise SceneError(source, f"{where}.holePolygon: expected two corners") from exc
            ref = bases.get(str(item.get("wall0")))
            for wall_key in ("wall0", "wall1"):
                wid = str(item.get(wall_key))
                if wid not in bases:
                    continue
                p0, p1, _ = bases[wid]
                lo, hi = hx0, hx1
                if ref is not None and wall_key == "wall1" and _reversed(ref, bases[wid]):
                    length = math.dist(p0, p1)
                    lo, hi = length - hx1, length - hx0
                holes[wid].append((lo, hi, hy0, hy1))
    return [WallSpec(p0, p1, h, tuple(holes[w])) for w, (p0, p1, h) in bases.items()]


def _reversed(a: tuple, b: tuple) -> bool:
    """True when wall b runs opposite to wall a (its first corner is a's second)."""
    return math.dist(a[0], b[0]) > math.dist(a[0], b[1])


def _parse_objects(
    house: dict, source: str, assets: AssetTable, report: LoadReport
) -> list[BoxSpec]:
    table = load_categories()
    boxes: list[BoxSpec] = []
    stack = [
        (f"objects[{k}]", o) for k, o in enumerate(_list_field(house, "objects", source, False))
    ]
    stack.reverse()
    while stack:
        where, obj = stack.pop()
        report.objects += 1
        if not isinstance(obj, dict):
            report.skipped.append(f"{where} (not an object)")
            continue
        children = obj.get("children") or []
        if isinstance(children, list):
            stack.extend(
                (f"{where}.children[{k}]", c) for k, c in reversed(list(enumerate(children)))
            )
        asset_id = obj.get("assetId")
        known = assets.lookup(str(asset_id)) if asset_id is not None else None
        object_type: object
        if known is not None:
            object_type, size = known
        else:
            object_type = obj.get("objectType")
            if not isinstance(object_type, str) or object_type not in assets.type_sizes:
                why = (
                    "unknown assetId, no objectType"
                    if object_type is None
                    else (f"unknown assetId and objectType {object_type!r}")
                )
                report.skipped.append(f"{asset_id} ({why})")
                continue
            size = assets.type_sizes[object_type]
            report.kept_by_type_size += 1
        try:
            pos = obj["position"]
            center = (float(pos["x"]), float(pos["y"]), float(pos["z"]))
            yaw = math.radians(float((obj.get("rotation") or {}).get("y", 0.0)))
        except (KeyError, TypeError, ValueError):
            report.skipped.append(f"{asset_id} (no numeric position)")
            continue
        if not all(math.isfinite(v) for v in (*center, yaw)):
            report.skipped.append(f"{asset_id} (non-finite position)")
            continue
        boxes.append(BoxSpec(center, size, yaw, table.procthor_id(object_type), object_type))
        report.kept += 1
    return boxes


def _parse_rooms(house: dict, source: str) -> list[tuple[str, np.ndarray]]:
    rooms = []
    for k, room in enumerate(_list_field(house, "rooms", source, required=True)):
        where = f"rooms[{k}]"
        if not isinstance(room, dict) or not isinstance(room.get("floorPolygon"), list):
            raise SceneError(source, f"{where}: expected an object with a floorPolygon list")
        poly = np.array([_xz(p, f"{where}.floorPolygon", source) for p in room["floorPolygon"]])
        if len(poly) < 3 or not np.isfinite(poly).all():
            raise SceneError(source, f"{where}.floorPolygon: needs 3 or more finite corners")
        rooms.append((str(room.get("roomType", "Room")), poly))
    if not rooms:
        raise SceneError(source, "field 'rooms' is empty")
    return rooms


def scene_from_house(
    house: object, name: str, source: str | Path, assets: AssetTable | None = None
) -> Scene:
    """Validate one house dict now; its geometry is built on first use."""
    source = str(source)
    if not isinstance(house, dict):
        raise SceneError(source, f"house {name!r}: expected a JSON object")
    assets = assets or load_asset_table()
    report = LoadReport()
    rooms = _parse_rooms(house, source)
    walls = _parse_walls(house, source)
    boxes = _parse_objects(house, source, assets, report)

    def build() -> SceneGeometry:
        return _build_house(rooms, walls, boxes)

    return Scene(name, "procthor", source, build, report=report, rooms=rooms)


# ----------------------------------------------------------------------------- building


def _footprint(frame: GridFrame, box: BoxSpec) -> np.ndarray:
    """(K, 2) cells whose centres lie inside the box's oriented footprint (at least one)."""
    cx, _, cz = box.center
    hx, hz = box.size[0] / 2, box.size[2] / 2
    c, s = math.cos(box.yaw), math.sin(box.yaw)
    ext_x = abs(hx * c) + abs(hz * s)
    ext_z = abs(hx * s) + abs(hz * c)
    i0, j0 = frame.cell_of(cx - ext_x, cz - ext_z)
    i1, j1 = frame.cell_of(cx + ext_x, cz + ext_z)
    ii, jj = np.mgrid[i0 : i1 + 1, j0 : j1 + 1]
    px = frame.x0 + (ii + 0.5) * frame.res - cx
    pz = frame.z0 + (jj + 0.5) * frame.res - cz
    # inverse of x' = x c + z s, z' = -x s + z c
    lx = px * c - pz * s
    lz = px * s + pz * c
    inside = (np.abs(lx) <= hx + 1e-6) & (np.abs(lz) <= hz + 1e-6)
    cells = np.stack([ii[inside], jj[inside]], axis=1)
    if len(cells) == 0:
        cells = np.array([frame.cell_of(cx, cz)])
    ok = (cells[:, 0] >= 0) & (cells[:, 0] < frame.shape[0])
    ok &= (cells[:, 1] >= 0) & (cells[:, 1] < frame.shape[1])
    return cells[ok]


def _wall_pieces(wall: WallSpec) -> list[tuple[float, float, float, float]]:
    """Rectangles (x0, x1, y0, y1) of the wall frame left after cutting the holes."""
    length = math.dist(wall.p0, wall.p1)
    holes = [
        (max(0.0, a), min(length, b), max(0.0, c), min(wall.height, d))
        for a, b, c, d in wall.holes
        if b > a and d > c
    ]
    xs = sorted({0.0, length, *(h[0] for h in holes), *(h[1] for h in holes)})
    pieces = []
    for xa, xb in itertools.pairwise(xs):
        if xb - xa < 1e-6:
            continue
        mid = (xa + xb) / 2
        cuts = sorted((c, d) for a, b, c, d in holes if a <= mid <= b)
        y = 0.0
        for c, d in cuts:
            if c > y:
                pieces.append((xa, xb, y, c))
            y = max(y, d)
        if y < wall.height:
            pieces.append((xa, xb, y, wall.height))
    return pieces


def _add_walls(mesh: MeshBuilder, walls: list[WallSpec], frame: GridFrame) -> np.ndarray:
    """Add the wall pieces to the mesh; returns the wall lines' cells minus door openings."""
    res = GRID_RESOLUTION_M
    wall_cells = np.zeros(frame.shape, dtype=bool)
    for wall in walls:
        (ax, az), (bx, bz) = wall.p0, wall.p1
        length = math.dist(wall.p0, wall.p1)
        if length < 1e-6:
            continue
        ux, uz = (bx - ax) / length, (bz - az) / length
        quads = [
            [
                [ax + ux * xa, ya, az + uz * xa],
                [ax + ux * xb, ya, az + uz * xb],
                [ax + ux * xb, yb, az + uz * xb],
                [ax + ux * xa, yb, az + uz * xa],
            ]
            for xa, xb, ya, yb in _wall_pieces(wall)
        ]
        mesh.add_quads(np.array(quads), WALL_RGB, 0)
        # Obstacle line, minus door openings.
        t = np.arange(0.0, length + 1e-9, res * WALL_SAMPLE_FRACTION)
        doors = [(a, b) for a, b, c, _ in wall.holes if c <= DOOR_SILL_MAX_M]
        keep = np.ones(len(t), dtype=bool)
        for a, b in doors:
            keep &= ~((t > a) & (t < b))
        pts = np.stack([ax + ux * t[keep], az + uz * t[keep]], axis=1)
        cells = frame.cells_of(pts)
        wall_cells[cells[:, 0], cells[:, 1]] = True
    return wall_cells


def _add_boxes(
    mesh: MeshBuilder, boxes: list[BoxSpec], frame: GridFrame, obstacles: np.ndarray
) -> tuple[np.ndarray, dict[int, np.ndarray]]:
    """Add the boxes to the mesh, the low ones to `obstacles`; returns each cell's category and
    each target's cells by target index (the six goals always, other categories if present)."""
    table, shape, colors = load_categories(), frame.shape, category_colors()
    labels = np.zeros(shape, dtype=np.int16)
    goal_cells = {g: np.zeros(shape, dtype=bool) for g in range(len(table.goal_names))}
    goal_of_id = {table.id_of(name): g for g, name in enumerate(table.target_names)}
    for box in boxes:
        color = colors[box.category] if box.category else PLAIN_OBJECT_RGB
        mesh.add_box(box.center, box.size, box.yaw, color, box.category)
        cells = _footprint(frame, box)
        bottom = box.center[1] - box.size[1] / 2
        top = box.center[1] + box.size[1] / 2
        if bottom < OBSTACLE_MAX_BOTTOM_M and top > OBSTACLE_MIN_TOP_M:
            obstacles[cells[:, 0], cells[:, 1]] = True
        if box.category:
            labels[cells[:, 0], cells[:, 1]] = box.category
            if box.category in goal_of_id:  # a target's grid is made at its first instance
                mask = goal_cells.setdefault(goal_of_id[box.category], np.zeros(shape, bool))
                mask[cells[:, 0], cells[:, 1]] = True
    return labels, goal_cells


def _build_house(
    rooms: list[tuple[str, np.ndarray]], walls: list[WallSpec], boxes: list[BoxSpec]
) -> SceneGeometry:
    res = GRID_RESOLUTION_M
    corners = np.concatenate([poly for _, poly in rooms])
    lo = corners.min(axis=0) - GRID_MARGIN_M
    hi = corners.max(axis=0) + GRID_MARGIN_M
    shape = (math.ceil((hi[0] - lo[0]) / res), math.ceil((hi[1] - lo[1]) / res))
    frame = GridFrame(float(lo[0]), float(lo[1]), res, shape)
    xs, zs = frame.cell_centers()
    centers = np.stack(np.meshgrid(xs, zs, indexing="ij"), axis=-1).reshape(-1, 2)
    floor = np.zeros(shape, dtype=bool)
    for _, poly in rooms:
        floor |= PolygonPath(poly).contains_points(centers).reshape(shape)
    wall_height = max((w.height for w in walls), default=DEFAULT_WALL_HEIGHT_M)

    mesh = MeshBuilder()
    mesh.add_grid_tops(floor, frame, 0.0, FLOOR_RGB, 0)
    mesh.add_grid_tops(floor, frame, wall_height, CEILING_RGB, 0)
    wall_cells = _add_walls(mesh, walls, frame)  # wall lines minus door openings
    obstacles = wall_cells.copy()
    labels, goal_cells = _add_boxes(mesh, boxes, frame, obstacles)

    # A cell is blocked when its centre lies within the agent radius of an obstacle cell's
    # extent (approximated by the cell centre distance <= radius + half a cell).
    clearance_cells = (AGENT_RADIUS_M + res / 2) / res
    blocked = ndimage.binary_dilation(~floor | obstacles, structure=disk(clearance_cells))
    navigable = floor & ~blocked
    # The distance to a goal may cross object footprints and their clearance, not walls.
    objects = (obstacles & ~wall_cells) | (labels > 0)
    reach = floor & ~wall_cells & ndimage.binary_dilation(objects, structure=disk(clearance_cells))
    vertices, vcats = mesh.build()
    return SceneGeometry(
        frame,
        floor,
        navigable,
        navigable.copy(),
        labels,
        goal_cells,
        vertices,
        vcats,
        wall_height,
        reach,
    )


# ----------------------------------------------------------------------------- files


def _read_text(path: Path) -> str:
    try:
        if path.name.endswith(".gz"):
            with gzip.open(path, "rt", encoding="utf-8") as fh:
                return fh.read()
        return path.read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        raise SceneError(path, "file not found") from exc
    except (OSError, EOFError, UnicodeDecodeError) as exc:
        raise SceneError(path, f"cannot read (corrupt or truncated?): {exc}") from exc


def read_house_file(path: str | Path) -> list[tuple[str, dict]]:
    """(name, house dict) for every house in a .json (object or list) or .jsonl[.gz] file."""
    path = Path(path)
    text = _read_text(path)
    stem = path.name
    for suffix in sorted(HOUSE_SUFFIXES, key=len, reverse=True):
        if stem.endswith(suffix):
            stem = stem[: -len(suffix)]
            break
    if ".jsonl" in path.name:
        out: list[tuple[str, dict[str, Any]]] = []
        for line_no, line in enumerate(text.splitlines(), start=1):
            if not line.strip():
                continue
            try:
                out.append((f"{stem}_{len(out)}", json.loads(line)))
            except json.JSONDecodeError as exc:
                raise SceneError(path, f"line {line_no}: not valid JSON ({exc.msg})") from exc
        if not out:
            raise SceneError(path, "no houses in file")
        return out
    try:
        raw = json.loads(text)
    except json.JSONDecodeError as exc:
        raise SceneError(
            path, f"not valid JSON (truncated?): {exc.msg} at line {exc.lineno}"
        ) from exc
    if isinstance(raw, list):
        if not raw:
            raise SceneError(path, "empty list of houses")
        return [(f"{stem}_{k}", h) for k, h in enumerate(raw)]
    return [(stem, raw)]


def house_files(path: str | Path) -> list[Path]:
    path = Path(path)
    if path.is_dir():
        files = sorted(
            p for p in path.rglob("*") if p.is_file() and p.name.endswith(HOUSE_SUFFIXES)
        )
        if not files:
            raise SceneError(path, "folder holds no house files (.json, .jsonl, .jsonl.gz)")
        return files
    if not path.exists():
        raise SceneError(path, "file not found")
    return [path]


def load_houses(path: str | Path, assets: AssetTable | None = None) -> list[Scene]:
    """Scenes of a house .json, a JSON list, a .jsonl(.gz), or a folder of those."""
    scenes = []
    for file in house_files(path):
        for name, house in read_house_file(file):
            scenes.append(scene_from_house(house, name, file, assets))
    return scenes


def example_houses_path() -> Path:
    """The folder of example houses shipped in the package (data/houses)."""
    from importlib import resources

    return Path(str(resources.files("nav_agent").joinpath("data/houses")))


def load_example_houses() -> list[Scene]:
    return load_houses(example_houses_path())
