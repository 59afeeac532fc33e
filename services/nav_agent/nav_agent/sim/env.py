"""The Habitat-compatible ObjectNav environment (docs/ARCHITECTURE.md, contract 2)."""

from __future__ import annotations

import math

import numpy as np

from ..contracts import (
    ACTION_NAMES,
    LOOK_DOWN,
    LOOK_UP,
    MOVE_FORWARD,
    STOP,
    TURN_LEFT,
    TURN_RIGHT,
    SensorSpec,
)
from .config import MAX_TILT_DEG, SimConfig
from .episodes import Episode
from .errors import SceneError
from .motion import forward_vector, step_target
from .render import get_renderer
from .scene import Scene


def wrap_angle(a: float) -> float:
    """Angle in (-pi, pi]."""
    a = math.atan2(math.sin(a), math.cos(a))
    return math.pi if a == -math.pi else a


class ObjectNavEnv:
    """One episode in one scene. ``reset()`` -> obs; ``step(action)`` -> (obs, done, info).

    Geometry, the navigable grid, the goal's distance field and the GPU buffers are cached on
    the scene / renderer, so a second env on the same scene resets quickly.
    """

    def __init__(self, scene: Scene, episode: Episode, config: SimConfig | None = None) -> None:
        if episode.scene != scene.name or episode.floor_id != scene.floor_id:
            raise ValueError(
                f"episode {episode.episode_id} is for {episode.key}, not scene {scene.key}"
            )
        self.scene = scene
        self.episode = episode
        self.config = config or SimConfig()
        self._spec = self.config.sensor_spec
        self._done = True
        self.trajectory: list[tuple[float, float]] = []

    @property
    def sensor_spec(self) -> SensorSpec:
        return self._spec

    # ------------------------------------------------------------------ episode
    def reset(self) -> dict[str, np.ndarray]:
        geo = self.scene.geometry
        self._field = self.scene.distance_field(self.episode.goal, self.config.success_distance_m)
        x, _, z = self.episode.start_position
        i, j = geo.frame.cell_of(x, z)
        if not geo.frame.inside(i, j) or not geo.navigable[i, j]:
            raise SceneError(
                self.scene.source,
                f"episode {self.episode.episode_id}: start ({x:.2f}, {z:.2f}) is not navigable",
            )
        d0 = float(self._field.goal_distance[i, j])
        if not math.isfinite(d0):
            raise SceneError(
                self.scene.source,
                f"episode {self.episode.episode_id}: goal {self.episode.goal_name!r} unreachable",
            )
        self._start_distance = d0  # geodesic start -> goal, the SPL's shortest path
        self.x, self.z = float(x), float(z)
        self.heading = wrap_angle(self.episode.start_heading)
        self.tilt = 0.0
        self._x0, self._z0, self._h0 = self.x, self.z, self.heading
        self.steps = 0
        self.collisions = 0
        self.path_length = 0.0
        self._done = False
        self.trajectory = [(self.x, self.z)]
        self.last_observation = self._observe()
        return self.last_observation

    def step(self, action: int | str) -> tuple[dict[str, np.ndarray], bool, dict]:
        if self._done:
            raise RuntimeError("the episode is over (or was never started): call reset()")
        act = self._action_id(action)
        cfg = self.config
        collided = False
        if act == MOVE_FORWARD:
            collided = not self._move(cfg.forward_step_m)
            self.collisions += int(collided)
        elif act == TURN_LEFT:
            self.heading = wrap_angle(self.heading + math.radians(cfg.turn_deg))
        elif act == TURN_RIGHT:
            self.heading = wrap_angle(self.heading - math.radians(cfg.turn_deg))
        elif act in (LOOK_UP, LOOK_DOWN):
            sign = 1.0 if act == LOOK_UP else -1.0
            limit = math.radians(MAX_TILT_DEG)
            self.tilt = min(limit, max(-limit, self.tilt + sign * math.radians(cfg.tilt_deg)))
        self.steps += 1
        stopped = act == STOP
        self._done = stopped or self.steps >= cfg.max_steps
        obs = self._observe()
        self.last_observation = obs
        info: dict = {"pose": self.pose, "collided": collided, "steps": self.steps}
        if self._done:
            info["metrics"] = self.metrics(stopped)
        return obs, self._done, info

    @property
    def done(self) -> bool:
        return self._done

    @property
    def pose(self) -> tuple[float, float, float]:
        """World (x, z, heading)."""
        return (self.x, self.z, self.heading)

    def _action_id(self, action: int | str) -> int:
        if isinstance(action, str):
            if action not in ACTION_NAMES:
                raise ValueError(f"unknown action {action!r}; known: {', '.join(ACTION_NAMES)}")
            return ACTION_NAMES.index(action)
        act = int(action)
        if not 0 <= act < len(ACTION_NAMES):
            raise ValueError(f"action id {action} outside 0..{len(ACTION_NAMES) - 1}")
        return act

    def _move(self, distance: float) -> bool:
        """Move forward if the whole segment stays on navigable cells; False on collision."""
        target = step_target(self.scene.geometry, self.x, self.z, self.heading, distance)
        if target is None:
            return False
        self.x, self.z = target
        self.path_length += distance
        self.trajectory.append((self.x, self.z))
        return True

    # ------------------------------------------------------------------ sensors
    def _observe(self) -> dict[str, np.ndarray]:
        dx, dz = self.x - self._x0, self.z - self._z0
        fx, fz = forward_vector(self._h0)
        rx, rz = -fz, fx  # right of the start heading: (cos h0, -sin h0)
        obs: dict[str, np.ndarray] = {
            "gps": np.array([dx * fx + dz * fz, dx * rx + dz * rz], dtype=np.float32),
            "compass": np.array([wrap_angle(self.heading - self._h0)], dtype=np.float32),
            "objectgoal": np.array([self.episode.goal], dtype=np.int64),
        }
        if self.config.render:
            obs.update(self.render_views())
        return obs

    def render_views(self) -> dict[str, np.ndarray]:
        cfg = self.config
        geo = self.scene.geometry
        renderer = get_renderer(cfg.width, cfg.height, cfg.hfov_deg)
        eye = np.array([self.x, cfg.camera_height_m, self.z])
        rgb, depth, sem = renderer.render(
            self.scene.uid, geo.vertices, geo.vertex_categories, eye, self.heading, self.tilt
        )
        hit = depth > 0
        depth = np.where(hit, np.clip(depth, cfg.min_depth_m, cfg.max_depth_m), 0.0)
        return {"rgb": rgb, "depth": depth.astype(np.float32)[..., None], "semantic": sem}

    # ------------------------------------------------------------------ metrics
    def distance_to_goal(self) -> float:
        """Geodesic distance (m) from the agent to the goal's success region (0 inside): the
        distance to the goal instances minus the success distance."""
        geo = self.scene.geometry
        i, j = geo.frame.cell_of(self.x, self.z)
        return float(self._field.distance[i, j])

    def in_success_region(self) -> bool:
        """Geodesic distance to a goal instance <= the success distance (`DistanceField`)."""
        geo = self.scene.geometry
        i, j = geo.frame.cell_of(self.x, self.z)
        return bool(self._field.goal_region[i, j])

    def metrics(self, stopped: bool) -> dict[str, float | int | bool]:
        success = bool(stopped and self.in_success_region())
        start = self._start_distance
        spl = float(success) * start / max(self.path_length, start)
        return {
            "success": success,
            "spl": spl,
            "dts": 0.0 if success else self.distance_to_goal(),
            "steps": self.steps,
            "path_length": self.path_length,
            "start_geodesic": start,
            "collisions": self.collisions,
        }
