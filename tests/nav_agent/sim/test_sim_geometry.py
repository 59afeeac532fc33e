"""Geometry checks on synthetic houses: depth, semantics, collisions, geodesics, gps/compass."""

from __future__ import annotations

import math

import numpy as np
import pytest
from sim_builders import box_room, first_asset, placed

from nav_agent.categories import load_categories
from nav_agent.sim import Episode, ObjectNavEnv, SimConfig, scene_from_house
from nav_agent.sim.assets import load_asset_table
from nav_agent.sim.scene import geodesic_distance

DEPTH_TOL_M = 0.02
CHAIR = first_asset("Chair")
CHAIR_SIZE = load_asset_table().assets[CHAIR][1]


def chair_room():
    # 6 m x 4 m room; a chair standing at (3, 1) on the floor.
    house = box_room(6.0, 4.0, [placed(CHAIR, 3.0, CHAIR_SIZE[1] / 2, 1.0)])
    return scene_from_house(house, "chair_room", "<test>")


def make_env(scene, x, z, heading=0.0, goal=0, **cfg):
    ep = Episode("e0", scene.name, goal, (x, 0.0, z), heading)
    env = ObjectNavEnv(scene, ep, SimConfig(**{"width": 160, "height": 120, **cfg}))
    return env, env.reset()


def test_depth_to_wall_at_known_distance():
    scene = scene_from_house(box_room(6.0, 4.0, [placed(CHAIR, 5.5, 0.4, 3.5)]), "r", "<t>")
    env, obs = make_env(scene, 3.0, 2.0, heading=0.0, width=640, height=480)
    depth = obs["depth"][..., 0]
    # heading 0 looks along -z: the wall z = 0 is 2.0 m ahead; planar depth is constant on it.
    block = depth[200:280, 280:360]
    assert np.all(np.abs(block - 2.0) < DEPTH_TOL_M)
    # wide patch off-axis too (linear z-depth, not ray length)
    assert abs(float(depth[240, 20]) - 2.0) < DEPTH_TOL_M
    for _ in range(3):  # turn left 90 degrees: now looking along -x at the wall x = 0
        obs, _, _ = env.step("turn_left")
    assert abs(float(np.median(obs["depth"][220:260, 300:340])) - 3.0) < DEPTH_TOL_M
    obs, _, _ = env.step("turn_left")
    obs, _, _ = env.step("turn_left")
    obs, _, _ = env.step("turn_left")  # heading pi: wall z = 4 is 2 m ahead
    assert abs(float(np.median(obs["depth"][220:260, 300:340])) - 2.0) < DEPTH_TOL_M


def test_depth_to_floor_when_looking_down():
    scene = scene_from_house(box_room(6.0, 4.0, [placed(CHAIR, 5.5, 0.4, 3.5)]), "r", "<t>")
    env, _ = make_env(scene, 3.0, 3.0, heading=0.0, width=640, height=480)
    obs, _, _ = env.step("look_down")
    centre = float(obs["depth"][239:241, 319:321].mean())
    # the optical axis meets the floor after 0.88 / sin(30 deg) = 1.76 m
    assert abs(centre - 0.88 / math.sin(math.radians(30))) < DEPTH_TOL_M


def test_depth_clipped_and_misses_zero():
    scene = scene_from_house(box_room(12.0, 4.0, [placed(CHAIR, 11.5, 0.4, 3.5)]), "r", "<t>")
    _, obs = make_env(scene, 1.0, 2.0, heading=-math.pi / 2)  # looking along +x, wall 11 m away
    depth = obs["depth"][..., 0]
    assert obs["depth"].shape == (120, 160, 1) and obs["depth"].dtype == np.float32
    assert float(depth[60, 80]) == pytest.approx(5.0)
    assert depth.min() >= 0.5  # closed room: every pixel hits a surface


def test_semantic_holds_target_when_facing_it():
    scene = chair_room()
    chair_id = load_categories().id_of("chair")
    env, obs = make_env(scene, 3.0, 2.5, heading=0.0)  # chair 1.5 m ahead
    sem = obs["semantic"]
    assert sem.dtype == np.int32 and sem.shape == (120, 160)
    assert (sem[60:100, 70:90] == chair_id).mean() > 0.9
    assert not (sem[:, :20] == chair_id).any()  # edges of the view see walls and floor
    for _ in range(6):  # turn around: the chair leaves the view
        obs, _, _ = env.step(3)
    assert not (obs["semantic"] == chair_id).any()


def test_forward_into_wall_is_refused():
    scene = chair_room()
    env, _ = make_env(scene, 3.0, 3.6, heading=math.pi)  # facing +z, wall z = 4 is 0.4 m ahead
    before = env.pose
    obs, done, info = env.step("move_forward")
    assert info["collided"] is True
    assert info["pose"] == before
    assert obs["gps"].tolist() == [0.0, 0.0]
    assert not done
    env.step(2)
    env.step(2)
    env.step(2)
    env.step(2)
    env.step(2)
    env.step(2)  # turned around (heading 0), free space ahead
    _, _, info = env.step(1)
    assert info["collided"] is False
    assert info["pose"][1] == pytest.approx(3.6 - 0.25)
    _, done, info = env.step(0)
    assert info["metrics"]["collisions"] == 1
    assert info["metrics"]["path_length"] == pytest.approx(0.25)


def test_gps_and_compass_follow_the_start_frame():
    scene = chair_room()
    env, obs = make_env(scene, 1.5, 2.0, heading=math.pi / 2)  # facing -x
    assert obs["gps"].tolist() == [0.0, 0.0] and obs["compass"][0] == 0.0
    obs, _, _ = env.step("turn_right")  # 30 deg clockwise
    assert obs["compass"][0] == pytest.approx(-math.radians(30), abs=1e-6)
    obs, _, info = env.step("move_forward")
    fwd, right = obs["gps"]
    assert fwd == pytest.approx(0.25 * math.cos(math.radians(30)), abs=1e-5)
    assert right == pytest.approx(0.25 * math.sin(math.radians(30)), abs=1e-5)
    # world: start heading pi/2 looks along -x; turning right bends towards -z
    x, z, _ = info["pose"]
    assert x < 1.5 and z < 2.0
    for _ in range(6):
        obs, _, _ = env.step("turn_left")
    assert obs["compass"][0] == pytest.approx(math.radians(150), abs=1e-5)


def test_geodesic_distance_of_a_known_pair():
    free = np.ones((100, 100), dtype=bool)
    free[50, :80] = False  # a wall with a gap at its far end
    src = np.zeros_like(free)
    src[40, 10] = True
    dist = geodesic_distance(free, src, 0.05)
    around = 2 * math.hypot(10, 70) * 0.05  # via the wall's end (50, 80)
    assert dist[60, 10] == pytest.approx(around, rel=0.03)
    assert dist[40, 30] == pytest.approx(1.0, rel=0.02)  # straight line, 20 cells
    blocked = free.copy()
    blocked[50, :] = False
    assert np.isinf(geodesic_distance(blocked, src, 0.05)[60, 10])


def test_success_spl_and_step_limit():
    scene = chair_room()
    env, _ = make_env(scene, 3.0, 3.5, heading=0.0)  # chair at z = 1, facing it
    start = env._start_distance
    while not env.in_success_region():
        env.step("move_forward")
    _, done, info = env.step("stop")
    m = info["metrics"]
    assert done and m["success"] is True and m["dts"] == 0.0
    assert m["spl"] == pytest.approx(start / max(m["path_length"], start))
    assert 0.5 < m["spl"] <= 1.0
    env, _ = make_env(scene, 3.0, 3.5, heading=0.0, max_steps=3)
    env.step(2)
    env.step(2)
    _, done, info = env.step(2)
    assert done and info["metrics"]["success"] is False and info["metrics"]["steps"] == 3
    assert info["metrics"]["dts"] > 0
    with pytest.raises(RuntimeError):
        env.step(1)
    with pytest.raises(ValueError):
        make_env(scene, 3.0, 3.5)[0].step("fly")


def test_stop_outside_the_region_fails():
    scene = chair_room()
    env, _ = make_env(scene, 3.0, 3.5, heading=0.0)
    _, done, info = env.step(0)
    assert done and info["metrics"]["success"] is False and info["metrics"]["spl"] == 0.0
    assert info["metrics"]["dts"] == pytest.approx(env._start_distance - 1.0, abs=1e-6)
