"""The HRO navigation agent: a short orchestrator over named collaborators.

Usage::

    agent = HROAgent(AgentConfig(), reasoner_client, env.sensor_spec)
    obs = env.reset(); agent.reset(int(obs["objectgoal"][0]))      # or a category name
    while not done:
        obs, done, info = env.step(agent.act(obs))

`reasoner_client` satisfies `nav_agent.contracts.ReasonerClient` (`HTTPReasonerClient`,
`InProcessReasonerClient`) or is None (then LM policies run degraded on mixed criteria).

Each `act(obs)` perceives (pose, collision check, map update) and lets the phase decide
(`agent.phases`): look around, recover, stop, or navigate: approach the mapped target (stop
rule, then the planner toward it) or explore (a frontier decision every k steps through the
policy and the reasoner, then the planner toward the chosen frontier). Collaborators:
`SemanticMap`, `PhaseMachine`, `GoalTracker` (the goal and its per-goal counts),
`CollisionMonitor`, `FrontierMemory` (blacklist, rejected target cells), `GoalPlanner`
(traversable grid, FMM, local policy), `StopRule`, `FrontierSelector` (policy + reasoner).

State the evaluation harness and the video may read after each `act` (read-only):

- `semantic_map`: `SemanticMap`; `.grid` K x M x M uint8 (0 obstacles, 1 explored, 1 + c
  category id c), `.blocked` M x M bool (collision cells), `.cells`, `.config.cell_size_m`.
- `pose_cell`: (row, col) of the agent in map cells; `heading_rad` (CCW, start frame);
  `tilt_rad` (camera tilt tracked from look actions); `phase` (`Phase` of the last step).
- `frontiers`: the candidate `Frontier`s of the last decision (cells, point, area,
  distance_m, objects, mc_score, affinity, score); `goal`: the current `Goal` or None;
  `last_decision`: the last `policies.Decision`.
- `target_name`, `target_id`, `steps`, `decisions`, `reasoner_calls`, `reasoner_failures`,
  `degraded` (some decision fell back to mixed criteria because the reasoner failed),
  `stuck` (a collision recovery failed at least once: the goal was given up after
  `planner.stuck_after_collisions` consecutive or `planner.max_collisions_per_goal`
  collisions), `stuck_events`, `collisions`, `stop_reason` ("target" or "no_frontiers" once
  the agent has chosen STOP), `timings` (seconds of the last step per component: mapping,
  frontiers, rooms (the room graph of hro-rooms), reasoner, planning).
- `summary()`: the above scalars as a JSON-ready dict.

The agent stops (action 0) only when a mapped target cell is within
`planner.stop_distance_m` in straight line of sight (only unlabelled obstacles, i.e. walls,
block it), when an approached target it is about to reject is within
`planner.relaxed_stop_distance_m` in sight (it then stops at the next step), or when no
frontier is left after a full look around (nothing left to explore). STOPPED is final until
the next `reset`.
"""

from __future__ import annotations

import math

from nav_agent.agent.collisions import CollisionMonitor, freer_side
from nav_agent.agent.decisions import FrontierDecider
from nav_agent.agent.frontier_memory import FrontierMemory
from nav_agent.agent.goals import Goal, GoalTracker
from nav_agent.agent.phases import Phase, PhaseMachine
from nav_agent.agent.timings import StepTimings
from nav_agent.agent.view import AgentView
from nav_agent.categories import load_categories
from nav_agent.config import AgentConfig, ConfigError
from nav_agent.contracts import (
    LOOK_DOWN,
    LOOK_UP,
    STOP,
    TURN_LEFT,
    Observation,
    ReasonerClient,
    SensorSpec,
    goal_index,
)
from nav_agent.grid import Cells
from nav_agent.mapping import AgentPose, SemanticMap
from nav_agent.perception import NoisyDetector
from nav_agent.planning.goal_planner import GoalPlanner
from nav_agent.planning.stop_rule import StopRule
from nav_agent.policies import FrontierSelector

LOOK_STEP_RAD = math.radians(30.0)  # look_up / look_down tilt step (contract 2)
MAX_REPLANS_PER_STEP = 3  # goal changes within one step (reached / unreachable goals)


class HROAgent(AgentView):
    def __init__(
        self,
        config: AgentConfig | None = None,
        reasoner: ReasonerClient | None = None,
        sensor_spec: SensorSpec | None = None,
    ) -> None:
        if not isinstance(sensor_spec, SensorSpec):
            raise ConfigError(
                "HROAgent needs the environment's sensor_spec, a nav_agent.contracts.SensorSpec "
                f"(SensorSpec.from_fields converts another description), got {sensor_spec!r}"
            )
        self.config = cfg = config or AgentConfig()
        self.sensor_spec = sensor_spec
        self.categories = load_categories()
        n_cat = self.categories.num_categories
        self.semantic_map = SemanticMap(cfg.map, sensor_spec, n_cat)
        self.detector = NoisyDetector(cfg.noise, n_cat) if cfg.noise.enabled else None
        self.selector = FrontierSelector(cfg.policy, cfg.frontiers, reasoner)
        self.planner = GoalPlanner(self.semantic_map, cfg.planner)
        self.stop_rule = StopRule(self.semantic_map, cfg.planner)
        self.phases = PhaseMachine(cfg.policy.initial_spin_turns)
        self.goals = GoalTracker(cfg.planner, cfg.map.cell_size_m)
        self.monitor = CollisionMonitor(cfg.planner)
        self.memory = FrontierMemory(cfg.frontiers.blacklist_radius_m / cfg.map.cell_size_m)
        self.decider = FrontierDecider(
            self.semantic_map,
            self.planner,
            self.memory,
            self.selector,
            cfg.frontiers,
            self.categories.names,
            cfg.rooms,
        )
        self.target_id = None
        self.target_name = None
        self.reset()

    # ----------------------------------------------------------------- episode state
    def reset(self, target: int | str | None = None, seed: int | None = None) -> None:
        """Start an episode. `target`: goal index 0..5 (Habitat objectgoal) or a category
        name/alias; None reads `objectgoal` from the first observation."""
        self.planner.reset()
        self.selector.reset(seed)
        if self.detector is not None:
            self.detector.reset(seed)
        self._set_target(target)
        self.semantic_map.reset(counted_category=self.target_id)
        for part in (self.phases, self.goals, self.monitor, self.memory):
            part.reset()
        self.steps = 0
        self.decisions = 0
        self.degraded = False
        self.stop_reason = None
        self.pose = AgentPose(0.0, 0.0, 0.0)
        self.pose_cell = (self.semantic_map.centre, self.semantic_map.centre)
        self.tilt_rad = 0.0
        self.frontiers = []
        self.last_decision = None
        self.timings = StepTimings()
        self._prev_pose: AgentPose | None = None
        self._last_action: int | None = None

    def _set_target(self, target: int | str | None) -> None:
        self.target_id = None if target is None else self.categories.resolve_target(target)
        self.target_name = (
            None if self.target_id is None else self.categories.name_of(self.target_id)
        )

    # ----------------------------------------------------------------- the step
    def act(self, obs: Observation) -> int:
        self.timings = StepTimings()
        with self.timings.part("mapping"):
            self._perceive(obs)
        action = self._decide()
        if action == LOOK_UP:
            self.tilt_rad += LOOK_STEP_RAD
        elif action == LOOK_DOWN:
            self.tilt_rad -= LOOK_STEP_RAD
        self._prev_pose = self.pose
        self._last_action = action
        self.steps += 1
        self.goals.tick()
        return action

    def _perceive(self, obs: Observation) -> None:
        for key in ("depth", "gps", "compass"):
            if key not in obs:
                raise KeyError(f"observation lacks {key!r} (contract 2)")
        if self.target_id is None:
            if "objectgoal" not in obs:
                raise KeyError("no target: call reset(target) or give obs['objectgoal']")
            self._set_target(goal_index(obs))
            self.semantic_map.count_category(self.target_id)
        self.pose = AgentPose.from_obs(obs["gps"], obs["compass"])
        self._check_collision()
        semantic = obs.get("semantic")
        if semantic is not None and self.detector is not None:
            semantic = self.detector(semantic, obs["depth"])
        self.semantic_map.update(obs["depth"], semantic, self.pose, self.tilt_rad)
        self.planner.refresh()
        self.pose_cell = self.semantic_map.pose_cell(self.pose)

    def _check_collision(self) -> None:
        prev = self._prev_pose
        if prev is None or not self.monitor.collided(prev, self.pose, self._last_action):
            return
        p = self.config.planner
        self.semantic_map.mark_blocked(
            prev, p.blocked_depth_m, p.blocked_width_m, p.blocked_start_m
        )
        self.planner.refresh()
        self.goals.collisions += 1
        verdict = self.monitor.verdict(self.goals.collisions, self.phases.recovering)
        if verdict == "give_up":  # recovery did not get the agent past this obstacle
            self.phases.cancel_recovery()
            self._drop_goal()
        elif verdict == "recover":
            self.phases.start_recovery(freer_side(self.semantic_map, self.pose))

    # ----------------------------------------------------------------- phases
    def _decide(self) -> int:
        phase = self.phases.at_step_start()
        if phase is Phase.LOOK_AROUND:
            return self.phases.look_around()
        if phase is Phase.STOPPED:
            return self._stop(self.stop_reason or "target")
        if phase is Phase.RECOVER:
            return self.phases.recovery_action()
        for _ in range(MAX_REPLANS_PER_STEP):
            target = self.target_cells()
            if target.shape[0] >= self.config.planner.target_min_cells:
                self.phases.enter(Phase.APPROACH)
                action = self._approach(target)
            else:
                self.phases.enter(Phase.EXPLORE)
                action = self._explore()
            if action is not None:
                return action
        return self._idle()

    def _approach(self, target: Cells) -> int | None:
        with self.timings.part("planning"):
            if self.stop_rule.holds(self.pose_cell, target):
                return self._stop("target")
        self.goals.aim_at_target(target)
        return self._follow_goal()

    def _explore(self) -> int | None:
        if self.goals.needs_decision(self.config.policy.decision_interval_steps):
            self._decide_frontier()
        if self.goals.goal is None:
            return self._idle()
        return self._follow_goal()

    def _idle(self) -> int:
        """No goal: turn in place, then once more with the blacklist cleared, then stop."""
        if self.phases.idle_turn():
            return TURN_LEFT
        if self.memory.second_chance():
            self.phases.restart_idle()
            return TURN_LEFT
        return self._stop("no_frontiers")

    def _stop(self, reason: str) -> int:
        self.stop_reason = reason
        self.phases.stop()
        return STOP

    # ----------------------------------------------------------------- goals
    def _drop_goal(self, remember: bool = True) -> None:
        """Forget the current goal; with `remember`, blacklist a frontier's point or reject a
        target's mapped cells so that later decisions skip them (or, for a target already
        within the relaxed stop distance, stop at the next step)."""
        g = self.goals.goal
        if g is not None and remember:
            relaxed = self.config.planner.relaxed_stop_distance_m
            if g.kind == "frontier":
                self.memory.forget_frontier(g.point)
            elif self.stop_rule.holds(self.pose_cell, g.cells, relaxed):
                self.phases.stop_next()  # as close as the map lets the agent get
            else:
                self.memory.reject_target(g.cells)
        self.goals.set(None)
        self.goals.decided()

    def _follow_goal(self) -> int | None:
        """One action toward the goal, or None when the goal was dropped (re-decide)."""
        with self.timings.part("planning"):
            return self._step_toward_goal()

    def _step_toward_goal(self) -> int | None:
        goal = self.goals.goal
        assert goal is not None
        p = self.config.planner
        path = self.planner.path_to(goal.kind, goal.cells, self.pose_cell)
        if path is None:
            # the map changed since the decision (new obstacles closed the way): decide again
            self._drop_goal(remember=goal.kind == "target")
            return None
        reached = goal.kind == "frontier" and path.distance_m <= p.frontier_reached_m
        if self.goals.no_progress(path.distance_m) or reached:
            self._drop_goal()
            return None
        action = self.planner.next_action(path, self.heading_rad)
        if goal.kind == "target" and (action == STOP or path.distance_m <= 0.0):
            # at the approach region but the stop rule does not hold: look around, and give
            # up on these cells after a while (a false detection, or out of reach)
            if self.goals.stalled():
                self._drop_goal()
                return None
            return TURN_LEFT
        if action == STOP:  # local minimum without reaching the frontier
            self._drop_goal()
            return None
        return action

    def _decide_frontier(self) -> None:
        decision = self.decider.decide(self.pose_cell, self.target_name or "", self.timings)
        self.decisions += 1
        self.degraded |= decision.degraded
        self.last_decision = decision
        self.frontiers = decision.candidates
        self.goals.decided()
        chosen = decision.frontier
        self.goals.set(None if chosen is None else Goal("frontier", chosen.point, chosen.cells))
        if chosen is not None:
            self.phases.restart_idle()
