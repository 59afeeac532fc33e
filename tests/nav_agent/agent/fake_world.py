"""A tiny ray-cast grid world for the agent's unit tests (not the product simulator).

Walls and objects are full-height columns on a 5 cm grid; the camera is a pinhole with the
contract's defaults. Depth is z-depth (along the optical axis), 0 beyond max depth.
"""

from __future__ import annotations

import math

import numpy as np

from nav_agent.contracts import SensorSpec

CELL = 0.05
CAM_H = 0.88
CEILING = 2.5
AGENT_RADIUS = 0.15


SPEC = SensorSpec(80, 60, camera_height_m=CAM_H)  # the contract's camera, small images


def render(
    solid: np.ndarray,
    labels: np.ndarray,
    x: float,
    y: float,
    heading: float,
    spec: SensorSpec,
    tilt: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Depth (H, W, 1) and semantic (H, W) from world position (x, y) metres (x = col axis,
    y = row axis downward), heading CCW from +x (so +y-up in the image sense)."""
    w, h = spec.width, spec.height
    f = (w / 2) / math.tan(math.radians(spec.hfov_deg) / 2)
    xz = (np.arange(w) + 0.5 - w / 2) / f
    yz = (np.arange(h) + 0.5 - h / 2) / f
    ct, st = math.cos(tilt), math.sin(tilt)
    horiz = ct + yz[:, None] * st + 0 * xz[None, :]  # forward per unit z, (H, W)
    vert = st - yz[:, None] * ct + 0 * xz[None, :]  # upward per unit z
    lateral = np.broadcast_to(xz[None, :], horiz.shape)
    ang = heading - np.arctan2(lateral, horiz)  # pixels to the right turn clockwise
    steps = np.arange(0.0, spec.max_depth_m + 1.0, CELL / 2)
    px = x + np.cos(ang)[..., None] * steps
    py = y - np.sin(ang)[..., None] * steps
    ci = np.clip((px / CELL).astype(int), 0, solid.shape[1] - 1)
    ri = np.clip((py / CELL).astype(int), 0, solid.shape[0] - 1)
    hit = solid[ri, ci]
    first = np.where(hit.any(axis=-1), np.argmax(hit, axis=-1), len(steps) - 1)
    dist = steps[first]
    fr = np.take_along_axis(ri, first[..., None], axis=-1)[..., 0]
    fc = np.take_along_axis(ci, first[..., None], axis=-1)[..., 0]
    lab = labels[fr, fc]
    hnorm = np.sqrt(horiz**2 + lateral**2)
    with np.errstate(divide="ignore", invalid="ignore"):
        z_wall = np.where(hit.any(axis=-1) & (hnorm > 1e-6), dist / hnorm, np.inf)
        z_floor = np.where(vert < -1e-6, CAM_H / -vert, np.inf)
        z_ceil = np.where(vert > 1e-6, (CEILING - CAM_H) / vert, np.inf)
    z = np.minimum(np.minimum(z_wall, z_floor), z_ceil)
    wall_hit = z_wall <= np.minimum(z_floor, z_ceil)
    sem = np.where(wall_hit, lab, 0).astype(np.int32)
    z = np.where((z >= spec.min_depth_m) & (z <= spec.max_depth_m), z, 0.0)
    sem = np.where(z > 0, sem, 0)
    return z[..., None].astype(np.float32), sem


class FakeWorld:
    """Habitat-style env over a grid: actions 0..5, gps/compass relative to the start."""

    def __init__(
        self,
        solid: np.ndarray,
        labels: np.ndarray,
        start: tuple[float, float, float],
        goal_index: int,
        spec: SensorSpec | None = None,
    ) -> None:
        self.solid = solid
        self.labels = labels
        self.start = start
        self.goal_index = goal_index
        self.sensor_spec = spec or SPEC
        self.reset()

    def reset(self) -> dict:
        self.x, self.y, self.heading = self.start
        self.tilt = 0.0
        self.collisions = 0
        return self._obs()

    def _free(self, x: float, y: float) -> bool:
        r = int(AGENT_RADIUS / CELL) + 1
        ci, ri = int(x / CELL), int(y / CELL)
        win = self.solid[max(ri - r, 0) : ri + r + 1, max(ci - r, 0) : ci + r + 1]
        return not win.any()

    def step(self, action: int) -> tuple[dict, bool, dict]:
        collided = False
        if action == 1:
            nx = self.x + 0.25 * math.cos(self.heading)
            ny = self.y - 0.25 * math.sin(self.heading)
            if self._free(nx, ny):
                self.x, self.y = nx, ny
            else:
                collided = True
                self.collisions += 1
        elif action == 2:
            self.heading += math.radians(30)
        elif action == 3:
            self.heading -= math.radians(30)
        elif action == 4:
            self.tilt += math.radians(30)
        elif action == 5:
            self.tilt -= math.radians(30)
        return self._obs(), action == 0, {"collided": collided}

    def _obs(self) -> dict:
        depth, sem = render(
            self.solid, self.labels, self.x, self.y, self.heading, self.sensor_spec, self.tilt
        )
        sx, sy, sh = self.start
        dx, dy = self.x - sx, -(self.y - sy)  # world left = -y
        fwd = dx * math.cos(sh) + dy * math.sin(sh)
        left = -dx * math.sin(sh) + dy * math.cos(sh)
        comp = math.atan2(math.sin(self.heading - sh), math.cos(self.heading - sh))
        return {
            "depth": depth,
            "semantic": sem,
            "rgb": np.zeros((*sem.shape, 3), np.uint8),
            "gps": np.array([fwd, -left], np.float32),
            "compass": np.array([comp], np.float32),
            "objectgoal": np.array([self.goal_index], np.int64),
        }

    def distance_to(self, category_id: int) -> float:
        rows, cols = np.nonzero(self.labels == category_id)
        d = np.hypot(cols * CELL + CELL / 2 - self.x, rows * CELL + CELL / 2 - self.y)
        return float(d.min())


def two_rooms(target_id: int, other_id: int) -> tuple[np.ndarray, np.ndarray]:
    """8 m x 4 m, split by a wall at x = 4 m with a 1 m door; target in the far room."""
    h, w = int(4.0 / CELL), int(8.0 / CELL)
    solid = np.zeros((h, w), bool)
    solid[:2, :] = solid[-2:, :] = True
    solid[:, :2] = solid[:, -2:] = True
    solid[:, 80:82] = True
    solid[30:50, 80:82] = False  # door, y in [1.5, 2.5)
    labels = np.zeros((h, w), np.int32)
    tr = np.s_[8:16, 140:148]  # target box near (7.2 m, 0.6 m)
    solid[tr] = True
    labels[tr] = target_id
    ob = np.s_[60:68, 20:28]  # another object in the start room
    solid[ob] = True
    labels[ob] = other_id
    return solid, labels
