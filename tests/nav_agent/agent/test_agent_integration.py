"""Whole episodes on shipped ProcTHOR houses with the real room reasoner (slow).

The reasoner runs in-process (packaged offline LM) and, for the transport comparison, as the
real FastAPI app served by uvicorn on loopback.
"""

from __future__ import annotations

import socket
import threading
import time

import pytest

from nav_agent.agent import HROAgent
from nav_agent.config import AgentConfig, ReasonerClientConfig
from nav_agent.reasoner_client import HTTPReasonerClient
from nav_agent.sim.config import SimConfig
from nav_agent.sim.env import ObjectNavEnv
from nav_agent.sim.episodes import generate_scene_episodes
from nav_agent.sim.procthor import load_houses

pytestmark = pytest.mark.slow

# (house, goal): an easy one (target in view after the first look around) and one where the
# agent has to explore with reasoner decisions first; both succeed with the defaults.
EASY = ("house_100", "toilet")
EXPLORE = ("procthor_houses_20_house_14", "bed")  # 2 reasoner calls before the bed is seen
IMAGE = (160, 120)  # small frames keep the episodes quick on a 2-core CPU


@pytest.fixture(scope="module")
def scenes():
    from importlib import resources

    houses = resources.files("nav_agent").joinpath("data/houses")
    return {s.name: s for s in load_houses(str(houses))}


@pytest.fixture(scope="module")
def in_process():
    from nav_agent.reasoner_client import InProcessReasonerClient

    return InProcessReasonerClient()


def episode(scenes, house: str, goal: str):
    scene = scenes[house]
    ep = next(e for e in generate_scene_episodes(scene, per_goal=1, seed=0) if e.goal_name == goal)
    return ObjectNavEnv(scene, ep, SimConfig(width=IMAGE[0], height=IMAGE[1]))


def run(env, client, policy: str = "hro"):
    agent = HROAgent(AgentConfig().with_policy(policy), client, env.sensor_spec)
    obs = env.reset()
    agent.reset(int(obs["objectgoal"][0]))
    actions, done, info = [], False, {}
    while not done:
        actions.append(agent.act(obs))
        obs, done, info = env.step(actions[-1])
    return agent, actions, info["metrics"]


def test_hro_in_process_succeeds(scenes, in_process):
    for house, goal in (EASY, EXPLORE):
        agent, actions, metrics = run(episode(scenes, house, goal), in_process)
        assert metrics["success"], (house, goal, metrics, agent.summary())
        assert actions[-1] == 0 and agent.stop_reason == "target"
        assert not agent.degraded
    assert agent.reasoner_calls >= 1  # the exploring episode asked the reasoner


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def http_url():
    uvicorn = pytest.importorskip("uvicorn")
    from room_reasoner.http.app import create_app

    port = _free_port()
    server = uvicorn.Server(
        uvicorn.Config(create_app(load_in_background=False), port=port, log_level="warning")
    )
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    import httpx

    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        try:
            if httpx.get(f"{url}/readyz", timeout=1.0).status_code == 200:
                break
        except httpx.HTTPError:
            time.sleep(0.2)
    else:
        pytest.fail("reasoner service did not become ready")
    yield url
    server.should_exit = True
    thread.join(timeout=10)


def test_http_and_in_process_give_the_same_decisions(scenes, in_process, http_url):
    a_agent, a_actions, _ = run(episode(scenes, *EXPLORE), in_process)
    with HTTPReasonerClient(ReasonerClientConfig(base_url=http_url)) as client:
        b_agent, b_actions, _ = run(episode(scenes, *EXPLORE), client)
    assert b_agent.reasoner_calls == a_agent.reasoner_calls >= 1
    assert not b_agent.degraded
    assert b_actions == a_actions


def test_unreachable_service_degrades_but_the_episode_goes_on(scenes):
    cfg = ReasonerClientConfig(
        base_url=f"http://127.0.0.1:{_free_port()}",  # nothing listens there
        connect_timeout_s=0.2,
        max_attempts=2,
        backoff_initial_s=0.01,
        cooldown_s=0.0,  # try again at every decision
    )
    with HTTPReasonerClient(cfg) as client:
        agent, _, metrics = run(episode(scenes, *EXPLORE), client)
        assert client.attempts == 2 * agent.reasoner_calls
    assert agent.degraded and agent.reasoner_failures == agent.reasoner_calls >= 1
    assert metrics["success"]  # mixed criteria alone still finds this bed


def test_hro_rooms_in_process_decides_on_the_room_beyond(scenes, in_process):
    """hro-rooms with the real reasoner: the room graph, /room-distribution per region and
    /room-adjacency past doorways, through a whole short episode."""
    agent, actions, metrics = run(episode(scenes, *EXPLORE), in_process, policy="hro-rooms")
    assert actions[-1] == 0 and metrics["success"], (metrics, agent.summary())
    assert agent.reasoner_calls >= 1 and not agent.degraded
    decision = agent.last_decision
    assert decision is not None and decision.policy == "hro-rooms"
    assert decision.target_rooms  # M(target) came from the service
    assert all(f.opening in ("same-room", "new-room") for f in decision.candidates)
