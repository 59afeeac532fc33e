"""Depth image -> 3D points in the episode-start frame.

Frames. Camera: x right, y down, z along the optical axis (pinhole, square pixels, focal
length from the horizontal field of view, principal point at the image centre). Agent:
(forward, left, up) with the camera `camera_height_m` above the floor, tilted by `tilt_rad`
(positive = looking up). Start frame: (forward, left, up) of the agent's pose at the episode
start; the agent pose is gps = [forward, right] and compass = CCW heading (contract 2), so
left = -right.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from nav_agent.contracts import SensorSpec


@dataclass(frozen=True)
class AgentPose:
    """Agent pose in the start frame: metres forward / left of the start, CCW heading."""

    forward_m: float
    left_m: float
    heading_rad: float

    @classmethod
    def from_obs(cls, gps: np.ndarray, compass: np.ndarray) -> AgentPose:
        g = np.asarray(gps, dtype=np.float64).reshape(-1)
        c = np.asarray(compass, dtype=np.float64).reshape(-1)
        if g.size != 2 or c.size != 1:
            raise ValueError(f"gps must have 2 values and compass 1, got {g.size} and {c.size}")
        return cls(float(g[0]), -float(g[1]), float(c[0]))


@dataclass(frozen=True)
class PointCloud:
    """Valid depth points: start-frame coordinates, agent-frame range/bearing, pixel index."""

    forward: np.ndarray
    left: np.ndarray
    up: np.ndarray
    range_m: np.ndarray  # horizontal distance from the camera
    bearing: np.ndarray  # horizontal angle from the agent's heading, CCW positive
    pixel_index: np.ndarray  # flat index into the (strided) image
    far: np.ndarray  # reading at the max depth: a clipped farther hit, not a surface there


@lru_cache(maxsize=8)
def _pixel_rays(width: int, height: int, focal_px: float, stride: int) -> tuple[np.ndarray, ...]:
    """x/z and y/z of every (strided) pixel centre, flattened row-major."""
    us = (np.arange(0, width, stride, dtype=np.float32) + 0.5 - width / 2.0) / focal_px
    vs = (np.arange(0, height, stride, dtype=np.float32) + 0.5 - height / 2.0) / focal_px
    xz, yz = np.meshgrid(us, vs)
    return xz.ravel(), yz.ravel()


def camera_points(
    depth: np.ndarray,
    cam: SensorSpec,
    tilt_rad: float,
    pose: AgentPose,
    stride: int = 1,
    far_margin_m: float = 0.0,
) -> PointCloud:
    """Valid depth pixels as points (see `PointCloud`); the pixel indices let callers pick the
    matching semantic labels. Depth 0 (no reading) and values outside [min_depth, max_depth]
    are dropped; readings within `far_margin_m` of the max depth are flagged `far` (the
    simulator, like Habitat, clips farther hits to the max depth).
    """
    d = np.asarray(depth, dtype=np.float32)
    if d.ndim == 3:
        d = d[..., 0]
    if d.shape != (cam.height, cam.width):
        raise ValueError(f"depth shape {d.shape} does not match sensor {cam.height}x{cam.width}")
    xz, yz = _pixel_rays(cam.width, cam.height, cam.focal_px, stride)
    z = d[::stride, ::stride].ravel()
    valid = np.flatnonzero((z >= cam.min_depth_m) & (z <= cam.max_depth_m))
    z = z[valid]
    xr = z * xz[valid]
    yd = z * yz[valid]
    ct, st = math.cos(tilt_rad), math.sin(tilt_rad)
    fwd = z * ct + yd * st
    left = -xr
    up = cam.camera_height_m + z * st - yd * ct
    ch, sh = math.cos(pose.heading_rad), math.sin(pose.heading_rad)
    world_f = pose.forward_m + fwd * ch - left * sh
    world_l = pose.left_m + fwd * sh + left * ch
    return PointCloud(
        forward=world_f,
        left=world_l,
        up=up,
        range_m=np.hypot(fwd, left),
        bearing=np.arctan2(left, fwd),
        pixel_index=valid,
        far=z >= cam.max_depth_m - far_margin_m,
    )


def rectangle_ahead(
    pose: AgentPose, start_m: float, depth_m: float, width_m: float, spacing_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Start-frame (forward, left) metres of a grid of points `spacing_m` apart covering the
    depth x width rectangle from `start_m` in front of the agent (flattened)."""
    along = np.arange(start_m, start_m + depth_m + spacing_m / 2, spacing_m)
    across = np.arange(-width_m / 2, width_m / 2 + spacing_m / 2, spacing_m)
    a, x = np.meshgrid(along, across)
    ch, sh = math.cos(pose.heading_rad), math.sin(pose.heading_rad)
    fwd = pose.forward_m + a * ch - x * sh
    left = pose.left_m + a * sh + x * ch
    return fwd.ravel(), left.ravel()


def point_labels(
    semantic: np.ndarray, cam: SensorSpec, stride: int, pixel_index: np.ndarray
) -> np.ndarray:
    """The semantic label of each point (`PointCloud.pixel_index` into the strided image); a
    label image of another shape than the sensor's is a ValueError naming both."""
    sem = np.asarray(semantic)
    if sem.ndim == 3:
        sem = sem[..., 0]
    if sem.shape != (cam.height, cam.width):
        raise ValueError(
            f"semantic shape {sem.shape} does not match sensor {cam.height}x{cam.width}"
        )
    labels: np.ndarray = sem[::stride, ::stride].ravel()[pixel_index]
    return labels
