"""One frontier decision: the frontiers of the planning crop, minus the blacklisted ones,
with their FMM path distances (keeping the reachable), the objects around each, ranked by the
frontier-selection policy (which asks the reasoner for the LM policies)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from nav_agent.agent.frontier_memory import FrontierMemory
from nav_agent.agent.timings import StepTimings
from nav_agent.config import FrontierConfig
from nav_agent.frontiers import extract_frontiers, window_objects
from nav_agent.mapping import SemanticMap
from nav_agent.planning.goal_planner import GoalPlanner
from nav_agent.policies import Decision, FrontierSelector


class FrontierDecider:
    def __init__(
        self,
        semantic_map: SemanticMap,
        planner: GoalPlanner,
        memory: FrontierMemory,
        selector: FrontierSelector,
        config: FrontierConfig,
        category_names: Sequence[str],
    ) -> None:
        self.map = semantic_map
        self.planner = planner
        self.memory = memory
        self.selector = selector
        self.config = config
        self.category_names = category_names

    def decide(self, agent: tuple[int, int], target: str, timings: StepTimings) -> Decision:
        m = self.map
        res = m.config.cell_size_m
        with timings.part("frontiers"):
            window = self.planner.crop(agent)
            found = extract_frontiers(
                m.explored_mask(window),
                m.obstacle_mask(window, with_blocked=True),
                self.config,
                res,
            )
            found = self.memory.allowed([f.shifted(window[0], window[2]) for f in found])
            reachable = self.planner.reachable(found, window, agent)
            for f in reachable:
                f.objects = window_objects(
                    m.category_channels, f.point, self.config, res, self.category_names
                )
                fwd, left = m.to_metres(np.array(f.point[0]), np.array(f.point[1]))
                f.position_m = (float(fwd), float(left))
        with timings.part("reasoner"):
            return self.selector.choose(reachable, target)
