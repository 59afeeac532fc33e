"""A loaded scene: lazily built geometry, navigable grid and cached geodesic distance fields."""

from __future__ import annotations

import itertools
import threading
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import skfmm
from scipy import ndimage

from ..categories import load_categories
from .config import GRID_RESOLUTION_M, SUCCESS_DISTANCE_M
from .errors import SceneError
from .geometry import GridFrame

_SCENE_UIDS = itertools.count(1)


@dataclass
class LoadReport:
    """What a loader kept and dropped for one scene."""

    objects: int = 0  # objects (with children) in the source
    kept: int = 0  # rendered as boxes with a category or as plain obstacles
    kept_by_type_size: int = 0  # unknown assetId, sized by their objectType
    skipped: list[str] = field(default_factory=list)  # "assetId (why)" of dropped objects


@dataclass
class SceneGeometry:
    frame: GridFrame
    floor: np.ndarray  # bool grid: floor of the scene (for drawing)
    navigable: np.ndarray  # bool grid: cells the agent's centre may occupy
    start_cells: np.ndarray  # bool grid: cells episodes may start on
    labels: np.ndarray  # int16 grid: category id of object footprints (0 = none)
    goal_cells: dict[int, np.ndarray]  # target index -> bool grid of its instances' footprints
    vertices: np.ndarray  # (N, 6) float32 x, y, z, r, g, b (triangles)
    vertex_categories: np.ndarray  # (N,) int32
    wall_height: float
    # Cells the agent's centre cannot occupy but the distance to a goal may cross on its last
    # metre: object footprints, their clearance and (Gibson) the furniture between an object
    # and the floor. Never walls. None: only the navigable grid and the goal cells.
    reach: np.ndarray | None = None


@dataclass(frozen=True)
class DistanceField:
    """Geodesic distances (metres, inf where unreachable) for one goal category.

    ``goal_distance`` is the FMM distance to the nearest goal instance's cells through the
    navigable grid, plus, within the success distance of the instances, the scene's ``reach``
    cells (the object's own furniture and clearance, never a wall): Habitat's distance to
    goal. The success region is the navigable cells with ``goal_distance <= success
    distance``; ``distance`` = max(0, goal_distance - success distance) is the distance to
    that region (0 inside), used for DTS.
    """

    goal_region: np.ndarray  # bool grid: navigable cells within the success distance
    distance: np.ndarray  # float32 grid: distance to the success region
    goal_distance: np.ndarray  # float32 grid: distance to the goal instances


class Scene:
    """One scene (a ProcTHOR house or a Gibson floor). Geometry is built on first use."""

    def __init__(
        self,
        name: str,
        kind: str,
        source: str,
        build: Callable[[], SceneGeometry],
        floor_id: int = 0,
        report: LoadReport | None = None,
        rooms: list[tuple[str, np.ndarray]] | None = None,
        floor_height: float = 0.0,
    ) -> None:
        self.name = name
        self.kind = kind
        self.source = source
        self.floor_id = floor_id
        self.floor_height = floor_height  # world y of the floor (episode start positions)
        self.report = report or LoadReport()
        self.rooms = rooms or []  # (roomType, (K, 2) x/z polygon) for ProcTHOR houses
        self._build = build
        self._geometry: SceneGeometry | None = None
        self._fields: dict[tuple[int, float], DistanceField] = {}
        self._lock = threading.Lock()
        # Renderer cache key: unique per scene object and geometry build (never reused).
        self.uid = next(_SCENE_UIDS)

    def __repr__(self) -> str:
        return f"Scene({self.name!r}, kind={self.kind!r}, floor={self.floor_id})"

    @property
    def key(self) -> tuple[str, int]:
        return (self.name, self.floor_id)

    @property
    def geometry(self) -> SceneGeometry:
        if self._geometry is None:
            with self._lock:
                if self._geometry is None:
                    try:
                        geo = self._build()
                    except (IndexError, KeyError, TypeError, ValueError) as exc:
                        # a malformed file (e.g. walls or objects outside every floor)
                        raise SceneError(
                            self.source,
                            f"scene {self.name!r}: cannot build its geometry "
                            f"({type(exc).__name__}: {exc}); is the file malformed?",
                        ) from exc
                    if not geo.navigable.any():
                        raise SceneError(self.source, f"scene {self.name!r} has no navigable cell")
                    self._geometry = geo
        return self._geometry

    @property
    def is_built(self) -> bool:
        return self._geometry is not None

    def build(self) -> SceneGeometry:
        return self.geometry

    def goals_present(self) -> list[int]:
        """Goal indices (0..5) with at least one instance in the scene."""
        n_goals = len(load_categories().goal_names)
        return [g for g in self.targets_present() if g < n_goals]

    def targets_present(self) -> list[int]:
        """Target indices (the six goals and, for ProcTHOR, every other category of the
        table, `CategoryTable.target_names`) with at least one instance in the scene."""
        return sorted(g for g, m in self.geometry.goal_cells.items() if m.any())

    def distance_field(
        self, goal_index: int, success_distance_m: float = SUCCESS_DISTANCE_M
    ) -> DistanceField:
        """Geodesic distances to the goal instances and the success region (cached)."""
        key = (goal_index, float(success_distance_m))
        cached = self._fields.get(key)
        if cached is not None:
            return cached
        geo = self.geometry
        instances = geo.goal_cells.get(goal_index)
        if instances is None or not instances.any():
            goal_name = load_categories().target_names[goal_index]
            raise SceneError(self.source, f"scene {self.name!r} has no {goal_name!r}")
        field_ = goal_distance_field(geo, instances, success_distance_m)
        self._fields[key] = field_
        return field_

    def drop_caches(self) -> None:
        """Forget geometry and distance fields (the next use rebuilds them)."""
        self._geometry = None
        self._fields.clear()
        self.uid = next(_SCENE_UIDS)


def goal_distance_field(
    geo: SceneGeometry, instances: np.ndarray, success_distance_m: float = SUCCESS_DISTANCE_M
) -> DistanceField:
    """`DistanceField` of the given goal cells (see there): FMM from the instances through the
    navigable grid and the reach cells within the success distance (straight line) of them."""
    free = geo.navigable.copy()
    if geo.reach is not None:
        near = ndimage.distance_transform_edt(~instances) * geo.frame.res <= success_distance_m
        free |= geo.reach & near
    to_goal = geodesic_distance(free, instances, geo.frame.res)
    region = geo.navigable & (to_goal <= success_distance_m)
    to_region = np.maximum(to_goal - np.float32(success_distance_m), np.float32(0.0))
    return DistanceField(region, to_region.astype(np.float32), to_goal)


def geodesic_distance(
    traversable: np.ndarray, sources: np.ndarray, res: float = GRID_RESOLUTION_M
) -> np.ndarray:
    """FMM distance (metres) from the source cells through traversable cells; inf elsewhere.

    As in the SemExp planner, source cells count as free even when not traversable.
    """
    free = traversable | sources
    if not sources.any():
        return np.full(traversable.shape, np.inf, dtype=np.float32)
    phi = np.ma.MaskedArray(np.ones(traversable.shape), mask=~free)
    phi[sources] = 0.0
    try:
        dist = skfmm.distance(phi, dx=res)
    except ValueError:  # no zero contour reachable
        return np.full(traversable.shape, np.inf, dtype=np.float32)
    out = np.ma.filled(dist.astype(np.float64), np.inf)
    out[sources] = 0.0
    return out.astype(np.float32)
