"""The HRO navigation agent: semantic map -> frontiers -> reasoner decision -> FMM -> action.

Usage::

    agent = HROAgent(AgentConfig(), reasoner_client, env.sensor_spec)
    obs = env.reset(); agent.reset(int(obs["objectgoal"][0]))      # or a category name
    while not done:
        obs, done, info = env.step(agent.act(obs))

`reasoner_client` is anything with `affinity(body) -> dict` (`HTTPReasonerClient`,
`InProcessReasonerClient`) or None (then LM policies run degraded on mixed criteria).

State the evaluation harness and the video may read after each `act` (read-only):

- `semantic_map`: `SemanticMap`; `.grid` K x M x M uint8 (0 obstacles, 1 explored, 1 + c
  category id c), `.blocked` M x M bool (collision cells), `.cells`, `.config.cell_size_m`.
- `pose_cell`: (row, col) of the agent in map cells; `heading_rad` (CCW, start frame);
  `tilt_rad` (camera tilt tracked from look actions).
- `frontiers`: the candidate `Frontier`s of the last decision (cells, point, area,
  distance_m, objects, mc_score, affinity, score); `goal`: the current `Goal` or None;
  `last_decision`: the last `policies.Decision`.
- `target_name`, `target_id`, `steps`, `decisions`, `reasoner_calls`, `reasoner_failures`,
  `degraded` (some decision fell back to mixed criteria because the reasoner failed),
  `stuck` (a collision recovery failed at least once: the goal was given up after
  `planner.stuck_after_collisions` consecutive or `planner.max_collisions_per_goal`
  collisions), `stuck_events`, `collisions`, `stop_reason`
  ("target" or "no_frontiers" once the agent has chosen STOP), `timings` (seconds of the
  last step per component: mapping, frontiers, reasoner, planning).
- `summary()`: the above scalars as a JSON-ready dict.

The agent stops (action 0) only when a mapped target cell is within
`planner.stop_distance_m` in straight line of sight (only unlabelled obstacles, i.e. walls,
block it), when an approached target it is about to reject is within
`planner.relaxed_stop_distance_m` in sight, or when no frontier is left after a full look
around (nothing left to explore).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from scipy import ndimage

from nav_agent.categories import load_categories
from nav_agent.config import AgentConfig, ConfigError
from nav_agent.contracts import (
    LOOK_DOWN,
    LOOK_UP,
    MOVE_FORWARD,
    STOP,
    TURN_LEFT,
    TURN_RIGHT,
    SensorSpec,
)
from nav_agent.frontiers import (
    Frontier,
    extract_frontiers,
    frontier_distances,
    window_objects,
)
from nav_agent.grid import disc
from nav_agent.mapping import AgentPose, SemanticMap
from nav_agent.mapping.semantic_map import CATEGORY_OFFSET
from nav_agent.perception import NoisyDetector
from nav_agent.planning import (
    InflatedObstacles,
    clear_around_agent,
    distance_field,
    downsample_any,
    local_action,
    stop_check,
)
from nav_agent.policies import Decision, FrontierSelector
from nav_agent.reasoner_client import ReasonerClient

LOOK_STEP_RAD = math.radians(30.0)  # look_up / look_down tilt step (contract 2)
RECOVERY_TURNS = 3  # a recovery turns 90 degrees (3 x 30) to the freer side ...
RECOVERY_FORWARDS = 2  # ... then moves forward twice
MAX_IDLE_TURNS = 12  # turns without any frontier (a full circle) before giving up
MAX_REPLANS_PER_STEP = 3  # goal changes within one step (reached / unreachable goals)
SAME_GOAL_M = 1.0  # a re-decided goal this close to the last one is the same goal
FOOTPRINT_M = 0.1  # cells this close to the agent's centre are free for planning (its body)


@dataclass
class Goal:
    kind: Literal["frontier", "target"]
    point: tuple[int, int]  # map cell
    cells: np.ndarray  # (N, 2) map cells


class HROAgent:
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
        self.config = config or AgentConfig()
        self.camera = sensor_spec
        self.categories = load_categories()
        n_cat = self.categories.num_categories
        self.semantic_map = SemanticMap(self.config.map, self.camera, n_cat)
        self.detector = (
            NoisyDetector(self.config.noise, n_cat) if self.config.noise.enabled else None
        )
        self.selector = FrontierSelector(self.config.policy, self.config.frontiers, reasoner)
        self._inflated = InflatedObstacles(
            (self.semantic_map.cells, self.semantic_map.cells),
            self.config.planner.inflation_m / self.config.map.cell_size_m,
        )
        self.target_id: int | None = None
        self.target_name: str | None = None
        self.reset()

    # ----------------------------------------------------------------- episode state
    def reset(self, target: int | str | None = None, seed: int | None = None) -> None:
        """Start an episode. `target`: goal index 0..5 (Habitat objectgoal) or a category
        name/alias; None reads `objectgoal` from the first observation."""
        self._inflated.reset()
        self.selector.reset(seed)
        if self.detector is not None:
            self.detector.reset(seed)
        self._set_target(target)
        self.semantic_map.reset(counted_category=self.target_id)
        self.steps = 0
        self.decisions = 0
        self.collisions = 0
        self.degraded = False
        self.stuck = False
        self.stop_reason: str | None = None
        self.pose = AgentPose(0.0, 0.0, 0.0)
        self.pose_cell = (self.semantic_map.centre, self.semantic_map.centre)
        self.heading_rad = 0.0
        self.tilt_rad = 0.0
        self.frontiers: list[Frontier] = []
        self.goal: Goal | None = None
        self.last_decision: Decision | None = None
        self.timings: dict[str, float] = {}
        self._prev_pose: AgentPose | None = None
        self._last_action: int | None = None
        self._spin_left = self.config.policy.initial_spin_turns
        self._queue: list[int] = []
        self._since_decision = 0
        self._consecutive_collisions = 0
        self._blacklist: list[tuple[int, int]] = []
        self._blacklist_cleared = False
        self._rejected_target = np.zeros((0, 2), dtype=np.int64)
        self._stop_now = False  # set when a target about to be rejected passes the relaxed stop
        self._best_goal_dist = math.inf
        self._no_progress = 0
        self._target_stall = 0
        self._goal_collisions = 0
        self.stuck_events = 0
        self._idle_turns = 0
        self._inflation_m = self.config.planner.inflation_m

    def _set_target(self, target: int | str | None) -> None:
        if target is None:
            self.target_id = None
            self.target_name = None
            return
        if isinstance(target, int | np.integer):
            idx = int(target)
            if not 0 <= idx < len(self.categories.goal_names):
                raise ValueError(
                    f"objectgoal {idx} outside 0..{len(self.categories.goal_names) - 1}"
                )
            self.target_id = self.categories.goal_id(idx)
        else:
            self.target_id = self.categories.id_of(str(target))
        self.target_name = self.categories.name_of(self.target_id)

    @property
    def reasoner_calls(self) -> int:
        return self.selector.calls

    @property
    def reasoner_failures(self) -> int:
        return self.selector.failures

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
            "target_mapped": self._target_cells().shape[0] > 0,
        }

    # ----------------------------------------------------------------- step
    def act(self, obs: dict[str, Any]) -> int:
        t0 = time.perf_counter()
        self.timings = {"mapping": 0.0, "frontiers": 0.0, "reasoner": 0.0, "planning": 0.0}
        for key in ("depth", "gps", "compass"):
            if key not in obs:
                raise KeyError(f"observation lacks {key!r} (contract 2)")
        if self.target_id is None:
            if "objectgoal" not in obs:
                raise KeyError("no target: call reset(target) or give obs['objectgoal']")
            self._set_target(int(np.asarray(obs["objectgoal"]).reshape(-1)[0]))
            self.semantic_map.count_category(self.target_id)
        self.pose = AgentPose.from_obs(obs["gps"], obs["compass"])
        self.heading_rad = self.pose.heading_rad
        self._check_collision()
        semantic = obs.get("semantic")
        if semantic is not None and self.detector is not None:
            semantic = self.detector(semantic, obs["depth"])
        self.semantic_map.update(obs["depth"], semantic, self.pose, self.tilt_rad)
        self._refresh_inflation()
        self.pose_cell = self.semantic_map.pose_cell(self.pose)
        self.timings["mapping"] = time.perf_counter() - t0

        action = self._choose_action()
        if action == LOOK_UP:
            self.tilt_rad += LOOK_STEP_RAD
        elif action == LOOK_DOWN:
            self.tilt_rad -= LOOK_STEP_RAD
        self._prev_pose = self.pose
        self._last_action = action
        self.steps += 1
        self._since_decision += 1
        return action

    def _check_collision(self) -> None:
        prev = self._prev_pose
        if prev is None or self._last_action != MOVE_FORWARD:
            return
        moved = math.hypot(self.pose.forward_m - prev.forward_m, self.pose.left_m - prev.left_m)
        p = self.config.planner
        if moved >= p.collision_displacement_m:
            self._consecutive_collisions = 0
            return
        self.collisions += 1
        self._consecutive_collisions += 1
        self.semantic_map.mark_blocked(
            prev, p.blocked_depth_m, p.blocked_width_m, p.blocked_start_m
        )
        self._refresh_inflation()
        self._goal_collisions += 1
        if (
            self._consecutive_collisions >= p.stuck_after_collisions
            or self._goal_collisions >= p.max_collisions_per_goal
        ):
            # recovery did not get the agent past this obstacle: give the goal up
            self.stuck = True
            self.stuck_events += 1
            self._consecutive_collisions = 0
            self._queue.clear()
            self._drop_goal()
        elif self._consecutive_collisions >= p.recovery_after_collisions and not self._queue:
            turn = self._freer_side()
            self._queue = [turn] * RECOVERY_TURNS + [MOVE_FORWARD] * RECOVERY_FORWARDS

    def _refresh_inflation(self) -> None:
        m = self.semantic_map
        window = m.take_changed_window()
        if window is not None:
            self._inflated.refresh(window, m.obstacles)

    def _freer_side(self) -> int:
        """TURN_LEFT or TURN_RIGHT, toward the side with fewer obstacle cells within 0.5 m."""
        m = self.semantic_map
        res = m.config.cell_size_m
        counts = []
        for side in (1.0, -1.0):
            ang = self.heading_rad + side * math.pi / 2
            s = np.arange(res, 0.5, res)
            rows, cols = m.to_cells(
                self.pose.forward_m + s * math.cos(ang), self.pose.left_m + s * math.sin(ang)
            )
            ok = (rows >= 0) & (rows < m.cells) & (cols >= 0) & (cols < m.cells)
            occ = m.obstacles[rows[ok], cols[ok]].astype(bool) | m.blocked[rows[ok], cols[ok]]
            counts.append(int(occ.sum()))
        return TURN_LEFT if counts[0] <= counts[1] else TURN_RIGHT

    # ----------------------------------------------------------------- decisions
    def _choose_action(self) -> int:
        if self._spin_left > 0:
            self._spin_left -= 1
            return TURN_LEFT
        if self._stop_now:
            self.stop_reason = "target"
            return STOP
        if self._queue:
            return self._queue.pop(0)
        for _ in range(MAX_REPLANS_PER_STEP):
            target = self._target_cells()
            if target.shape[0] >= self.config.planner.target_min_cells:
                t_start = time.perf_counter()
                ok, _ = self._stop_check(target)
                self.timings["planning"] += time.perf_counter() - t_start
                if ok:
                    self.stop_reason = "target"
                    return STOP
                if self.goal is None or self.goal.kind != "target":
                    self._set_goal(Goal("target", (int(target[0, 0]), int(target[0, 1])), target))
                else:
                    self.goal.cells = target
            elif (
                self.goal is None
                or self.goal.kind == "target"
                or self._since_decision >= self.config.policy.decision_interval_steps
            ):
                self._decide_frontier()
            if self.goal is None:
                return self._no_goal_action()
            action = self._plan_step()
            if action is not None:
                return action
        return self._no_goal_action()

    def _no_goal_action(self) -> int:
        if self._idle_turns < MAX_IDLE_TURNS:
            self._idle_turns += 1
            return TURN_LEFT
        if self._blacklist and not self._blacklist_cleared:
            self._blacklist.clear()
            self._blacklist_cleared = True
            self._idle_turns = 0
            return TURN_LEFT
        self.stop_reason = "no_frontiers"
        return STOP

    def _set_goal(self, goal: Goal | None) -> None:
        prev = self.goal
        self.goal = goal
        same = (
            goal is not None
            and prev is not None
            and goal.kind == prev.kind
            and math.dist(goal.point, prev.point) * self.config.map.cell_size_m <= SAME_GOAL_M
        )
        if not same:  # progress and collisions are counted per goal, across re-decisions
            self._best_goal_dist = math.inf
            self._no_progress = 0
            self._target_stall = 0
            self._goal_collisions = 0

    def _drop_goal(self, remember: bool = True) -> None:
        """Forget the current goal; with `remember`, blacklist a frontier's point or reject a
        target's mapped cells so that later decisions skip them."""
        g = self.goal
        if g is not None and remember:
            if g.kind == "frontier":
                self._blacklist.append(g.point)
            elif self._stop_check(g.cells, self.config.planner.relaxed_stop_distance_m)[0]:
                # as close as the map lets the agent get: stop here rather than reject it
                self._stop_now = True
                self._queue.clear()
            else:
                self._rejected_target = np.concatenate([self._rejected_target, g.cells])
        self._set_goal(None)
        self._since_decision = 0

    def _target_cells(self) -> np.ndarray:
        m = self.semantic_map
        if self.target_id is None or self.target_id not in m.mapped_categories or m.bbox is None:
            return np.zeros((0, 2), dtype=np.int64)
        r0, r1, c0, c1 = m.bbox
        frames = self.config.planner.target_min_frames
        ch = m.hit_frames[r0:r1, c0:c1] >= frames
        if self._rejected_target.shape[0]:
            rej = self._rejected_target
            ch[rej[:, 0] - r0, rej[:, 1] - c0] = False
        rows, cols = np.nonzero(ch)
        return np.stack([rows + r0, cols + c0], axis=1)

    def _stop_check(
        self, target: np.ndarray, stop_distance_m: float | None = None
    ) -> tuple[bool, float]:
        m = self.semantic_map
        p = self.config.planner
        stop_distance_m = p.stop_distance_m if stop_distance_m is None else stop_distance_m
        rad = math.ceil(stop_distance_m / m.config.cell_size_m) + 1
        r, c = self.pose_cell
        r0, c0 = max(r - rad, 0), max(c - rad, 0)
        r1, c1 = min(r + rad + 1, m.cells), min(c + rad + 1, m.cells)
        mask = np.zeros((r1 - r0, c1 - c0), dtype=bool)
        near = (
            (target[:, 0] >= r0) & (target[:, 0] < r1) & (target[:, 1] >= c0) & (target[:, 1] < c1)
        )
        mask[target[near, 0] - r0, target[near, 1] - c0] = True
        obst = m.obstacles[r0:r1, c0:c1].astype(bool)
        if p.stop_sight_through_objects:
            # only walls (unlabelled obstacles) hide the target; furniture under or in front
            # of it (labelled cells) and collision marks do not
            obst &= ~m.grid[CATEGORY_OFFSET + 1 :, r0:r1, c0:c1].any(axis=0)
        else:
            obst |= m.blocked[r0:r1, c0:c1]
        return stop_check(mask, obst, (r - r0, c - c0), m.config.cell_size_m, stop_distance_m)

    def _decide_frontier(self) -> None:
        t_start = time.perf_counter()
        m = self.semantic_map
        res = m.config.cell_size_m
        crop = self._crop()
        r0, r1, c0, c1 = crop
        explored = m.explored[r0:r1, c0:c1]
        obst = m.obstacles[r0:r1, c0:c1].astype(bool) | m.blocked[r0:r1, c0:c1]
        found = [
            f.shifted(r0, c0) for f in extract_frontiers(explored, obst, self.config.frontiers, res)
        ]
        bl = self.config.frontiers.blacklist_radius_m / res
        if self._blacklist:
            pts = np.array(self._blacklist)
            found = [f for f in found if np.min(np.hypot(*(pts - np.array(f.point)).T)) > bl]
        reachable: list[Frontier] = []
        p = self.config.planner
        for inflation in (p.inflation_m, p.min_inflation_m):
            # with no frontier reachable at the normal inflation, try the narrow one
            self._inflation_m = inflation
            reachable = self._reachable(found, crop, inflation)
            if reachable or not found:
                break
        names = self.categories.names
        channels = m.grid[CATEGORY_OFFSET + 1 :]
        for f in reachable:
            f.objects = window_objects(channels, f.point, self.config.frontiers, res, names)
        self.timings["frontiers"] += time.perf_counter() - t_start
        t_start = time.perf_counter()
        decision = self.selector.choose(reachable, self.target_name or "")
        self.timings["reasoner"] += time.perf_counter() - t_start
        self.decisions += 1
        self.degraded |= decision.degraded
        self.last_decision = decision
        self.frontiers = decision.candidates
        self._since_decision = 0
        chosen = decision.frontier
        self._set_goal(None if chosen is None else Goal("frontier", chosen.point, chosen.cells))
        if chosen is not None:
            self._idle_turns = 0

    def _reachable(
        self, found: list[Frontier], crop: tuple[int, int, int, int], inflation_m: float
    ) -> list[Frontier]:
        """Set each frontier's FMM path distance from the agent; keep the reachable ones."""
        r0, _, c0, _ = crop
        res = self.semantic_map.config.cell_size_m
        trav, factor = self._traversable(crop, inflation_m)
        ar, ac = self.pose_cell
        start = np.zeros_like(trav)
        start[(ar - r0) // factor, (ac - c0) // factor] = True
        dist_from_agent = distance_field(trav, start, res * factor)
        for f in found:
            local = f.shifted(-r0, -c0)
            coarse = Frontier(
                cells=local.cells // factor,
                point=(local.point[0] // factor, local.point[1] // factor),
                area=f.area,
            )
            frontier_distances([coarse], dist_from_agent)
            f.distance_m = coarse.distance_m
        return [f for f in found if np.isfinite(f.distance_m)]

    # ----------------------------------------------------------------- planning
    def _crop(self) -> tuple[int, int, int, int]:
        m = self.semantic_map
        f = self.config.planner.downsample
        margin = math.ceil(self.config.planner.crop_margin_m / m.config.cell_size_m)
        ar, ac = self.pose_cell
        b = m.bbox or (ar, ar + 1, ac, ac + 1)
        r0 = max(min(b[0], ar) - margin, 0) // f * f
        c0 = max(min(b[2], ac) - margin, 0) // f * f
        r1 = min(max(b[1], ar + 1) + margin, m.cells)
        c1 = min(max(b[3], ac + 1) + margin, m.cells)
        return r0, r1, c0, c1

    def _traversable(
        self, crop: tuple[int, int, int, int], inflation_m: float | None = None
    ) -> tuple[np.ndarray, int]:
        """Coarse traversable grid of the crop: obstacles (and collision marks) inflated at
        full resolution, cleared around the agent, then a coarse cell is traversable when
        any of its fine cells is (so that narrow doors stay open after downsampling).
        Collision marks are not inflated: they already lie where the body was stopped."""
        m = self.semantic_map
        p = self.config.planner
        f = p.downsample
        res = m.config.cell_size_m
        r0, r1, c0, c1 = crop
        obst = m.obstacles[r0:r1, c0:c1].astype(bool)
        if inflation_m is None or inflation_m == p.inflation_m:
            blocked = self._inflated.mask[r0:r1, c0:c1].copy()
            inflation_m = p.inflation_m
        else:
            blocked = ndimage.binary_dilation(obst, structure=disc(inflation_m / res))
        blocked |= m.blocked[r0:r1, c0:c1]  # collision marks: already where the body hit
        obst = obst | m.blocked[r0:r1, c0:c1]
        ar, ac = self.pose_cell
        clear_around_agent(
            blocked, obst, (ar - r0, ac - c0), inflation_m / res + 1.0, FOOTPRINT_M / res
        )
        return downsample_any(~blocked, f), f

    def _plan_step(self) -> int | None:
        """One action toward the goal, or None when the goal was dropped (re-decide)."""
        t_start = time.perf_counter()
        try:
            return self._plan_step_inner()
        finally:
            self.timings["planning"] += time.perf_counter() - t_start

    def _plan_step_inner(self) -> int | None:
        assert self.goal is not None
        m = self.semantic_map
        p = self.config.planner
        res = m.config.cell_size_m
        crop = self._crop()
        r0, r1, c0, c1 = crop
        f = p.downsample
        cells = self.goal.cells
        inside = (cells[:, 0] >= r0) & (cells[:, 0] < r1) & (cells[:, 1] >= c0) & (cells[:, 1] < c1)
        agent = ((self.pose_cell[0] - r0) // f, (self.pose_cell[1] - c0) // f)
        if self.goal.kind == "frontier":
            attempts = [(self._inflation_m, 0.0)]
        else:
            # a target among furniture: approach with the narrow inflation, then settle for
            # any cell within target_reach_m of it, before rejecting it
            attempts = [
                (p.inflation_m, p.inflation_m + res * f),
                (p.min_inflation_m, p.min_inflation_m + res * f),
                (p.min_inflation_m, max(p.target_reach_m, p.min_inflation_m + res * f)),
            ]
        for inflation, reach_m in attempts:
            trav, f = self._traversable(crop, inflation)
            goal = np.zeros_like(trav)
            goal[(cells[inside, 0] - r0) // f, (cells[inside, 1] - c0) // f] = True
            if reach_m > 0:
                goal = ndimage.binary_dilation(goal, structure=disc(reach_m / (res * f)))
            dist = distance_field(trav, goal, res * f)
            here = float(dist[agent])
            if math.isfinite(here):
                break
        if not math.isfinite(here):
            # the map changed since the decision (new obstacles closed the way): decide again
            self._drop_goal(remember=self.goal.kind == "target")
            return None
        if here < self._best_goal_dist - p.progress_epsilon_m:
            self._best_goal_dist = here
            self._no_progress = 0
        else:
            self._no_progress += 1
        if self._no_progress >= p.no_progress_steps:
            self._drop_goal()
            return None
        if self.goal.kind == "frontier" and here <= p.frontier_reached_m:
            self._drop_goal()
            return None
        action, _ = local_action(
            dist, trav, agent, self.heading_rad, p.lookahead_m / (res * f), p.turn_threshold_deg
        )
        if self.goal.kind == "target":
            if action == STOP or here <= 0.0:
                # at the approach region but the stop rule does not hold: look around, and
                # give up on these cells after a while (a false detection, or out of reach)
                self._target_stall += 1
                if self._target_stall >= p.target_give_up_steps:
                    self._drop_goal()
                    return None
                return TURN_LEFT
            return action
        if action == STOP:  # local minimum without reaching the frontier
            self._drop_goal()
            return None
        return action
