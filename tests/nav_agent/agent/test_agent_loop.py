"""The agent's closed loop on a small ray-cast grid world (fake_world.py)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from fake_world import FakeWorld, two_rooms

from nav_agent.agent import Goal, HROAgent, Phase
from nav_agent.categories import load_categories
from nav_agent.config import AgentConfig, ConfigError, MapConfig
from nav_agent.contracts import TURN_LEFT
from nav_agent.mapping.semantic_map import CATEGORY_OFFSET
from nav_agent.reasoner_client import ReasonerUnavailable

CATS = load_categories()
BED, SOFA = CATS.id_of("bed"), CATS.id_of("sofa")
SMALL = AgentConfig(map=MapConfig(map_size_m=20.0))


def world() -> FakeWorld:
    solid, labels = two_rooms(BED, SOFA)
    return FakeWorld(solid, labels, (1.0, 2.0, 0.0), CATS.goal_index("bed"))


def run(agent: HROAgent, env: FakeWorld, max_steps: int = 300) -> int:
    obs = env.reset()
    agent.reset(int(obs["objectgoal"][0]))
    for step in range(max_steps):
        action = agent.act(obs)
        if action == 0:
            return step
        obs, _, _ = env.step(action)
    return max_steps


def test_finds_the_target_in_the_other_room_and_stops_near_it():
    env = world()
    agent = HROAgent(SMALL.with_policy("nearest"), None, env.sensor_spec)
    steps = run(agent, env)
    assert steps < 300 and agent.stop_reason == "target"
    assert env.distance_to(BED) < 1.0  # the benchmark's success radius
    s = agent.summary()
    assert s["target"] == "bed" and s["target_mapped"] and not s["degraded"]
    assert s["reasoner_calls"] == 0 and s["decisions"] >= 1
    r, c = agent.pose_cell
    assert agent.semantic_map.explored[r, c]
    assert set(agent.timings) == {"mapping", "frontiers", "rooms", "reasoner", "planning"}


class FlakyReasoner:
    """Down for the first `down` calls, then answers (affinity by object overlap)."""

    def __init__(self, down: int) -> None:
        self.down = down
        self.calls = 0

    def affinity(self, body):
        self.calls += 1
        if self.calls <= self.down:
            raise ReasonerUnavailable("connection refused")
        n = len(body["frontiers"])
        return {
            "affinities": [0.5] * n,
            "distributions": [[0.5, 0.5]] * n,
            "labels": ["bedroom", "kitchen"],
            "target_rooms": ["bedroom"],
        }


def test_reasoner_outage_degrades_then_the_service_is_used_again():
    env = world()
    flaky = FlakyReasoner(down=1)
    cfg = AgentConfig(map=MapConfig(map_size_m=20.0)).with_policy("hro")
    agent = HROAgent(cfg, flaky, env.sensor_spec)
    run(agent, env)
    assert env.distance_to(BED) < 1.0  # the episode carried on
    assert agent.degraded and agent.reasoner_failures == 1
    assert flaky.calls >= 2 and agent.reasoner_calls == flaky.calls  # tried again later


def test_same_seed_same_actions():
    actions = []
    for _ in range(2):
        env = world()
        agent = HROAgent(SMALL.with_policy("random"), None, env.sensor_spec)
        obs = env.reset()
        agent.reset("bed", seed=3)
        seq = []
        for _ in range(40):
            a = agent.act(obs)
            seq.append(a)
            obs, _, _ = env.step(a)
        actions.append(seq)
    assert actions[0] == actions[1]


class GlassWorld(FakeWorld):
    """Forward moves never succeed (an invisible obstacle): every forward is a collision."""

    def step(self, action: int):
        if action == 1:
            obs = self._obs()
            self.collisions += 1
            return obs, False, {"collided": True}
        return super().step(action)


def test_collisions_mark_blocked_cells_recover_and_flag_stuck():
    solid, labels = two_rooms(BED, SOFA)
    env = GlassWorld(solid, labels, (1.0, 2.0, 0.0), CATS.goal_index("bed"))
    agent = HROAgent(SMALL.with_policy("nearest"), None, env.sensor_spec)
    obs = env.reset()
    agent.reset("bed")
    actions = []
    for _ in range(80):
        a = agent.act(obs)
        actions.append(a)
        obs, _, _ = env.step(a)
    assert agent.collisions == env.collisions >= 2
    assert agent.semantic_map.blocked.any()
    text = "".join(map(str, actions[12:]))
    assert "11222" in text or "11333" in text  # two collisions, then a 90 degree turn
    assert agent.stuck and agent.summary()["stuck_events"] >= 1


def test_reset_targets_and_bad_input():
    env = world()
    agent = HROAgent(SMALL, None, env.sensor_spec)
    agent.reset("couch")
    assert agent.target_name == "sofa"
    agent.reset(5)
    assert agent.target_name == "tv"
    agent.reset(6)  # 6 and up: the table's other categories (open-vocabulary targets)
    assert agent.target_name not in ("chair", "sofa", "potted plant", "bed", "toilet", "tv")
    with pytest.raises(ValueError, match="objectgoal 999"):
        agent.reset(999)
    with pytest.raises(KeyError, match="unknown object category"):
        agent.reset("spaceship")
    with pytest.raises(KeyError, match="depth"):
        agent.act({"gps": np.zeros(2), "compass": np.zeros(1)})
    with pytest.raises(ConfigError, match="sensor_spec"):
        HROAgent(SMALL, None, None)


def test_config_from_dict_names_the_bad_field():
    cfg = AgentConfig.from_dict({"policy": {"name": "rt", "affinity_weight": 0.3}})
    assert cfg.policy.name == "rt" and cfg.policy.affinity_weight == 0.3
    assert AgentConfig.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(ConfigError, match=r"config.policy.name: 'best'"):
        AgentConfig.from_dict({"policy": {"name": "best"}})
    with pytest.raises(ConfigError, match=r"config.frontiers: unknown field\(s\) \['windw_m'\]"):
        AgentConfig.from_dict({"frontiers": {"windw_m": 3}})
    with pytest.raises(ConfigError, match=r"config\.planner\.downsample: expected an integer"):
        AgentConfig.from_dict({"planner": {"downsample": 1.5}})
    with pytest.raises(ConfigError, match=r"config.policy.affinity_weight: must be in \[0, 1\]"):
        AgentConfig.from_dict({"policy": {"affinity_weight": 2.0}})
    with pytest.raises(ConfigError, match=r"config.map.top_height_step_m: must be > 0"):
        AgentConfig.from_dict({"map": {"top_height_step_m": 0.0}})


@pytest.mark.parametrize(
    ("section", "field", "value"),
    [
        ("map", "pixel_stride", 0),
        ("frontiers", "num_candidates", 0),
        ("planner", "target_min_frames", 256),
        ("policy", "decision_interval_steps", 0),
        ("noise", "invent_rate", -0.5),
        ("rooms", "downsample", 9),
    ],
)
def test_every_config_section_is_range_checked(section: str, field: str, value: float) -> None:
    with pytest.raises(ConfigError, match=rf"config\.{section}\.{field}: must be"):
        AgentConfig.from_dict({section: {field: value}})


def _agent_with_target_ahead(cols_ahead: int, **planner) -> tuple[HROAgent, np.ndarray]:
    """An agent at its start cell, past its look around (no initial turns), with one mapped
    target cell `cols_ahead` cells ahead."""
    env = world()
    cfg = SMALL.with_policy("nearest")
    cfg = dataclasses.replace(
        cfg,
        planner=dataclasses.replace(cfg.planner, **planner),
        policy=dataclasses.replace(cfg.policy, initial_spin_turns=0),
    )
    agent = HROAgent(cfg, None, env.sensor_spec)
    agent.reset("bed")
    r, c = agent.pose_cell
    return agent, np.array([[r, c + cols_ahead]])


def test_stop_sight_passes_furniture_but_not_walls():
    agent, target = _agent_with_target_ahead(12)  # 0.6 m ahead, inside the stop distance
    m = agent.semantic_map
    r, c = agent.pose_cell
    m.grid[0, r - 2 : r + 3, c + 8 : c + 11] = 1  # the table the target stands on ...
    m.grid[CATEGORY_OFFSET + CATS.id_of("dining table"), r - 2 : r + 3, c + 8 : c + 11] = 1
    m.blocked[r - 1 : r + 2, c + 4 : c + 6] = True  # ... and a collision mark in front of it
    assert agent.stop_rule.holds(agent.pose_cell, target)
    strict, _ = _agent_with_target_ahead(12, stop_sight_through_objects=False)
    strict.semantic_map.grid[:] = m.grid
    strict.semantic_map.blocked[:] = m.blocked
    assert not strict.stop_rule.holds(strict.pose_cell, target)
    m.grid[0, r - 3 : r + 4, c + 6] = 1  # an unlabelled obstacle (a wall) still hides it
    assert not agent.stop_rule.holds(agent.pose_cell, target)


def test_target_about_to_be_rejected_stops_when_within_the_relaxed_distance():
    agent, near = _agent_with_target_ahead(16)  # 0.8 m: beyond 0.7 m, within 0.9 m
    assert not agent.stop_rule.holds(agent.pose_cell, near)
    agent.goals.set(Goal("target", tuple(near[0]), near))
    agent._drop_goal()  # e.g. the approach stalled
    assert agent.memory.rejected.shape[0] == 0 and agent.goal is None
    assert agent._decide() == 0 and agent.stop_reason == "target"
    assert agent.phase is Phase.STOPPED
    agent, far = _agent_with_target_ahead(20)  # 1.0 m: rejected as before
    agent.goals.set(Goal("target", tuple(far[0]), far))
    agent._drop_goal()
    assert agent.memory.rejected.shape[0] == 1 and agent.stop_reason is None


def test_a_target_reached_but_out_of_sight_is_looked_at_then_rejected():
    """At the approach region without the stop rule (a wall between): turn, then give up after
    `target_give_up_steps` and reject the cells (no relaxed stop: the wall hides them)."""
    agent, target = _agent_with_target_ahead(6, target_give_up_steps=3)  # 0.3 m ahead
    r, c = agent.pose_cell
    agent.semantic_map.grid[0, r - 4 : r + 5, c + 3] = 1  # a wall 0.15 m ahead
    assert not agent.stop_rule.holds(agent.pose_cell, target)
    agent.goals.aim_at_target(target)
    assert [agent._follow_goal() for _ in range(2)] == [TURN_LEFT, TURN_LEFT]
    assert agent._follow_goal() is None  # the third stalled step: given up
    assert agent.goal is None and agent.memory.rejected.tolist() == target.tolist()
    assert agent.stop_reason is None and agent.phase is not Phase.STOPPED
