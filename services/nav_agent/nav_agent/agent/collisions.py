"""Collision detection and the decision to recover or give the goal up.

A forward step that moved the agent less than `collision_displacement_m` is a collision
(the environment's `collided` flag is not needed). After `recovery_after_collisions` in a
row the agent recovers (turns to the freer side, then moves forward); after
`stuck_after_collisions` in a row, or `max_collisions_per_goal` on one goal, recovery has
failed: the goal is given up and the episode is marked `stuck`.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from nav_agent.config import PlannerConfig
from nav_agent.contracts import MOVE_FORWARD, TURN_LEFT, TURN_RIGHT
from nav_agent.mapping import AgentPose, SemanticMap

SIDE_LOOK_M = 0.5  # the freer side: fewer occupied cells within this distance to the side

Verdict = Literal["recover", "give_up"]


class CollisionMonitor:
    def __init__(self, config: PlannerConfig) -> None:
        self.config = config
        self.reset()

    def reset(self) -> None:
        self.collisions = 0  # in this episode
        self.consecutive = 0
        self.stuck = False  # recovery failed at least once
        self.stuck_events = 0

    def collided(self, prev: AgentPose | None, pose: AgentPose, last_action: int | None) -> bool:
        """Whether the last action was a forward step that (almost) did not move the agent."""
        if prev is None or last_action != MOVE_FORWARD:
            return False
        moved = math.hypot(pose.forward_m - prev.forward_m, pose.left_m - prev.left_m)
        if moved >= self.config.collision_displacement_m:
            self.consecutive = 0
            return False
        self.collisions += 1
        self.consecutive += 1
        return True

    def verdict(self, goal_collisions: int, recovering: bool) -> Verdict | None:
        """After a collision: give the goal up, start a recovery, or carry on (None)."""
        p = self.config
        if (
            self.consecutive >= p.stuck_after_collisions
            or goal_collisions >= p.max_collisions_per_goal
        ):
            self.stuck = True
            self.stuck_events += 1
            self.consecutive = 0
            return "give_up"
        if self.consecutive >= p.recovery_after_collisions and not recovering:
            return "recover"
        return None


def freer_side(semantic_map: SemanticMap, pose: AgentPose) -> int:
    """TURN_LEFT or TURN_RIGHT, toward the side with fewer occupied cells within 0.5 m."""
    m = semantic_map
    res = m.config.cell_size_m
    counts = []
    for side in (1.0, -1.0):
        ang = pose.heading_rad + side * math.pi / 2
        s = np.arange(res, SIDE_LOOK_M, res)
        rows, cols = m.to_cells(pose.forward_m + s * math.cos(ang), pose.left_m + s * math.sin(ang))
        counts.append(m.occupied_count(rows, cols))
    return TURN_LEFT if counts[0] <= counts[1] else TURN_RIGHT
