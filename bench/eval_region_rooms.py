"""The room of each region on the agent's map from its objects (the `hro-rooms` stage that
classifies regions) against the ProcTHOR room polygons, for several reasoner configurations on
the same regions.

    .venv/bin/python bench/eval_region_rooms.py [--data ../shared/data] [--out DIR]
        [--episodes 30] [--every 25] [--config NAME=KEY:VALUE,...]...

`nearest` episodes as in bench/room_seg_episodes.py (one per house, start-goal geodesic >= 4 m)
on the tuning houses (procthor-dev train, procthor-large train) and the held-out ones
(procthor-dev val, test, procthor-apache). Every `--every` steps (and at the end) the agent's
room graph is built as the agent builds it (`map_room_graph`, default RoomSegmentationConfig)
and two kinds of object lists are formed:

- `agent region`: each region's objects as `hro-rooms` sends them (`region_objects`); its true
  room is the most frequent true room under its free cells (`purity`: that room's share);
- `true room`: for each true room with >= MIN_ROOM_M2 of mapped free floor in the window, the
  mapped categories whose cells lie in that room's polygon, most cells first (the same limit):
  the objects a perfect segmentation and object assignment would send.

Lists without objects are counted apart. Each distinct list is classified once per
configuration through POST /room-distribution (in process). A configuration is reasoner
settings plus the `view` the lists are sent as (VIEW_RULES: "whole"; "partial"; or
"partial-while-open", as PolicyConfig.region_views: partial while the region still touches
unexplored space, a true room while one of its mapped free cells does). Per set, kind and
configuration: top-1 accuracy with a 95 % episode bootstrap interval, mean P(true room), the
NLL of the true room, recall per true room type, and the mean absolute error of the value
`hro-rooms` uses, P(M(target) | list) against [true room in M(target)] for the episode's
target. Writes table.md and results.json.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import room_seg_episodes as eps

from nav_agent.agent import HROAgent
from nav_agent.config import AgentConfig, PolicyConfig, RoomSegmentationConfig
from nav_agent.eval.category_report import PROCTHOR_ROOMS
from nav_agent.eval.paired import cluster_bootstrap_interval
from nav_agent.eval.room_truth import agent_cells_rooms, room_grid
from nav_agent.eval.run_spec import DEFAULT_MAX_STEPS, DEFAULT_RESOLUTION
from nav_agent.mapping.room_graph import (
    RoomGraph,
    boundary_counts,
    map_room_graph,
    near_unknown,
)
from nav_agent.region_rooms import MAX_OBJECTS_PER_REGION, region_objects
from nav_agent.sim import Episode, ObjectNavEnv, Scene, SimConfig, load_houses

REPO = Path(__file__).resolve().parents[1]
DEFAULT_OUT = REPO / "docs" / "results" / "2026-12-25-region-rooms"
SETS = eps.HOUSE_SETS
KINDS = ("agent region", "true room")
MIN_ROOM_M2 = 1.0  # a true room counts from this much mapped free floor in the window
SEED = 7
BOOTSTRAP = 2000
DEFAULT_CONFIGS = (
    "default=",
    "partial-while-open=view:partial-while-open",
    "partial=view:partial",
    "no-label-weights=label_weights:false",
    "smollm2-object_nb=backend:packaged",
)
VIEW_RULES = ("whole", "partial", "partial-while-open")  # config key `view` (request_view)
OPEN_SHARE = PolicyConfig().beyond_explored_share  # a region is open above this frontier share


@dataclass(frozen=True)
class Row:
    """One object list with its true room."""

    set: str
    episode: int  # index of the episode within its set
    step: int
    kind: str  # one of KINDS
    objects: tuple[str, ...]
    truth: str
    purity: float  # share of the list's free cells in its true room (1 for a true room)
    target: str
    open: bool = True  # the region (true room) still touches unexplored space


def parse_config(text: str) -> tuple[str, dict[str, Any]]:
    """'NAME=KEY:VALUE,...' -> (NAME, settings overrides); true / false become booleans."""
    name, sep, rest = text.partition("=")
    if not sep or not name:
        raise ValueError(f"--config must be NAME=KEY:VALUE,..., got {text!r}")
    out: dict[str, Any] = {}
    for item in filter(None, rest.split(",")):
        key, colon, value = item.partition(":")
        if not colon or not key:
            raise ValueError(f"--config {name}: expected KEY:VALUE, got {item!r}")
        out[key] = {"true": True, "false": False}.get(value.lower(), value)
    return name, out


def true_room_objects(
    truth: np.ndarray, channels: np.ndarray, names: Sequence[str], limit: int
) -> dict[int, tuple[str, ...]]:
    """Per true room id (> 0 in `truth`): the categories of `channels` (index i = category
    id i + 1) with cells in it, most cells first (ties in category order), at most `limit`."""
    present = channels.reshape(channels.shape[0], -1) > 0
    rooms = truth.ravel()
    out: dict[int, tuple[str, ...]] = {}
    for k in np.unique(rooms[rooms > 0]):
        counts = present[:, rooms == k].sum(axis=1)
        order = [i for i in np.argsort(-counts, kind="stable") if counts[i] > 0]
        out[int(k)] = tuple(names[i + 1] for i in order[:limit])
    return out


def majority_room(truth: np.ndarray) -> tuple[int, float]:
    """The most frequent room id > 0 among `truth` and its share of those cells; (0, 0.0)
    when none."""
    known = truth[truth > 0]
    if known.size == 0:
        return 0, 0.0
    counts = np.bincount(known)
    k = int(counts.argmax())
    return k, float(counts[k] / known.size)


def frontier_share(mask: np.ndarray, near: np.ndarray) -> float:
    """Share of the mask's boundary cells (an 8-neighbour outside it) within `near`, by the
    agent's own rule for a region's frontier share (mapping/room_graph.boundary_counts); 0 for
    an empty mask."""
    total, frontier = boundary_counts(mask.astype(np.int32), near, 1)
    return float(frontier[1] / total[1]) if total[1] else 0.0


def snapshot_rows(
    graph: RoomGraph,
    truth: np.ndarray,
    free: np.ndarray,
    explored: np.ndarray,
    channels: np.ndarray,
    names: Sequence[str],
    types: Sequence[str | None],
    cell_m: float,
    key: tuple[str, int, int, str],
) -> list[Row]:
    """Both kinds of rows of one snapshot; `truth` (room id + 1 per cell, 0 none), `free`,
    `explored` and `channels` over the graph's window; `types[k - 1]` is room id k's reasoner
    name. A region or a true room (its mapped free cells) is open when the share of its
    boundary cells that touch unexplored space exceeds OPEN_SHARE (`frontier_share`)."""
    set_name, episode, step, target = key
    rows = []
    for region in graph.regions:
        k, purity = majority_room(truth[graph.labels == region.id])
        if k and types[k - 1]:
            room, is_open = str(types[k - 1]), region.frontier_share > OPEN_SHARE
            objects = region_objects(region)
            row = Row(set_name, episode, step, KINDS[0], objects, room, purity, target, is_open)
            rows.append(row)
    min_cells = MIN_ROOM_M2 / (cell_m * cell_m)
    near = near_unknown(explored)
    for k, objects in true_room_objects(truth, channels, names, MAX_OBJECTS_PER_REGION).items():
        mapped = free & (truth == k)
        if types[k - 1] and mapped.sum() >= min_cells:
            room, is_open = str(types[k - 1]), frontier_share(mapped, near) > OPEN_SHARE
            rows.append(Row(set_name, episode, step, KINDS[1], objects, room, 1.0, target, is_open))
    return rows


def episode_rows(scene: Scene, episode: Episode, every: int, key: tuple[str, int]) -> list[Row]:
    """Run one `nearest` episode; the rows of a snapshot every `every` steps and at the end."""
    width, height = DEFAULT_RESOLUTION
    config = SimConfig(width=width, height=height, max_steps=DEFAULT_MAX_STEPS)
    env = ObjectNavEnv(scene, episode, config)
    agent = HROAgent(AgentConfig().with_policy(eps.POLICY), None, env.sensor_spec)
    obs = env.reset()
    agent.reset(episode.goal_name, seed=0)
    grid = room_grid(scene)
    types = [PROCTHOR_ROOMS.get(room_type) for room_type, _ in scene.rooms]
    names = agent.categories.names
    rooms_config = RoomSegmentationConfig()
    out: list[Row] = []
    done, steps = False, 0
    while not done:
        obs, done, _ = env.step(agent.act(obs))
        steps += 1
        m = agent.semantic_map
        graph = None if steps % every and not done else map_room_graph(m, rooms_config, names)
        if graph is None:
            continue
        h, w = graph.labels.shape
        rows, cols = np.mgrid[0:h, 0:w]
        fwd, left = m.to_metres(rows.ravel() + graph.origin[0], cols.ravel() + graph.origin[1])
        truth = agent_cells_rooms(grid, scene, episode, fwd, left).reshape(h, w)
        window = (graph.origin[0], graph.origin[0] + h, graph.origin[1], graph.origin[1] + w)
        free = m.explored_mask(window) & ~m.obstacle_mask(window, with_blocked=True)
        channels = m.category_channels[:, window[0] : window[1], window[2] : window[3]]
        snap_key = (key[0], key[1], steps, episode.goal_name)
        explored = m.explored_mask(window)
        cell = m.config.cell_size_m
        out += snapshot_rows(graph, truth, free, explored, channels, names, types, cell, snap_key)
    return out


def request_view(row: Row, rule: str) -> str:
    """The `view` a row is asked as under a VIEW_RULES rule ("partial-while-open" as the
    agent's PolicyConfig.region_views: partial while the region is open)."""
    if rule not in VIEW_RULES:
        raise ValueError(f"view must be one of {list(VIEW_RULES)}, got {rule!r}")
    if rule == "partial-while-open":
        return "partial" if row.open else "whole"
    return rule


def classify(
    rows: Sequence[Row], overrides: dict[str, Any]
) -> tuple[list[str], list[list[float] | None], dict[str, Any]]:
    """Each distinct non-empty (list, view) classified once by an in-process reasoner with
    these settings overrides (key `view`: the VIEW_RULES rule, default "whole"): (rooms, the
    distribution of each row, None without objects; the service's info)."""
    from nav_agent.reasoner_client import InProcessReasonerClient
    from room_reasoner.config import Settings
    from room_reasoner.inprocess import InProcessReasoner

    overrides = dict(overrides)
    rule = str(overrides.pop("view", "whole"))
    settings = Settings.from_env().with_overrides(**overrides)
    keys = [(r.objects, request_view(r, rule)) for r in rows]
    rooms: list[str] = []
    answers: dict[tuple[tuple[str, ...], str], list[float]] = {}
    with InProcessReasoner(settings) as reasoner:
        client = InProcessReasonerClient(reasoner=reasoner)
        for view in ("whole", "partial"):
            uniq = sorted({o for o, v in keys if o and v == view})
            for start in range(0, len(uniq), 64):  # the service's limit of entries per request
                chunk = uniq[start : start + 64]
                body = {"frontiers": [{"objects": list(o)} for o in chunk], "view": view}
                answer = client.room_distribution(body)
                if answer.get("view") != view:  # e.g. a backend without a partial-view fit
                    raise RuntimeError(f"asked for {view} views, served {answer.get('view')!r}")
                rooms = [str(r) for r in answer["rooms"]]
                dists = zip(chunk, answer["distributions"], strict=True)
                answers.update(((o, view), d) for o, d in dists)
        info = client.info()
    return rooms, [answers[k] if k[0] else None for k in keys], info


def target_rooms(targets: Sequence[str]) -> dict[str, list[str]]:
    """M(target) per target from the default reasoner (its knowledge base)."""
    from nav_agent.reasoner_client import InProcessReasonerClient
    from room_reasoner.inprocess import InProcessReasoner

    out = {}
    with InProcessReasoner() as reasoner:
        client = InProcessReasonerClient(reasoner=reasoner)
        for t in sorted(set(targets)):
            body = {"target": t, "frontiers": [{"objects": []}], "method": "room"}
            out[t] = [str(r) for r in client.affinity(body)["target_rooms"]]
    return out


def episode_bootstrap(episodes: np.ndarray, hits: np.ndarray, seed: int = 0) -> list[float]:
    """95 % percentile interval of the mean of `hits`, resampling whole episodes."""
    return list(cluster_bootstrap_interval(hits, episodes, BOOTSTRAP, seed))


def score(
    rows: Sequence[Row],
    dists: Sequence[list[float] | None],
    rooms: Sequence[str],
    m_target: dict[str, list[str]],
) -> dict[str, Any]:
    """Top-1 (with its episode interval), mean P(true), NLL of the true room, recall per true
    room and the value's mean absolute error over the rows with objects (`dists[i]`: row i's
    distribution); `empty`: the share without objects."""
    scored = [r for r in rows if r.objects]
    if not scored:
        return {"n": 0, "empty": 1.0 if rows else 0.0}
    p = np.array([d for r, d in zip(rows, dists, strict=True) if r.objects])
    truth = np.array([rooms.index(r.truth) for r in scored])
    hits = p.argmax(axis=1) == truth
    in_m = np.array([[room in m_target[r.target] for room in rooms] for r in scored])
    value = (p * in_m).sum(axis=1)
    value_true = in_m[np.arange(len(scored)), truth]
    recall = {rooms[k]: float(hits[truth == k].mean()) for k in sorted(set(truth.tolist()))}
    return {
        "n": len(scored),
        "empty": 1.0 - len(scored) / len(rows),
        "top1": float(hits.mean()),
        "top1_95": episode_bootstrap(np.array([r.episode for r in scored]), hits),
        "p_true": float(p[np.arange(len(scored)), truth].mean()),
        "nll": float(-np.log(np.maximum(p[np.arange(len(scored)), truth], 1e-12)).mean()),
        "value_mae": float(np.abs(value - value_true).mean()),
        "recall": recall,
    }


def collect(data: Path, episodes: int, every: int) -> list[Row]:
    rows: list[Row] = []
    for set_name, rel in SETS.items():
        scenes = load_houses(data / rel)
        for i, (scene, episode) in enumerate(eps.pick_episodes(scenes, episodes, seed=SEED)):
            rows += episode_rows(scene, episode, every, (set_name, i))
            print(f"{set_name} {i + 1}: {scene.name}, {len(rows)} rows", flush=True)
    return rows


def table(results: dict[str, Any]) -> str:
    lines = [
        "| set | kind | configuration | lists | without objects | top-1 [95 %] | P(true) "
        "| NLL | value MAE | recall per true room |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for key, res in results.items():
        set_name, kind, config = key.split(" | ")
        if not res["n"]:
            continue
        lo, hi = res["top1_95"]
        recall = ", ".join(f"{room} {v:.2f}" for room, v in res["recall"].items())
        lines.append(
            f"| {set_name} | {kind} | {config} | {res['n']} | {res['empty']:.2f} | "
            f"{res['top1']:.3f} [{lo:.3f}, {hi:.3f}] | {res['p_true']:.3f} | "
            f"{res['nll']:.3f} | {res['value_mae']:.3f} | {recall} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=REPO.parent / "shared" / "data")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    parser.add_argument("--episodes", type=int, default=30, help="episodes (houses) per set")
    parser.add_argument("--every", type=int, default=25, help="steps between snapshots")
    parser.add_argument("--config", action="append", help="NAME=KEY:VALUE,... (repeatable)")
    args = parser.parse_args(argv)
    if not (args.data / "houses").is_dir():
        parser.error(f"--data {args.data}: no houses/ folder (the shared ProcTHOR houses)")
    if args.episodes < 1 or args.every < 1:
        parser.error("--episodes and --every must be >= 1")
    try:
        configs = [parse_config(c) for c in args.config or DEFAULT_CONFIGS]
    except ValueError as exc:
        parser.error(str(exc))
    rows = collect(args.data, args.episodes, args.every)
    m_target = target_rooms([r.target for r in rows])
    results: dict[str, Any] = {}
    info: dict[str, Any] = {}
    for name, overrides in configs:
        rooms, dists, info[name] = classify(rows, overrides)
        for set_name in SETS:
            for kind in KINDS:
                pick = [i for i, r in enumerate(rows) if r.set == set_name and r.kind == kind]
                sel, sel_dists = [rows[i] for i in pick], [dists[i] for i in pick]
                results[f"{set_name} | {kind} | {name}"] = score(sel, sel_dists, rooms, m_target)
    args.out.mkdir(parents=True, exist_ok=True)
    meta = {"episodes": args.episodes, "every": args.every, "seed": SEED, "rows": len(rows)}
    payload = {"settings": meta, "configs": dict(configs), "services": info, "results": results}
    (args.out / "results.json").write_text(json.dumps(payload, indent=1) + "\n")
    (args.out / "table.md").write_text(table(results))
    print(table(results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
