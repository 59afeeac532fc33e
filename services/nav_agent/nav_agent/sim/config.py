"""Simulator settings: agent body, sensor, actions and episode limits (all named constants).

The action ids and the sensor (`SensorSpec`, the camera defaults) belong to the environment
contract and live in `nav_agent.contracts`.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..contracts import CAMERA_HEIGHT_M, HFOV_DEG, MAX_DEPTH_M, MIN_DEPTH_M, SensorSpec

# Agent body, the Habitat ObjectNav challenge value.
AGENT_RADIUS_M = 0.18  # cylinder radius

# Actions.
FORWARD_STEP_M = 0.25
TURN_DEG = 30.0
TILT_DEG = 30.0
MAX_TILT_DEG = 90.0  # the camera tilt saturates at straight up / straight down

# Episodes and metrics (benchmark definitions, docs/gibson-semexp-maps.md).
MAX_EPISODE_STEPS = 500
SUCCESS_DISTANCE_M = 1.0
GRID_RESOLUTION_M = 0.05  # navigable grid cell size (5 cm, as the SemExp maps)
COLLISION_SAMPLE_M = 0.025  # spacing of collision checks along a forward step


@dataclass(frozen=True)
class SimConfig:
    width: int = 640
    height: int = 480
    hfov_deg: float = HFOV_DEG
    camera_height_m: float = CAMERA_HEIGHT_M
    min_depth_m: float = MIN_DEPTH_M
    max_depth_m: float = MAX_DEPTH_M
    agent_radius_m: float = AGENT_RADIUS_M
    forward_step_m: float = FORWARD_STEP_M
    turn_deg: float = TURN_DEG
    tilt_deg: float = TILT_DEG
    max_steps: int = MAX_EPISODE_STEPS
    success_distance_m: float = SUCCESS_DISTANCE_M
    render: bool = True  # False: no rgb/depth/semantic (geometry-only runs, planner tests)

    def __post_init__(self) -> None:
        if self.width < 1 or self.height < 1:
            raise ValueError(f"resolution must be positive, got {self.width}x{self.height}")
        if not 0.0 < self.hfov_deg < 180.0:
            raise ValueError(f"hfov_deg must lie in (0, 180), got {self.hfov_deg}")
        if not 0.0 < self.min_depth_m < self.max_depth_m:
            raise ValueError("need 0 < min_depth_m < max_depth_m")
        if self.max_steps < 1:
            raise ValueError("max_steps must be at least 1")

    @property
    def sensor_spec(self) -> SensorSpec:
        return SensorSpec(
            self.width,
            self.height,
            self.hfov_deg,
            self.camera_height_m,
            self.min_depth_m,
            self.max_depth_m,
        )
