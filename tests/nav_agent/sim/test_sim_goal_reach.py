"""Goals the camera can see and reach: Gibson support furniture, the geodesic success region
(never through a wall) and the episode generator's rejections."""

from __future__ import annotations

import bz2
import math
import pickle

import numpy as np
import pytest
from sim_builders import box_room, first_asset, placed, shared_path

from nav_agent.categories import load_categories
from nav_agent.config import MapConfig
from nav_agent.mapping.projection import AgentPose
from nav_agent.mapping.semantic_map import SemanticMap
from nav_agent.sim import (
    Episode,
    GenerationReport,
    ObjectNavEnv,
    SimConfig,
    generate_episodes,
    load_gibson_maps,
    scene_from_house,
)
from nav_agent.sim.geometry import GridFrame
from nav_agent.sim.motion import can_drive_out
from nav_agent.sim.scene import Scene, SceneGeometry
from nav_agent.sim.visibility import scene_visibility

TABLE = load_categories()
TV = TABLE.goal_index("tv")
BED = TABLE.goal_index("bed")
CHAIR = TABLE.goal_index("chair")
RES = 0.05


def _tv_map(tmp_path):
    """SemExp-style map: a front room, a tv 6 cells (30 cm) beyond its floor on unlabelled
    cells, and a closed back room whose floor is 10 cells (50 cm) behind the tv."""
    sem = np.zeros((16, 85, 100), dtype=np.float64)
    sem[0, 10:48, 10:90] = 1.0  # front floor (traversable = dilated by 2: rows 8..49)
    sem[6, 55:57, 40:56] = 1.0  # tv: channel 6
    sem[0, 68:79, 10:90] = 1.0  # back floor (traversable from row 66)
    maps = {"TvRoom": {0: {"floor_height": 0.0, "sem_map": sem, "origin": np.array([0, 0])}}}
    path = tmp_path / "tv_info.pbz2"
    with bz2.open(path, "wb") as fh:
        pickle.dump(maps, fh)
    return load_gibson_maps(path)[0]


def test_tv_beyond_the_floor_is_seen_mapped_and_reachable(tmp_path):
    scene = _tv_map(tmp_path)
    (vis,) = scene_visibility(scene, [TV])
    assert vis.visible, f"tv not visible from any of {vis.poses} poses"
    # mappable: one frame facing it (heading -90 deg looks along +x = growing rows)
    x, z = scene.geometry.frame.center_of(30, 48)
    ep = Episode("tv", scene.name, TV, (x, 0.0, z), -math.pi / 2)
    env = ObjectNavEnv(scene, ep, SimConfig(160, 120))
    obs = env.reset()
    smap = SemanticMap(MapConfig(), env.sensor_spec, TABLE.num_categories)
    smap.update(obs["depth"], obs["semantic"], AgentPose.from_obs(obs["gps"], obs["compass"]))
    assert TABLE.goal_id(TV) in smap.mapped_categories
    # reachable over its support: the floor in front of it lies in the success region
    field = scene.distance_field(TV)
    assert field.goal_distance[49, 48] < 0.5 and field.goal_region[49, 48]


def test_gibson_region_does_not_pass_the_wall_behind_the_tv(tmp_path):
    scene = _tv_map(tmp_path)
    field = scene.distance_field(TV)
    geo = scene.geometry
    back = (67, 48)  # 11 cells (0.55 m) straight-line from the tv, behind a wall
    assert geo.navigable[back] and not geo.navigable[60, 48]
    assert np.isinf(field.goal_distance[back]) and not field.goal_region[back]
    assert not field.goal_region[66:, :].any() and field.goal_region[:50, :].any()


def _two_rooms(door: bool):
    """Two 4 x 4 m rooms split by a wall at x = 4; a bed against the wall in the right room;
    with `door`, an opening at z in [0.2, 1.2]."""
    house = box_room(8.0, 4.0, [placed(first_asset("Bed"), 5.2, 0.455, 2.8)])
    house["rooms"].append(dict(house["rooms"][0], id="room|1"))
    house["rooms"][0]["floorPolygon"] = [
        {"x": x, "y": 0, "z": z} for x, z in [(0, 0), (0, 4), (4, 4), (4, 0)]
    ]
    house["rooms"][1]["floorPolygon"] = [
        {"x": x, "y": 0, "z": z} for x, z in [(4, 0), (4, 4), (8, 4), (8, 0)]
    ]
    house["walls"].append(
        {
            "id": "wall|mid",
            "roomId": "room|0",
            "polygon": [
                {"x": 4, "y": 0, "z": 0},
                {"x": 4, "y": 0, "z": 4},
                {"x": 4, "y": 2.5, "z": 0},
                {"x": 4, "y": 2.5, "z": 4},
            ],
        }
    )
    if door:
        house["doors"] = [
            {
                "wall0": "wall|mid",
                "wall1": "wall|none",
                "holePolygon": [{"x": 0.2, "y": 0, "z": 0}, {"x": 1.2, "y": 2.1, "z": 0}],
            }
        ]
    return scene_from_house(house, f"two_rooms_{door}", "<test>")


def test_procthor_region_is_geodesic_not_through_the_wall():
    scene = _two_rooms(door=True)
    geo = scene.geometry
    field = scene.distance_field(BED)
    bed = geo.goal_cells[BED]
    straight = _straight_line_m(bed)
    i, j = geo.frame.cell_of(3.6, 2.8)  # left of the wall, beside the bed
    assert geo.navigable[i, j] and straight[i, j] < 1.0  # the old disk reached here
    assert not field.goal_region[i, j]
    assert field.goal_distance[i, j] > 2.0  # round through the door at z < 1.2
    left = np.zeros_like(bed)
    left[: geo.frame.cell_of(4.0, 0.0)[0] - 1] = True
    assert not (field.goal_region & left).any()
    right = field.goal_region & ~left
    assert right.any() and (straight[right] <= 1.0 + RES).all()


def _straight_line_m(mask: np.ndarray) -> np.ndarray:
    from scipy import ndimage

    return ndimage.distance_transform_edt(~mask) * RES


def test_generator_rejects_starts_whose_goal_lies_only_through_a_wall():
    scene = _two_rooms(door=False)
    report = GenerationReport()
    episodes = generate_episodes([scene], per_goal=50, seed=0, goals=[BED], report=report)
    assert episodes and report.through_wall_cells > 0
    assert all(ep.start_position[0] > 4.0 for ep in episodes)  # none in the left room


def _pocket_scene() -> Scene:
    """A 3 x 3 m room with a chair in one corner and a 2 x 2-cell pocket at the end of a 2 m
    long, one-cell (5 cm) wide corridor: the FMM reaches it, the agent's steps rarely can."""
    shape = (110, 60)
    nav = np.zeros(shape, dtype=bool)
    nav[:60, :] = True
    nav[60:100, 30] = True  # corridor along +x (rows)
    nav[100:102, 30:32] = True  # pocket
    start = np.zeros(shape, dtype=bool)
    start[56:60, 25:35] = True
    start[100:102, 30:32] = True
    goals = {g: np.zeros(shape, dtype=bool) for g in range(len(TABLE.goal_names))}
    goals[CHAIR][:4, :4] = True
    labels = np.where(goals[CHAIR], TABLE.goal_id(CHAIR), 0).astype(np.int16)
    frame = GridFrame(0.0, 0.0, RES, shape)

    def build() -> SceneGeometry:
        return SceneGeometry(
            frame,
            nav,
            nav,
            start,
            labels,
            goals,
            np.zeros((0, 6), np.float32),
            np.zeros(0, np.int32),
            2.5,
        )

    return Scene("pocket", "synthetic", "<test>", build)


def test_drive_out_of_a_pocket_needs_an_aligned_heading():
    geo = _pocket_scene().geometry
    x, z = geo.frame.center_of(100, 30)
    assert can_drive_out(geo, x, z, math.pi / 2)  # forward = -x: straight up the corridor
    assert not can_drive_out(geo, x, z, math.pi / 2 + math.radians(15))  # every turn is off
    assert can_drive_out(geo, *geo.frame.center_of(55, 30), 0.3)


def test_generator_rejects_and_counts_starts_the_agent_cannot_drive_out_of():
    scene = _pocket_scene()
    report = GenerationReport()
    episodes = generate_episodes([scene], per_goal=1000, seed=0, goals=[CHAIR], report=report)
    geo = scene.geometry
    assert report.no_drive_out >= 1
    assert report.drawn == len(episodes) + report.no_drive_out
    for ep in episodes:
        x, _, z = ep.start_position
        assert can_drive_out(geo, x, z, ep.start_heading)


@pytest.mark.slow
def test_shared_gibson_tvs_behind_support_and_inside_a_chair_are_visible():
    maps = shared_path("gibson", "train_info.pbz2")
    scenes = {s.name: s for s in load_gibson_maps(maps)}
    # Cosmos: the tv lies 7 cells beyond the floor; Ranchester: inside a chair's cells
    for name in ("Cosmos", "Ranchester"):
        rows = scene_visibility(scenes[name], [TV])
        assert rows and all(r.visible for r in rows), f"{name}: {rows}"
        field = scenes[name].distance_field(TV)
        assert field.goal_region.any()
