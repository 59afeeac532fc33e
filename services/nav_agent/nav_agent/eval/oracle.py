"""The `oracle-room` policy's reasoner: true room types from the scene's room polygons.

An upper bound on what room knowledge can buy: instead of inferring P(r | O) from the objects
near a frontier, `OracleRoomReasoner` looks up which rooms the frontier's object window
covers in the house (ProcTHOR `rooms[].floorPolygon`). It satisfies
`nav_agent.contracts.ReasonerClient`, so the agent core never sees the simulator: the harness
builds it and tells it the scene and episode before each episode (`begin_episode`).

For each frontier of a POST /affinity body (method "room") the body carries the window
(`policies.FrontierSelector._body`): its centre [forward, left] in start-frame metres and its
size [along forward, along left]. The window is sampled every `ORACLE_SAMPLE_STEP_M` metres;
each sample that lies in a room polygon counts for that room's type, and

    P_oracle(r | window) = (1 - eps) * n_r / sum_r' n_r' + eps / |R|,  eps = ORACLE_SMOOTHING

(near one-hot: a window inside one room gives that room 1 - eps + eps / |R|). A window with no
sample inside any room has no evidence (uniform). M(target) is the service's knowledge base
and the affinity is the service's eq. 7 (`room_reasoner.domain.equations.room_affinity`), so
only the room inference differs from `hro`.

Source "objects" (policy `oracle-objects`, a diagnostic): only the window's samples that lie on
an instance of one of the frontier's listed object categories count (the window sampled every
`ORACLE_OBJECT_STEP_M`, looked up in the scene's per-category footprint grids), so the answer is
the true room of the objects the agent sent, and a frontier without objects has no evidence.
Between `hro` (P(r | objects) from the LM) and source "window" (the true room of the whole
window, including its unexplored part) it splits the classifier's error from what the objects
cannot tell.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.path import Path as PolygonPath

from nav_agent.categories import load_categories
from nav_agent.eval.episode_loop import start_frame_to_world
from nav_agent.reasoner_client import ReasonerRequestError
from nav_agent.sim import Episode, Scene

ORACLE_SAMPLE_STEP_M = 0.25  # spacing of the window's sample points
ORACLE_OBJECT_STEP_M = 0.05  # spacing for source "objects": one sample per 5 cm cell
ORACLE_SOURCES = ("window", "objects")
ORACLE_SMOOTHING = 0.02  # eps: probability mass spread uniformly over the candidate rooms
ORACLE_INFO = {"model": "oracle (true room types from the room polygons)", "backend": "oracle"}


class OracleUnavailable(ValueError):
    """The scene has no room polygons (Gibson maps): the oracle cannot run there."""


def _reasoner_parts() -> tuple[Sequence[str], Any, Any, Any]:
    """The service's candidate rooms, knowledge base, eq. 6 and eq. 7 (room_reasoner package)."""
    from room_reasoner.config import DEFAULT_ROOMS
    from room_reasoner.domain import equations
    from room_reasoner.domain.knowledge_base import load_default_kb
    from room_reasoner.domain.labels import normalize_label

    return DEFAULT_ROOMS, load_default_kb(), equations, normalize_label


def window_points(
    centre: Sequence[float], size: Sequence[float], step_m: float = ORACLE_SAMPLE_STEP_M
) -> tuple[Any, Any]:
    """Sample points (forward, left) of a window of `size` centred on `centre` (metres)."""
    axes = []
    for c, s in zip(centre, size, strict=True):
        n = max(1, round(s / step_m) + 1)
        axes.append(np.linspace(c - s / 2.0, c + s / 2.0, n))
    fwd, left = np.meshgrid(axes[0], axes[1], indexing="ij")
    return fwd.ravel(), left.ravel()


def room_distribution(
    room_counts: dict[str, int], labels: Sequence[str], eps: float = ORACLE_SMOOTHING
) -> list[float]:
    """P_oracle(r | window) from sample counts per room label (formula in the module doc)."""
    counts = np.array([room_counts.get(r, 0) for r in labels], dtype=np.float64)
    uniform = np.full(len(labels), 1.0 / len(labels))
    if counts.sum() <= 0:
        return [float(x) for x in uniform]
    dist = (1.0 - eps) * counts / counts.sum() + eps * uniform
    return [float(x) for x in dist]


class OracleRoomReasoner:
    """A ReasonerClient answering method "room" from the true room polygons of the episode's
    scene (call `begin_episode` before each episode)."""

    def __init__(self, source: str = "window") -> None:
        """`source`: "window" (policy oracle-room) or "objects" (oracle-objects)."""
        if source not in ORACLE_SOURCES:
            raise ValueError(f"oracle source must be one of {ORACLE_SOURCES}, got {source!r}")
        self.source = source
        rooms, kb, equations, normalize = _reasoner_parts()
        self.labels = tuple(rooms)
        self._kb = kb
        self._eq = equations
        self._normalize = normalize
        self._paths: list[tuple[str, PolygonPath]] = []
        self._episode: Episode | None = None
        self._scene: Scene | None = None
        self.calls = 0

    def begin_episode(self, scene: Scene, episode: Episode) -> None:
        if not scene.rooms:
            raise OracleUnavailable(
                f"the oracle policies need room polygons; scene {scene.name!r} ({scene.kind}) "
                "has none (Gibson maps carry no rooms: use ProcTHOR houses)"
            )
        self._paths = [(self._normalize(t), PolygonPath(np.asarray(p))) for t, p in scene.rooms]
        self._episode = episode
        self._scene = scene

    def info(self) -> dict[str, Any]:
        return dict(ORACLE_INFO)

    def window_rooms(
        self, centre: Sequence[float], size: Sequence[float], objects: Sequence[str] | None = None
    ) -> dict[str, int]:
        """Sample counts per room type of the window (start-frame metres); with `objects`, of
        the samples on an instance of those categories only (source "objects")."""
        if self._episode is None:
            raise ReasonerRequestError(409, "oracle: begin_episode was not called")
        step = ORACLE_SAMPLE_STEP_M if objects is None else ORACLE_OBJECT_STEP_M
        fwd, left = window_points(centre, size, step)
        xs, zs = start_frame_to_world(self._episode, fwd, left)
        pts = np.stack([xs, zs], axis=1)
        free = np.ones(len(pts), dtype=bool) if objects is None else self._on_objects(pts, objects)
        return self._count_rooms(pts, free)

    def _point_polygons(self, pts: np.ndarray) -> np.ndarray:
        """Per world (x, z) point, the index of the first room polygon that holds it (-1: none)."""
        index = np.full(len(pts), -1, dtype=np.int64)
        for k, (_, path) in enumerate(self._paths):
            index[(index < 0) & path.contains_points(pts)] = k
        return index

    def _polygon_counts(self, pts: np.ndarray, free: np.ndarray) -> np.ndarray:
        """Per room polygon of the scene (in its order), how many of the points `pts` (those
        `free` marks) it holds; a point counts once, for the first that holds it."""
        index = self._point_polygons(pts)[free]
        return np.bincount(index[index >= 0], minlength=len(self._paths))

    def _count_rooms(self, pts: np.ndarray, free: np.ndarray) -> dict[str, int]:
        """Room type -> how many of the points `pts` (those `free` marks) lie in a room of that
        type (`_polygon_counts` summed by type)."""
        return self._by_type(self._polygon_counts(pts, free))

    def _by_type(self, polygon_counts: np.ndarray) -> dict[str, int]:
        """Room type -> the summed counts of its polygons (types with a count only)."""
        counts: dict[str, int] = {}
        for (label, _), n in zip(self._paths, polygon_counts, strict=True):
            if n:
                counts[label] = counts.get(label, 0) + int(n)
        return counts

    def _on_objects(self, pts: np.ndarray, objects: Sequence[str]) -> np.ndarray:
        """Which world (x, z) points lie on an instance of one of the named categories."""
        assert self._scene is not None
        geo = self._scene.geometry
        cells = geo.frame.cells_of(pts)
        h, w = geo.frame.shape
        ok = (cells[:, 0] >= 0) & (cells[:, 0] < h) & (cells[:, 1] >= 0) & (cells[:, 1] < w)
        on = np.zeros(len(pts), dtype=bool)
        table = load_categories()
        for name in dict.fromkeys(objects):
            try:
                index = table.target_index(name)
            except KeyError:
                continue  # a label the simulator has no instances of
            grid = geo.goal_cells.get(index)
            if grid is not None:
                on[ok] |= grid[cells[ok, 0], cells[ok, 1]]
        return on

    def _frontier_counts(self, k: int, frontier: dict[str, Any]) -> dict[str, int]:
        """Sample counts per room type of the k-th frontier's window."""
        window = frontier.get("window")
        if not isinstance(window, dict):
            raise ReasonerRequestError(422, f"oracle: frontiers[{k}] has no window")
        objects = list(frontier.get("objects") or []) if self.source == "objects" else None
        return self.window_rooms(window["centre_m"], window["size_m"], objects)

    def affinity(self, body: dict[str, Any]) -> dict[str, Any]:
        if body.get("method", "room") != "room":
            raise ReasonerRequestError(400, "the oracle answers method 'room' only")
        target = str(body["target"])
        kb_rooms = self._kb.rooms_for(target) or ()
        target_rooms = self._eq.target_rooms_from_kb(kb_rooms, self.labels)
        if not target_rooms:
            raise ReasonerRequestError(422, f"oracle: no target rooms for {target!r}")
        dists, evidence = [], []
        for k, frontier in enumerate(body["frontiers"]):
            counts = self._frontier_counts(k, frontier)
            dists.append(room_distribution(counts, self.labels))
            evidence.append(bool(counts))
        self.calls += 1
        affinities = [float(self._eq.room_affinity(d, self.labels, target_rooms)) for d in dists]
        return {
            "target": target,
            "method": "room",
            "target_rooms": list(target_rooms),
            "target_rooms_source": "knowledge_base",
            "labels": list(self.labels),
            "affinities": affinities,
            "normalized": self._eq.normalized_affinities(affinities),
            "distributions": dists,
            "evidence": evidence,
            **ORACLE_INFO,
        }
