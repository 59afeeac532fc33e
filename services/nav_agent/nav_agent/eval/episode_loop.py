"""Run one episode: env and agent in a loop until the env says done; optional GIF (its map
panel tints the regions of the agent's room segmentation, read from the map only).

The env is anything that satisfies `nav_agent.contracts.Environment` (the embedded simulator,
a Habitat-Sim wrapper); the video needs the embedded simulator (it draws the top-down map).
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from nav_agent.agent import HROAgent
from nav_agent.contracts import STOP, Environment, Observation
from nav_agent.eval.records import EpisodeRecord, classify_failure, scene_label
from nav_agent.mapping.room_segmentation import segment_map_rooms
from nav_agent.sim import Episode, EpisodeRecorder, ObjectNavEnv

VIDEO_EVERY_N_STEPS = 1  # every step becomes a GIF frame (500 frames at most)


def start_frame_to_world(
    episode: Episode, forward: np.ndarray, left: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Agent start-frame metres (forward, left) -> world (x, z); heading 0 looks along -z."""
    x0, _, z0 = episode.start_position
    h0 = episode.start_heading
    fx, fz = -math.sin(h0), -math.cos(h0)
    lx, lz = -math.cos(h0), math.sin(h0)
    return x0 + forward * fx + left * lx, z0 + forward * fz + left * lz


def world_to_start_frame(
    episode: Episode, xs: np.ndarray, zs: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World (x, z) -> the agent's start-frame metres (forward, left); the inverse of
    `start_frame_to_world` (its two axes are orthonormal)."""
    x0, _, z0 = episode.start_position
    h0 = episode.start_heading
    dx, dz = np.asarray(xs) - x0, np.asarray(zs) - z0
    forward = dx * -math.sin(h0) + dz * -math.cos(h0)
    left = dx * -math.cos(h0) + dz * math.sin(h0)
    return forward, left


def region_overlay(agent: HROAgent, env: ObjectNavEnv, episode: Episode) -> np.ndarray | None:
    """The agent map's room segmentation on the scene's grid (each scene cell takes the
    region of the agent-map cell under its centre; 0 = none), for the video."""
    seg = segment_map_rooms(agent.semantic_map, agent.config.rooms)
    if seg is None or seg.window is None or seg.count == 0:
        return None
    frame = env.scene.geometry.frame
    xs, zs = frame.cell_centers()
    gx, gz = np.meshgrid(xs, zs, indexing="ij")
    fwd, left = world_to_start_frame(episode, gx.ravel(), gz.ravel())
    rows, cols = agent.semantic_map.to_cells(fwd, left)
    r0, r1, c0, c1 = seg.window
    inside = (rows >= r0) & (rows < r1) & (cols >= c0) & (cols < c1)
    out = np.zeros(gx.size, dtype=np.int32)
    out[inside] = seg.labels[rows[inside] - r0, cols[inside] - c0]
    return out.reshape(frame.shape)


def _cells_to_world(
    agent: HROAgent, episode: Episode, cells: list[tuple[int, int]]
) -> list[tuple[float, float]]:
    if not cells:
        return []
    rows = np.array([c[0] for c in cells])
    cols = np.array([c[1] for c in cells])
    fwd, left = agent.semantic_map.to_metres(rows, cols)
    xs, zs = start_frame_to_world(episode, fwd, left)
    return list(zip(xs.tolist(), zs.tolist(), strict=True))


def run_episode(
    env: Environment,
    agent: HROAgent,
    episode: Episode,
    *,
    policy: str,
    video_path: Path | None = None,
) -> EpisodeRecord:
    """Reset env and agent, step until done and return the episode's record."""
    recorder = None
    if video_path is not None:
        if not isinstance(env, ObjectNavEnv):
            raise ValueError("episode videos need the embedded simulator (nav_agent.sim)")
        recorder = EpisodeRecorder(env.scene, episode.goal)
    started = time.perf_counter()
    obs = env.reset()
    # The target by name (contracts.py): any category of the table, not only Habitat's six.
    agent.reset(episode.goal_name, seed=_episode_seed(episode))
    done = False
    called_stop = False
    info: dict[str, Any] = {}
    steps = 0
    while not done:
        action = agent.act(obs)
        called_stop = action == STOP
        obs, done, info = env.step(action)
        steps += 1
        if recorder is not None and steps % VIDEO_EVERY_N_STEPS == 0:
            assert isinstance(env, ObjectNavEnv)
            _add_frame(recorder, env, agent, episode, obs)
    metrics = info["metrics"]
    if recorder is not None and video_path is not None:
        recorder.save_gif(video_path)
        recorder.save_mp4(video_path.with_suffix(".mp4"))
    success = bool(metrics["success"])
    return EpisodeRecord(
        scene=scene_label(episode.scene, episode.floor_id),
        episode_id=str(episode.episode_id),
        target=episode.goal_name,
        success=success,
        spl=float(metrics["spl"]),
        dts=float(metrics["dts"]),
        steps=int(metrics["steps"]),
        path_length=float(metrics["path_length"]),
        start_geodesic=float(metrics["start_geodesic"]),
        reasoner_calls=int(agent.reasoner_calls),
        degraded=bool(agent.degraded),
        failure=classify_failure(success=success, called_stop=called_stop, stuck=agent.stuck),
        collisions=int(metrics["collisions"]),
        stop_reason=str(agent.stop_reason or "") if called_stop else "",
        policy=policy,
        wall_s=round(time.perf_counter() - started, 3),
    )


def _episode_seed(episode: Episode) -> int:
    """A stable per-episode seed (random policy, noisy detector) independent of run order."""
    text = f"{episode.scene}/{episode.floor_id}/{episode.episode_id}"
    return int.from_bytes(text.encode()[-8:].rjust(8, b"\0"), "little") % (2**31 - 1)


def _add_frame(
    recorder: EpisodeRecorder,
    env: ObjectNavEnv,
    agent: HROAgent,
    episode: Episode,
    obs: Observation,
) -> None:
    frontier_cells = [f.point for f in agent.frontiers]
    goal_cells = [agent.goal.point] if agent.goal is not None else []
    frontiers = _cells_to_world(agent, episode, frontier_cells)
    chosen = _cells_to_world(agent, episode, goal_cells)
    recorder.add(
        obs["rgb"],
        env.trajectory,
        env.pose,
        frontiers=frontiers,
        chosen_goal=chosen[0] if chosen else None,
        regions=region_overlay(agent, env, episode),
    )
