"""What the agent remembers about past goals: frontiers it gave up (blacklisted, skipped by
later decisions within `blacklist_radius_m`) and target cells it rejected (a false
detection, or out of reach: no longer counted as the target)."""

from __future__ import annotations

import numpy as np

from nav_agent.frontiers import Frontier
from nav_agent.grid import Cells


class FrontierMemory:
    def __init__(self, blacklist_radius_cells: float) -> None:
        self.blacklist_radius_cells = blacklist_radius_cells
        self.reset()

    def reset(self) -> None:
        self.blacklist: list[tuple[int, int]] = []
        self.second_chance_used = False
        self.rejected: Cells = np.zeros((0, 2), dtype=np.int64)

    def forget_frontier(self, point: tuple[int, int]) -> None:
        """A frontier reached (without vanishing) or given up: skip it from now on."""
        self.blacklist.append(point)

    def reject_target(self, cells: Cells) -> None:
        self.rejected = np.concatenate([self.rejected, cells])

    def allowed(self, frontiers: list[Frontier]) -> list[Frontier]:
        """The frontiers farther than the blacklist radius from every blacklisted point."""
        if not self.blacklist:
            return frontiers
        pts = np.array(self.blacklist)
        r = self.blacklist_radius_cells
        return [f for f in frontiers if np.min(np.hypot(*(pts - np.array(f.point)).T)) > r]

    def second_chance(self) -> bool:
        """Clear the blacklist once per episode (when no frontier is left); True if done."""
        if self.blacklist and not self.second_chance_used:
            self.blacklist.clear()
            self.second_chance_used = True
            return True
        return False
