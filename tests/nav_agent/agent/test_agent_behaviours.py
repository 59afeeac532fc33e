"""The agent's named behaviours in the closed loop (fake_world.py: the agent acts, the world
moves it, the agent maps what it sees): re-deciding every k steps, the frontier blacklist,
the `no_frontiers` second chance, dropping a goal without progress and the per-goal
collision limit and the narrow-door retry. (The parts on their own: test_agent_parts.py.)"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
from fake_world import CELL, FakeWorld, two_rooms

from nav_agent.agent import HROAgent
from nav_agent.agent.phases import MAX_IDLE_TURNS
from nav_agent.categories import load_categories
from nav_agent.config import AgentConfig, MapConfig
from nav_agent.contracts import STOP, TURN_LEFT

CATS = load_categories()
BED, SOFA = CATS.id_of("bed"), CATS.id_of("sofa")
SMALL = AgentConfig(map=MapConfig(map_size_m=20.0)).with_policy("nearest")


def config(planner: dict | None = None, policy: dict | None = None) -> AgentConfig:
    return dataclasses.replace(
        SMALL,
        planner=dataclasses.replace(SMALL.planner, **(planner or {})),
        policy=dataclasses.replace(SMALL.policy, **(policy or {})),
    )


def run(agent: HROAgent, env: FakeWorld, max_steps: int) -> list[dict]:
    """Step the loop; one entry per step: the action, whether a frontier decision was made
    in it (and its chosen point), the blacklist after it and the goal's collision count."""
    obs = env.reset()
    agent.reset(int(obs["objectgoal"][0]))
    log = []
    for step in range(max_steps):
        decisions, goal_collisions = agent.decisions, agent.goals.collisions
        action = agent.act(obs)
        chosen = agent.last_decision.frontier if agent.decisions > decisions else None
        log.append(
            {
                "step": step,
                "action": action,
                "decided": agent.decisions > decisions,
                "chosen": None if chosen is None else chosen.point,
                "blacklist": list(agent.memory.blacklist),
                "goal_collisions_before": goal_collisions,
            }
        )
        if action == STOP:
            break
        obs, _, _ = env.step(action)
    return log


def without_the_target() -> FakeWorld:
    """The two rooms with two sofas and no bed: the agent can only explore it all."""
    solid, labels = two_rooms(SOFA, SOFA)
    return FakeWorld(solid, labels, (1.0, 2.0, 0.0), CATS.goal_index("bed"))


def test_re_decides_every_k_steps_while_exploring():
    k = 4
    solid, labels = two_rooms(BED, SOFA)
    env = FakeWorld(solid, labels, (1.0, 2.0, 0.0), CATS.goal_index("bed"))
    agent = HROAgent(config(policy={"decision_interval_steps": k}), None, env.sensor_spec)
    log = run(agent, env, 200)
    steps = [e["step"] for e in log if e["decided"]]
    gaps = np.diff(steps)
    assert len(steps) >= 4 and (gaps == k).sum() >= 2  # the timer, not only reached goals
    assert gaps.max() <= k or agent.stop_reason == "target"  # never longer while exploring
    assert all(g >= 1 for g in gaps)
    lazy = HROAgent(config(policy={"decision_interval_steps": 1000}), None, env.sensor_spec)
    assert sum(e["decided"] for e in run(lazy, env, steps[-1] + 1)) < len(steps)


def test_blacklist_and_the_no_frontiers_second_chance():
    """Exploring a house without the target: reached frontiers are blacklisted and no
    later decision picks one within the radius; with nothing left the agent turns a full
    circle, clears the blacklist once (second chance), turns again, then stops."""
    env = without_the_target()
    agent = HROAgent(SMALL, None, env.sensor_spec)
    log = run(agent, env, 800)
    assert log[-1]["action"] == STOP and agent.stop_reason == "no_frontiers"
    assert agent.memory.second_chance_used
    radius = SMALL.frontiers.blacklist_radius_m / SMALL.map.cell_size_m
    checked = 0
    for before, entry in itertools.pairwise(log):
        if entry["chosen"] is None or not before["blacklist"] or not entry["blacklist"]:
            continue
        for point in entry["blacklist"]:
            assert math.dist(point, entry["chosen"]) > radius
        checked += 1
    assert checked >= 1 or any(e["blacklist"] for e in log)
    # the second chance: after a full idle circle the blacklist is cleared (once) ...
    cleared = [i for i in range(1, len(log)) if log[i - 1]["blacklist"] and not log[i]["blacklist"]]
    assert len(cleared) == 1
    i = cleared[0]
    assert [e["action"] for e in log[i - MAX_IDLE_TURNS : i + 1]] == [TURN_LEFT] * (
        MAX_IDLE_TURNS + 1
    )
    # ... and the stop comes only after another full circle without a goal
    assert [e["action"] for e in log[-MAX_IDLE_TURNS - 1 : -1]] == [TURN_LEFT] * MAX_IDLE_TURNS


class TreadmillWorld(FakeWorld):
    """Every second forward step slides the agent back where it came from: it moves (no
    collision) but never gets closer to any goal."""

    def step(self, action: int):
        if action == 1:
            self.forwards = getattr(self, "forwards", 0) + 1
            if self.forwards % 2 == 0:
                self.heading += math.pi  # step back along the way it came ...
                _, done, info = super().step(action)
                self.heading -= math.pi  # ... facing the same way
                return self._obs(), done, info
        return super().step(action)


def test_a_goal_without_progress_is_dropped_and_blacklisted():
    solid, labels = two_rooms(BED, SOFA)
    env = TreadmillWorld(solid, labels, (1.0, 2.0, 0.0), CATS.goal_index("bed"))
    cfg = config(planner={"no_progress_steps": 6}, policy={"decision_interval_steps": 1000})
    agent = HROAgent(cfg, None, env.sensor_spec)
    log = run(agent, env, 80)
    assert env.collisions == 0 and agent.collisions == 0
    decided = [e["step"] for e in log if e["decided"]]
    assert len(decided) >= 2  # the timer is off: a new decision means the goal was dropped
    assert log[decided[1]]["blacklist"]  # the dropped frontier is remembered
    first = HROAgent(config(policy={"decision_interval_steps": 1000}), None, env.sensor_spec)
    patient = run(first, env, decided[1] + 1)  # default no_progress_steps (40): kept longer
    assert sum(e["decided"] for e in patient) < len(decided[:2])


class StickyWorld(FakeWorld):
    """Every second forward step is blocked (a collision); the others move the agent, so
    collisions are never consecutive."""

    def step(self, action: int):
        if action == 1:
            self.forwards = getattr(self, "forwards", 0) + 1
            if self.forwards % 2 == 0:
                self.collisions += 1
                return self._obs(), False, {"collided": True}
        return super().step(action)


def test_the_per_goal_collision_limit_gives_the_goal_up():
    solid, labels = two_rooms(BED, SOFA)
    env = StickyWorld(solid, labels, (1.0, 2.0, 0.0), CATS.goal_index("bed"))
    limit = 3
    cfg = config(
        planner={"max_collisions_per_goal": limit, "recovery_after_collisions": 2},
        policy={"decision_interval_steps": 1000},
    )
    agent = HROAgent(cfg, None, env.sensor_spec)
    log = run(agent, env, 60)
    assert agent.monitor.consecutive <= 1  # never two in a row: only the per-goal limit acts
    assert agent.stuck and agent.stuck_events >= 1
    given_up = [e for e in log if e["goal_collisions_before"] == limit - 1 and e["decided"]]
    assert given_up and given_up[0]["blacklist"]  # the goal was given up and blacklisted


class SlimWorld(FakeWorld):
    """An agent that fits through 15 cm: the door's width is then the planner's problem."""

    def _free(self, x: float, y: float) -> bool:
        ci, ri = int(x / CELL), int(y / CELL)
        return not self.solid[max(ri - 1, 0) : ri + 2, max(ci - 1, 0) : ci + 2].any()


def test_a_narrow_door_is_retried_with_the_narrow_inflation_and_passed():
    """A 0.3 m door: closed for the planner by 0.2 m of inflation, open with the narrow
    0.1 m retry; without a narrower retry the agent never gets to the far room."""
    solid, labels = two_rooms(BED, SOFA)
    solid[30:50, 80:82] = True
    solid[37:43, 80:82] = False  # 6 cells = 0.3 m
    ends = {}
    for narrow in (0.1, 0.2):
        env = SlimWorld(solid, labels, (1.0, 2.0, 0.0), CATS.goal_index("bed"))
        agent = HROAgent(config(planner={"min_inflation_m": narrow}), None, env.sensor_spec)
        run(agent, env, 300)
        ends[narrow] = (agent.stop_reason, env.distance_to(BED), agent.planner.frontier_inflation_m)
    assert ends[0.1][0] == "target" and ends[0.1][1] < 1.0 and ends[0.1][2] == 0.1
    assert ends[0.2][0] != "target" and ends[0.2][1] > 4.0  # stayed in the start room
