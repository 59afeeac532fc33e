"""One frontier decision: the frontiers of the planning crop, minus the blacklisted ones,
with their FMM path distances (keeping the reachable), the objects around each, ranked by the
frontier-selection policy (which asks the reasoner for the LM policies).

For `oracle-beyond` each reachable frontier also gets the points of the area beyond it
(`nav_agent.room_beyond.beyond_cells`, in start-frame metres); for `hro-rooms` the map's room
graph is built (`map_room_graph`) and each frontier gets the region it borders and its
same-room / new-room call (`frontier_rooms`); the stage oracles (`nav_agent.stage_oracles`)
get both, and each region's sample points."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from nav_agent.agent.frontier_memory import FrontierMemory
from nav_agent.agent.timings import StepTimings
from nav_agent.beyond_policy import ROOM_POLICIES, RoomContext
from nav_agent.config import FrontierConfig, RoomSegmentationConfig
from nav_agent.frontiers import Frontier, extract_frontiers, window_objects
from nav_agent.mapping import SemanticMap
from nav_agent.mapping.frontier_rooms import frontier_rooms
from nav_agent.mapping.room_graph import map_room_graph
from nav_agent.planning.goal_planner import GoalPlanner
from nav_agent.policies import Decision, FrontierSelector
from nav_agent.reasoner_client import ReasonerError
from nav_agent.room_beyond import beyond_cells
from nav_agent.stage_oracles import (
    TRUE_CALL_ORACLES,
    TRUE_REGION_ORACLES,
    TRUE_SEGMENTATION_ORACLES,
    region_points_m,
    true_room_graph,
)


class FrontierDecider:
    def __init__(
        self,
        semantic_map: SemanticMap,
        planner: GoalPlanner,
        memory: FrontierMemory,
        selector: FrontierSelector,
        config: FrontierConfig,
        category_names: Sequence[str],
        rooms: RoomSegmentationConfig | None = None,
    ) -> None:
        self.map = semantic_map
        self.planner = planner
        self.memory = memory
        self.selector = selector
        self.config = config
        self.category_names = category_names
        self.rooms = rooms or RoomSegmentationConfig()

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
        context = None
        if self.selector.policy.name in ROOM_POLICIES:
            with timings.part("rooms"):
                context = self.room_context(reachable, agent)
        with timings.part("reasoner"):
            return self.selector.choose(reachable, target, context)

    def room_context(self, frontiers: list[Frontier], agent: tuple[int, int]) -> RoomContext:
        """oracle-beyond: each frontier's beyond points; hro-rooms: the room graph and calls;
        the stage oracles: both, and each region's sample points."""
        m = self.map
        name = self.selector.policy.name
        if name == "oracle-beyond" or name in TRUE_CALL_ORACLES:
            self._attach_beyond(frontiers)
        if name == "oracle-beyond":
            return RoomContext(None, agent)
        if name in TRUE_SEGMENTATION_ORACLES:
            try:
                graph = true_room_graph(self.selector.client, m, self.category_names)
            except ReasonerError as exc:
                return RoomContext(None, agent, error=str(exc))
        else:
            graph = map_room_graph(m, self.rooms, self.category_names)
        if graph is None:
            return RoomContext(None, agent)
        h, w = graph.labels.shape
        r0, c0 = graph.origin
        walls = m.obstacle_mask((r0, r0 + h, c0, c0 + w), with_blocked=True)
        calls = frontier_rooms(graph, walls, [f.cells for f in frontiers], m.config.cell_size_m)
        for f, call in zip(frontiers, calls, strict=True):
            f.region, f.opening = call.region, call.opening
        points = None
        if name in TRUE_REGION_ORACLES:
            points = region_points_m(graph, m.to_metres, m.config.cell_size_m)
        return RoomContext(graph, agent, points)

    def _attach_beyond(self, frontiers: list[Frontier]) -> None:
        """Each frontier's beyond points (`room_beyond.beyond_cells`) in start-frame metres."""
        m = self.map
        explored = m.explored_mask((0, m.cells, 0, m.cells))
        for f in frontiers:
            cells = beyond_cells(explored, f.point, m.config.cell_size_m)
            if cells is not None:
                fwd, left = m.to_metres(cells[:, 0], cells[:, 1])
                f.beyond_m = [(float(a), float(b)) for a, b in zip(fwd, left, strict=True)]
