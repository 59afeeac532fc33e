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
from .geometry import GridFrame, disk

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


@dataclass(frozen=True)
class DistanceField:
    """Geodesic distance (metres) to a goal category's success region, inf where unreachable."""

    goal_region: np.ndarray  # bool grid: instances dilated by the success distance
    distance: np.ndarray  # float32 grid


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
        self._fields: dict[int, DistanceField] = {}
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
        """FMM distance to the goal instances dilated by the success distance (cached)."""
        cached = self._fields.get(goal_index)
        if cached is not None:
            return cached
        geo = self.geometry
        instances = geo.goal_cells.get(goal_index)
        if instances is None or not instances.any():
            goal_name = load_categories().target_names[goal_index]
            raise SceneError(self.source, f"scene {self.name!r} has no {goal_name!r}")
        radius = success_distance_m / geo.frame.res
        region = ndimage.binary_dilation(instances, structure=disk(radius))
        field_ = DistanceField(region, geodesic_distance(geo.navigable, region, geo.frame.res))
        self._fields[goal_index] = field_
        return field_

    def drop_caches(self) -> None:
        """Forget geometry and distance fields (the next use rebuilds them)."""
        self._geometry = None
        self._fields.clear()
        self.uid = next(_SCENE_UIDS)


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
