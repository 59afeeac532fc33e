"""The agent's current goal and what is counted per goal.

A goal is a frontier (its point and cells) or the mapped target cells. Progress, the stall at
the approach region and collisions are counted per goal, across re-decisions: a new goal of
the same kind within `SAME_GOAL_M` of the previous one is the same goal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from nav_agent.config import PlannerConfig
from nav_agent.grid import Cells

SAME_GOAL_M = 1.0  # a re-decided goal this close to the last one is the same goal

GoalKind = Literal["frontier", "target"]


@dataclass
class Goal:
    kind: GoalKind
    point: tuple[int, int]  # map cell
    cells: Cells  # (N, 2) map cells


class GoalTracker:
    def __init__(self, config: PlannerConfig, cell_size_m: float) -> None:
        self.config = config
        self.cell_size_m = cell_size_m
        self.reset()

    def reset(self) -> None:
        self.goal: Goal | None = None
        self.steps_since_decision = 0
        self._restart_counts()

    def _restart_counts(self) -> None:
        self.best_distance_m = math.inf
        self.steps_without_progress = 0
        self.stall_steps = 0
        self.collisions = 0

    def set(self, goal: Goal | None) -> None:
        prev = self.goal
        self.goal = goal
        same = (
            goal is not None
            and prev is not None
            and goal.kind == prev.kind
            and math.dist(goal.point, prev.point) * self.cell_size_m <= SAME_GOAL_M
        )
        if not same:  # progress and collisions are counted per goal, across re-decisions
            self._restart_counts()

    def aim_at_target(self, cells: Cells) -> None:
        """Make the mapped target cells the goal (keeping an existing target goal's counts)."""
        if self.goal is None or self.goal.kind != "target":
            self.set(Goal("target", (int(cells[0, 0]), int(cells[0, 1])), cells))
        else:
            self.goal.cells = cells

    def needs_decision(self, interval_steps: int) -> bool:
        """Decide on a frontier now: no goal, a target goal whose cells vanished, or k steps."""
        g = self.goal
        return g is None or g.kind == "target" or self.steps_since_decision >= interval_steps

    def decided(self) -> None:
        self.steps_since_decision = 0

    def tick(self) -> None:
        self.steps_since_decision += 1

    def no_progress(self, distance_m: float) -> bool:
        """Record the distance to the goal; True once it has not shrunk by
        `progress_epsilon_m` for `no_progress_steps` steps."""
        p = self.config
        if distance_m < self.best_distance_m - p.progress_epsilon_m:
            self.best_distance_m = distance_m
            self.steps_without_progress = 0
        else:
            self.steps_without_progress += 1
        return self.steps_without_progress >= p.no_progress_steps

    def stalled(self) -> bool:
        """One more step at the approach region without a stop; True when it is time to give
        the target up (`target_give_up_steps`)."""
        self.stall_steps += 1
        return self.stall_steps >= self.config.target_give_up_steps
