"""Room segmentation along real episodes (part of bench/eval_room_segmentation.py).

`nearest` episodes (no language model; start-goal geodesic >= 4 m as in the held-out
protocol) run with the embedded simulator at the harness's default sensor (160 x 120) and
step limit; after every step the agent map's free space (explored, no obstacle, no collision
mark, in its explored bounding box) and its explored mask are kept, and at 25 / 50 / 100 % of
the episode's steps it is segmented as the agent does (`segment_explored_rooms`) and matched
against the true rooms under its cells (nav_agent.eval.room_truth: the cell centres taken to
world x, z through the episode's start pose). Only the free cells the agent has mapped are
evaluated, so a true room counts from `MIN_ROOM_M2` of mapped free floor.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from nav_agent.agent import HROAgent
from nav_agent.config import AgentConfig, RoomSegmentationConfig
from nav_agent.eval.room_truth import RoomMatch, agent_cells_rooms, match_rooms, room_grid
from nav_agent.eval.run_spec import DEFAULT_MAX_STEPS, DEFAULT_RESOLUTION
from nav_agent.grid import BoolGrid, Window
from nav_agent.mapping.room_segmentation import map_free_space, segment_explored_rooms
from nav_agent.sim import Episode, ObjectNavEnv, Scene, SimConfig
from nav_agent.sim.episodes import generate_scene_episodes

FRACTIONS = (0.25, 0.5, 1.0)
MIN_ROOM_M2 = 1.0  # a true room counts from this much evaluated free floor
POLICY = "nearest"
# The ProcTHOR house sets of the room benches (file or folder under the shared data folder),
# and the two the benches tune on; the others are held out.
HOUSE_SETS = {
    "procthor-dev/train": "houses/procthor-dev/train.jsonl.gz",
    "procthor-large/train": "houses/procthor-large/train.jsonl.gz",
    "procthor-dev/val": "houses/procthor-dev/val.jsonl.gz",
    "procthor-dev/test": "houses/procthor-dev/test.jsonl.gz",
    "procthor-apache": "houses/procthor-apache",
}
TUNING_SETS = ("procthor-dev/train", "procthor-large/train")
MIN_GEODESIC_M = 4.0  # as the held-out protocol's episodes (hro-eval --min-geodesic 4)


@dataclass
class Snapshot:
    """The agent map's free space at one step: its window and the (forward, left) metres of
    its cell centres' rows and columns."""

    window: Window
    free: BoolGrid
    fwd: np.ndarray  # per column
    left: np.ndarray  # per row
    step: int
    explored: BoolGrid  # the explored mask
    walls: BoolGrid | None = None  # with `layers`: obstacles and collision marks too


def run_snapshots(
    scene: Scene, episode: Episode, every: int = 1, layers: bool = False
) -> list[Snapshot]:
    """One `nearest` episode; the map's free space after every `every`-th step (and the
    last), with the explored and obstacle masks if `layers`."""
    width, height = DEFAULT_RESOLUTION
    env = ObjectNavEnv(
        scene, episode, SimConfig(width=width, height=height, max_steps=DEFAULT_MAX_STEPS)
    )
    agent = HROAgent(AgentConfig().with_policy(POLICY), None, env.sensor_spec)
    obs = env.reset()
    agent.reset(episode.goal_name, seed=0)
    snaps: list[Snapshot] = []
    done = False
    steps = 0
    while not done:
        obs, done, _ = env.step(agent.act(obs))
        steps += 1
        found = map_free_space(agent.semantic_map)
        if found is None or (steps % every and not done):
            continue
        window, free = found
        r0, r1, c0, c1 = window
        fwd, _ = agent.semantic_map.to_metres(np.zeros(c1 - c0), np.arange(c0, c1))
        _, left = agent.semantic_map.to_metres(np.arange(r0, r1), np.zeros(r1 - r0))
        snap = Snapshot(window, free, fwd, left, steps, agent.semantic_map.explored_mask(window))
        if layers:
            snap.walls = agent.semantic_map.obstacle_mask(window, with_blocked=True)
        snaps.append(snap)
    return snaps


def snapshot_match(
    snap: Snapshot,
    rooms_grid: np.ndarray,
    scene: Scene,
    episode: Episode,
    config: RoomSegmentationConfig,
    cell_size_m: float,
) -> tuple[RoomMatch, np.ndarray, np.ndarray]:
    """Match of one snapshot's segmentation; also its region labels and true rooms."""
    seg = segment_explored_rooms(snap.free, snap.explored, config, cell_size_m)
    fwd = np.broadcast_to(snap.fwd[None, :], snap.free.shape).ravel()
    left = np.broadcast_to(snap.left[:, None], snap.free.shape).ravel()
    truth = agent_cells_rooms(rooms_grid, scene, episode, fwd, left).reshape(snap.free.shape)
    min_cells = round(MIN_ROOM_M2 / (cell_size_m * cell_size_m))
    return match_rooms(seg.labels, truth, snap.free, min_cells), seg.labels, truth


def pick_episodes(scenes: Sequence[Scene], count: int, seed: int) -> list[tuple[Scene, Episode]]:
    """Up to `count` episodes: one per house (in order) of a seeded goal, as many houses as
    needed."""
    out: list[tuple[Scene, Episode]] = []
    for scene in scenes:
        if len(out) >= count:
            break
        episodes = generate_scene_episodes(scene, 1, seed=seed, min_geodesic_m=MIN_GEODESIC_M)
        if episodes:
            rng = np.random.default_rng(seed + len(out))
            out.append((scene, episodes[int(rng.integers(len(episodes)))]))
    return out


def episode_matches(
    scene: Scene, episode: Episode, config: RoomSegmentationConfig, cell_size_m: float
) -> dict[float, RoomMatch]:
    """Matches at each of FRACTIONS of the episode's steps."""
    snaps = run_snapshots(scene, episode)
    grid = room_grid(scene)
    out: dict[float, RoomMatch] = {}
    for frac in FRACTIONS:
        if not snaps:
            break
        snap = snaps[max(0, round(frac * len(snaps)) - 1)]
        out[frac] = snapshot_match(snap, grid, scene, episode, config, cell_size_m)[0]
    return out
