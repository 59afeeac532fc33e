"""FMM path planning on the traversable map and the deterministic local policy."""

from nav_agent.planning.fmm import (
    InflatedObstacles,
    clear_around_agent,
    distance_field,
    downsample_any,
    traversable_map,
)
from nav_agent.planning.local_policy import (
    heading_to,
    line_of_sight,
    local_action,
    wrap_angle,
)
from nav_agent.planning.stop_rule import stop_check

__all__ = [
    "InflatedObstacles",
    "clear_around_agent",
    "distance_field",
    "downsample_any",
    "heading_to",
    "line_of_sight",
    "local_action",
    "stop_check",
    "traversable_map",
    "wrap_angle",
]
