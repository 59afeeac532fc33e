"""`AgentView`: the agent state that the harness, the video and the tests read (read-only;
`HROAgent` keeps it up to date). See the `hro_agent` module docstring for the meaning of each
field."""

from __future__ import annotations

from typing import Any

from nav_agent.agent.collisions import CollisionMonitor
from nav_agent.agent.frontier_memory import FrontierMemory
from nav_agent.agent.goals import Goal, GoalTracker
from nav_agent.agent.phases import Phase, PhaseMachine
from nav_agent.agent.timings import StepTimings
from nav_agent.config import AgentConfig
from nav_agent.frontiers import Frontier
from nav_agent.grid import Cells
from nav_agent.mapping import AgentPose, SemanticMap
from nav_agent.policies import Decision, FrontierSelector


class AgentView:
    config: AgentConfig
    semantic_map: SemanticMap
    selector: FrontierSelector
    phases: PhaseMachine
    goals: GoalTracker
    monitor: CollisionMonitor
    memory: FrontierMemory
    target_id: int | None
    target_name: str | None
    steps: int
    decisions: int
    degraded: bool
    stop_reason: str | None
    pose: AgentPose
    pose_cell: tuple[int, int]
    tilt_rad: float
    frontiers: list[Frontier]
    last_decision: Decision | None
    timings: StepTimings

    @property
    def heading_rad(self) -> float:
        return self.pose.heading_rad

    @property
    def phase(self) -> Phase:
        return self.phases.phase

    @property
    def goal(self) -> Goal | None:
        return self.goals.goal

    @property
    def collisions(self) -> int:
        return self.monitor.collisions

    @property
    def stuck(self) -> bool:
        return self.monitor.stuck

    @property
    def stuck_events(self) -> int:
        return self.monitor.stuck_events

    @property
    def reasoner_calls(self) -> int:
        return self.selector.calls

    @property
    def reasoner_failures(self) -> int:
        return self.selector.failures

    def target_cells(self) -> Cells:
        """Mapped target cells seen in enough frames, without the rejected ones."""
        frames = self.config.planner.target_min_frames
        return self.semantic_map.counted_cells(frames, exclude=self.memory.rejected)

    def summary(self) -> dict[str, Any]:
        return {
            "target": self.target_name,
            "policy": self.config.policy.name,
            "steps": self.steps,
            "decisions": self.decisions,
            "reasoner_calls": self.reasoner_calls,
            "reasoner_failures": self.reasoner_failures,
            "degraded": self.degraded,
            "stuck": self.stuck,
            "stuck_events": self.stuck_events,
            "collisions": self.collisions,
            "stop_reason": self.stop_reason,
            "target_mapped": self.target_cells().shape[0] > 0,
        }
