"""ObjectNav episodes in the SemExp/Habitat JSON format: loading, generating, saving.

An episode file is (gzip) JSON ``{"episodes": [...]}``; each episode holds ``episode_id``,
``scene_id`` (``gibson_semantic/NAME.glb`` or a ProcTHOR house name), ``start_position``
[x, y, z] (Habitat world frame, y up), ``start_rotation`` (a quaternion about +y, [w, x, y, z];
[x, y, z, w] is recognised too), ``object_category`` (chair, couch, potted plant, bed, toilet,
tv), ``object_id`` (its index) and ``floor_id``. An open-vocabulary episode (``hro-eval
--targets``) names any other category of the table (``nav_agent/data/categories.json``) in
``object_category``; its ``object_id`` is the target index (6 and up,
``CategoryTable.target_names``).
"""

from __future__ import annotations

import gzip
import json
import math
import zlib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import ndimage

from ..categories import load_categories
from .config import SUCCESS_DISTANCE_M
from .errors import SceneError
from .gibson import load_gibson_maps
from .motion import can_drive_out
from .scene import Scene, geodesic_distance

SEMEXP_GOAL_NAMES = ("chair", "couch", "potted plant", "bed", "toilet", "tv")
MIN_GEODESIC_M = 1.0  # generated starts: geodesic to the goal in (MIN, MAX]
MAX_GEODESIC_M = 30.0
MAX_DRAWS_PER_EPISODE = 20  # start draws per wanted episode before a goal gives fewer
QUAT_ZERO_TOL = 1e-6  # components below this are zero when telling [w,x,y,z] from [x,y,z,w]


@dataclass(frozen=True)
class Episode:
    episode_id: str
    scene: str  # scene name: ProcTHOR house name or Gibson scene (no folder, no .glb)
    goal: int  # target index: 0..5 the Habitat objectgoal, 6+ other categories (target_names)
    start_position: tuple[float, float, float]
    start_heading: float  # radians, counter-clockwise from above; 0 looks along -z
    floor_id: int = 0
    scene_id: str = ""  # as written in the source file
    info: dict = field(default_factory=dict, compare=False)

    @property
    def goal_name(self) -> str:
        return load_categories().target_names[self.goal]

    @property
    def key(self) -> tuple[str, int]:
        return (self.scene, self.floor_id)

    def to_json(self) -> dict:
        half = self.start_heading / 2.0
        return {
            "episode_id": self.episode_id,
            "scene_id": self.scene_id or self.scene,
            "start_position": [float(v) for v in self.start_position],
            "start_rotation": [math.cos(half), 0.0, math.sin(half), 0.0],
            "object_category": target_label(self.goal),
            "object_id": self.goal,
            "floor_id": self.floor_id,
            "info": self.info,
        }


def target_label(target: int) -> str:
    """The episode-file name of a target index: the SemExp name for the six goals (couch),
    the table's name for the others."""
    if target < len(SEMEXP_GOAL_NAMES):
        return SEMEXP_GOAL_NAMES[target]
    return load_categories().target_names[target]


def heading_from_quaternion(q: Sequence[float]) -> float:
    """Yaw about +y of a pure-y rotation given as [w, x, y, z] or [x, y, z, w]."""
    q = [float(v) for v in q]
    if len(q) != 4:
        raise ValueError(f"quaternion needs 4 components, got {len(q)}")
    if abs(q[1]) < QUAT_ZERO_TOL and abs(q[3]) < QUAT_ZERO_TOL:  # [w, 0, y, 0]
        w, y = q[0], q[2]
    elif abs(q[0]) < QUAT_ZERO_TOL and abs(q[2]) < QUAT_ZERO_TOL:  # [0, y, 0, w]
        w, y = q[3], q[1]
    else:
        raise ValueError(f"start_rotation {q} is not a rotation about the y axis")
    heading = 2.0 * math.atan2(y, w)
    return math.atan2(math.sin(heading), math.cos(heading))


def episode_from_json(raw: object, source: str | Path, index: int) -> Episode:
    where = f"episodes[{index}]"
    if not isinstance(raw, dict):
        raise SceneError(source, f"{where}: expected an object")
    table = load_categories()
    try:
        scene_id = str(raw["scene_id"])
        pos = tuple(float(v) for v in raw["start_position"])
        heading = heading_from_quaternion(raw["start_rotation"])
    except (KeyError, TypeError, ValueError) as exc:
        raise SceneError(
            source, f"{where}: bad scene_id/start_position/start_rotation ({exc})"
        ) from exc
    if len(pos) != 3:
        raise SceneError(source, f"{where}: start_position needs 3 numbers")
    goal: int | None = None
    if "object_category" in raw:
        try:
            goal = table.target_index(str(raw["object_category"]))
        except KeyError as exc:
            raise SceneError(source, f"{where}: object_category: {exc.args[0]}") from exc
    if "object_id" in raw:
        try:
            oid = int(raw["object_id"])
        except (TypeError, ValueError) as exc:
            raise SceneError(source, f"{where}: object_id must be an integer") from exc
        if goal is None:
            if not 0 <= oid < len(table.target_names):
                raise SceneError(
                    source, f"{where}: object_id {oid} outside 0..{len(table.target_names) - 1}"
                )
            goal = oid
        elif oid != goal:
            raise SceneError(source, f"{where}: object_id {oid} disagrees with object_category")
    if goal is None:
        raise SceneError(source, f"{where}: needs object_category or object_id")
    name = Path(scene_id).name
    name = name[: -len(".glb")] if name.endswith(".glb") else name
    return Episode(
        episode_id=str(raw.get("episode_id", index)),
        scene=name,
        goal=goal,
        start_position=pos,  # type: ignore[arg-type]
        start_heading=heading,
        floor_id=int(raw.get("floor_id", 0)),
        scene_id=scene_id,
        info=dict(raw.get("info") or {}),
    )


def load_episodes(path: str | Path) -> list[Episode]:
    """Episodes of one (gzip) JSON episode file."""
    path = Path(path)
    try:
        if path.name.endswith(".gz"):
            with gzip.open(path, "rt", encoding="utf-8") as fh:
                raw = json.load(fh)
        else:
            raw = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError as exc:
        raise SceneError(path, "episode file not found") from exc
    except (OSError, EOFError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise SceneError(path, f"cannot read episodes (corrupt or truncated?): {exc}") from exc
    items = raw.get("episodes") if isinstance(raw, dict) else raw
    if not isinstance(items, list):
        raise SceneError(path, "expected {'episodes': [...]} or a list of episodes")
    return [episode_from_json(e, path, k) for k, e in enumerate(items)]


def save_episodes(path: str | Path, episodes: Iterable[Episode]) -> Path:
    """Write episodes as JSON (gzip when the name ends in .gz)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps({"episodes": [e.to_json() for e in episodes]})
    if path.name.endswith(".gz"):
        with gzip.open(path, "wt", encoding="utf-8") as fh:
            fh.write(text)
    else:
        path.write_text(text, encoding="utf-8")
    return path


def _scene_rng(seed: int, scene: Scene) -> np.random.Generator:
    """A generator that depends on the seed and the scene only (not on the scene order)."""
    return np.random.default_rng([seed, zlib.crc32(f"{scene.name}/{scene.floor_id}".encode())])


@dataclass
class GenerationReport:
    """Starts the generator rejected, by rule (docs/SIMULATOR.md gives the counts on ../shared).

    - ``through_wall_cells``: start cells that a straight-line 1 m disk around the goal
      instances would have made valid (that disk reaches the start's area) but whose geodesic
      distance to the goal is infinite: the goal is reachable only through a wall.
    - ``no_drive_out``: drawn starts from which forward steps and turns cannot take the agent
      ``DRIVE_OUT_M`` away (`motion.can_drive_out`); another start is drawn instead, at most
      ``MAX_DRAWS_PER_EPISODE`` draws per wanted episode.
    """

    candidate_cells: int = 0  # start cells within the geodesic range, summed over goals
    through_wall_cells: int = 0
    drawn: int = 0
    no_drive_out: int = 0

    def merge(self, other: GenerationReport) -> None:
        self.candidate_cells += other.candidate_cells
        self.through_wall_cells += other.through_wall_cells
        self.drawn += other.drawn
        self.no_drive_out += other.no_drive_out


def _candidate_starts(
    scene: Scene, goal: int, min_geodesic_m: float, report: GenerationReport
) -> tuple[np.ndarray, np.ndarray]:
    """Start cells (K, 2) whose geodesic distance to the goal lies in (min, MAX], and that
    distance grid; counts the cells only a straight-line region through a wall would allow."""
    geo = scene.geometry
    geodesic = scene.distance_field(goal).goal_distance
    ok = geo.start_cells & np.isfinite(geodesic)
    ok &= (geodesic > max(min_geodesic_m, SUCCESS_DISTANCE_M)) & (geodesic <= MAX_GEODESIC_M)
    disk_region = geo.navigable & (
        ndimage.distance_transform_edt(~geo.goal_cells[goal]) * geo.frame.res <= SUCCESS_DISTANCE_M
    )
    straight = geodesic_distance(geo.navigable, disk_region, geo.frame.res)
    report.through_wall_cells += int(
        (geo.start_cells & np.isfinite(straight) & ~np.isfinite(geodesic)).sum()
    )
    cells = np.argwhere(ok)
    report.candidate_cells += len(cells)
    return cells, geodesic


def generate_scene_episodes(
    scene: Scene,
    per_goal: int,
    seed: int,
    goals: Sequence[int] | None = None,
    scene_id: str | None = None,
    min_geodesic_m: float = MIN_GEODESIC_M,
    report: GenerationReport | None = None,
) -> list[Episode]:
    """Seeded starts for each goal category present (the six, or the target indices in
    `goals`): start cells with geodesic distance to the goal instances in
    (min_geodesic_m, MAX_GEODESIC_M] from which the agent can drive out (see
    `GenerationReport` for the rejections)."""
    rng = _scene_rng(seed, scene)
    report = report if report is not None else GenerationReport()
    geo = scene.geometry
    present = scene.goals_present() if goals is None else scene.targets_present()
    chosen = [g for g in (goals if goals is not None else present) if g in present]
    episodes = []
    for goal in chosen:
        cells, geodesic = _candidate_starts(scene, goal, min_geodesic_m, report)
        kept = 0
        for pick in rng.permutation(len(cells))[: per_goal * MAX_DRAWS_PER_EPISODE].tolist():
            if kept == per_goal:
                break
            i, j = (int(v) for v in cells[pick])
            x, z = geo.frame.center_of(i, j)
            heading = float(rng.uniform(-math.pi, math.pi))
            report.drawn += 1
            if not can_drive_out(geo, x, z, heading):
                report.no_drive_out += 1
                continue
            episodes.append(
                Episode(
                    episode_id=f"{scene.name}:{scene.floor_id}:{target_label(goal)}:{kept}",
                    scene=scene.name,
                    goal=goal,
                    start_position=(round(x, 4), scene.floor_height, round(z, 4)),
                    start_heading=heading,
                    floor_id=scene.floor_id,
                    scene_id=scene_id or scene.name,
                    info={"geodesic_distance": round(float(geodesic[i, j]), 4), "seed": seed},
                )
            )
            kept += 1
    return episodes


def generate_episodes(
    scenes: Iterable[Scene],
    per_goal: int = 1,
    seed: int = 0,
    goals: Sequence[int] | None = None,
    min_geodesic_m: float = MIN_GEODESIC_M,
    report: GenerationReport | None = None,
) -> list[Episode]:
    """Episodes for every scene and every goal category present in it (``per_goal`` each);
    ``min_geodesic_m`` above the default 1 m keeps only harder starts. Rejected starts are
    counted into ``report`` when given."""
    if per_goal < 1:
        raise ValueError("per_goal must be at least 1")
    if not MIN_GEODESIC_M <= min_geodesic_m < MAX_GEODESIC_M:
        raise ValueError(f"min_geodesic_m must lie in [{MIN_GEODESIC_M}, {MAX_GEODESIC_M})")
    out: list[Episode] = []
    for scene in scenes:
        scene_id = f"gibson_semantic/{scene.name}.glb" if scene.kind == "gibson" else None
        out.extend(
            generate_scene_episodes(scene, per_goal, seed, goals, scene_id, min_geodesic_m, report)
        )
    return out


def gibson_episode_path(episodes_dir: str | Path, scene: str) -> Path:
    """``{dir}/content/{scene}_episodes.json.gz`` (or ``{dir}/{scene}_episodes.json.gz``)."""
    base = Path(episodes_dir)
    for candidate in (
        base / "content" / f"{scene}_episodes.json.gz",
        base / f"{scene}_episodes.json.gz",
    ):
        if candidate.exists():
            return candidate
    return base / "content" / f"{scene}_episodes.json.gz"


def select_per_scene(episodes: Iterable[Episode], per_scene: int, seed: int) -> list[Episode]:
    """``per_scene`` episodes of each scene, taken round-robin over its goal categories in a
    seeded order, keeping scene order; a scene with fewer episodes keeps all of them."""
    by_scene: dict[str, dict[int, list[Episode]]] = {}
    for ep in episodes:
        by_scene.setdefault(ep.scene, {}).setdefault(ep.goal, []).append(ep)
    rng = np.random.default_rng(seed)
    chosen: list[Episode] = []
    for goals in by_scene.values():
        queues = [list(goals[g]) for g in rng.permutation(sorted(goals))]
        picked: list[Episode] = []
        while len(picked) < per_scene and any(queues):
            for queue in queues:
                if queue and len(picked) < per_scene:
                    picked.append(queue.pop(0))
        chosen.extend(picked)
    return chosen


def write_gibson_episodes(
    maps_file: str | Path,
    out_dir: str | Path,
    per_goal: int,
    seed: int,
    per_scene: int | None = None,
    min_geodesic_m: float = MIN_GEODESIC_M,
    report: GenerationReport | None = None,
) -> list[Path]:
    """Generate SemExp-format episode files ``out_dir/content/{scene}_episodes.json.gz``
    (at most ``per_scene`` episodes a scene when given, spread over its goals)."""
    episodes = generate_episodes(
        load_gibson_maps(maps_file), per_goal, seed, min_geodesic_m=min_geodesic_m, report=report
    )
    if per_scene is not None:
        episodes = select_per_scene(episodes, per_scene, seed)
    by_scene: dict[str, list[Episode]] = {}
    for ep in episodes:
        by_scene.setdefault(ep.scene, []).append(ep)
    return [
        save_episodes(Path(out_dir) / "content" / f"{name}_episodes.json.gz", eps)
        for name, eps in sorted(by_scene.items())
    ]


def load_gibson(
    maps_file: str | Path, episodes_dir: str | Path | None = None
) -> tuple[list[Scene], list[Episode]]:
    """Scenes of a SemExp maps file and, when a folder is given, the episodes of every scene
    that has a ``content/{scene}_episodes.json.gz`` there. An episode whose floor is not in
    the maps is an error naming the episode file."""
    scenes = load_gibson_maps(maps_file)
    episodes: list[Episode] = []
    if episodes_dir is None:
        return scenes, episodes
    keys = {s.key for s in scenes}
    found = False
    for name in sorted({s.name for s in scenes}):
        path = gibson_episode_path(episodes_dir, name)
        if not path.exists():
            continue
        found = True
        for ep in load_episodes(path):
            if ep.key not in keys:
                raise SceneError(path, f"episode {ep.episode_id}: no map for {ep.key}")
            episodes.append(ep)
    if not found:
        raise SceneError(episodes_dir, "no {scene}_episodes.json.gz for any scene of the maps")
    return scenes, episodes


def scene_index(scenes: Iterable[Scene]) -> dict[tuple[str, int], Scene]:
    """Scenes keyed by (name, floor_id), the key an episode carries (``Episode.key``)."""
    return {s.key: s for s in scenes}
