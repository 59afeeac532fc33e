"""The agent under the service's load shedding: it decides on mixed criteria while shed,
sends nothing during the Retry-After, then uses the service again (fake clock)."""

from __future__ import annotations

import dataclasses
import json

import httpx
from fake_clock import Clock, mock_client
from fake_world import FakeWorld, two_rooms

from nav_agent.agent import HROAgent
from nav_agent.categories import load_categories
from nav_agent.config import AgentConfig, MapConfig


def ok_for(n: int) -> dict:
    return {
        "target": "bed",
        "target_rooms": ["bedroom"],
        "affinities": [0.5] * n,
        "normalized": [1.0] * n,
        "distributions": [[0.5, 0.5]] * n,
        "labels": ["bedroom", "kitchen"],
    }


def test_the_agent_decides_on_mixed_criteria_while_shed_then_uses_the_service() -> None:
    """The harness's agents use this client (eval.harness.make_reasoner_client); here one
    agent in the closed-loop fake world, each step taking 0.1 s of the fake clock."""
    cats = load_categories()
    bed, sofa = cats.id_of("bed"), cats.id_of("sofa")
    solid, labels = two_rooms(bed, sofa)
    env = FakeWorld(solid, labels, (1.0, 2.0, 0.0), cats.goal_index("bed"))
    clock = Clock()
    sent: list[float] = []

    def handler(request: httpx.Request) -> httpx.Response:
        sent.append(clock.t)
        if len(sent) == 1:
            body = {"error": {"status": 429, "code": "overloaded", "message": "busy"}}
            return httpx.Response(429, json=body, headers={"Retry-After": "2"})
        n = len(json.loads(request.content)["frontiers"])
        return httpx.Response(200, json=ok_for(n))

    cfg = AgentConfig(map=MapConfig(map_size_m=20.0)).with_policy("hro")
    cfg = dataclasses.replace(
        cfg, policy=dataclasses.replace(cfg.policy, decision_interval_steps=3)
    )  # decide often, so that some decisions fall in the Retry-After
    client = mock_client(handler, clock)
    agent = HROAgent(cfg, client, env.sensor_spec)
    obs = env.reset()
    agent.reset(int(obs["objectgoal"][0]))
    for _ in range(300):
        action = agent.act(obs)
        if action == 0:
            break
        obs, _, _ = env.step(action)
        clock.t += 0.1
    assert agent.degraded and clock.sleeps == []  # fell back, never waited inside a call
    assert len(sent) >= 2 and sent[1] >= 2.0  # nothing sent during the Retry-After
    skipped = agent.reasoner_calls - len(sent)  # decisions in the back-off: no request
    assert skipped >= 1 and agent.reasoner_failures == 1 + skipped  # the shed one + skipped
    assert env.distance_to(bed) < 1.0  # the episode carried on to the target
