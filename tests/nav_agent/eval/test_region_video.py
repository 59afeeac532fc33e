"""The episode video's map panel tints the regions of the agent's room segmentation."""

from __future__ import annotations

import numpy as np
import pytest

from nav_agent.agent import HROAgent
from nav_agent.config import AgentConfig
from nav_agent.eval.episode_loop import region_overlay, start_frame_to_world, world_to_start_frame
from nav_agent.sim import Episode, ObjectNavEnv, SimConfig, generate_episodes, render_topdown
from nav_agent.sim.procthor import load_example_houses
from nav_agent.sim.topdown import tint_regions


@pytest.mark.parametrize("heading", [0.0, 0.7, -2.5])
def test_world_to_start_frame_inverts_start_frame_to_world(heading: float):
    ep = Episode("e", "h", goal=0, start_position=(1.5, 0.0, -2.0), start_heading=heading)
    fwd, left = np.array([0.0, 2.0, -1.0]), np.array([0.0, 0.5, 3.0])
    xs, zs = start_frame_to_world(ep, fwd, left)
    back = world_to_start_frame(ep, xs, zs)
    assert np.allclose(back[0], fwd) and np.allclose(back[1], left)


def test_region_overlay_lies_on_the_agents_mapped_free_space():
    scene = load_example_houses()[1]
    ep = generate_episodes([scene], per_goal=1, seed=0)[0]
    env = ObjectNavEnv(scene, ep, SimConfig(width=160, height=120))
    agent = HROAgent(AgentConfig().with_policy("nearest"), None, env.sensor_spec)
    obs = env.reset()
    agent.reset(ep.goal_name, seed=0)
    assert region_overlay(agent, env, ep) is None  # nothing mapped yet
    for _ in range(14):  # the initial look around
        obs, done, _ = env.step(agent.act(obs))
        assert not done
    overlay = region_overlay(agent, env, ep)
    assert overlay is not None and overlay.shape == scene.geometry.frame.shape
    assert overlay.max() >= 1
    # the agent's start cell lies in a region, and regions lie on the house's floor
    i, j = scene.geometry.frame.cell_of(ep.start_position[0], ep.start_position[2])
    assert overlay[i, j] > 0
    assert (scene.geometry.floor[overlay > 0]).mean() > 0.97
    plain = render_topdown(scene, scale=1)
    tinted = render_topdown(scene, scale=1, regions=overlay)
    changed = (plain != tinted).any(axis=2)
    assert changed.T[overlay > 0].mean() > 0.9 and not changed.T[overlay == 0].any()


def test_tint_checks_the_grid_shape():
    with pytest.raises(ValueError, match="not the scene grid"):
        tint_regions(np.zeros((4, 4, 3), dtype=np.uint8), np.ones((3, 4), dtype=np.int32))
