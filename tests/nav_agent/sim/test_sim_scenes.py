"""Scene loading: shipped examples, all of ../shared, bad input, Gibson maps and episodes."""

from __future__ import annotations

import bz2
import gzip
import json
import math
import pickle

import numpy as np
import pytest
from sim_builders import box_room, first_asset, placed, shared_path

from nav_agent.categories import load_categories
from nav_agent.sim import (
    ObjectNavEnv,
    SceneError,
    SimConfig,
    generate_episodes,
    load_episodes,
    load_gibson,
    load_houses,
    save_episodes,
    scene_from_house,
    scene_index,
)
from nav_agent.sim.convert_assets import convert_asset_database
from nav_agent.sim.episodes import heading_from_quaternion
from nav_agent.sim.procthor import example_houses_path, load_example_houses

SMALL = SimConfig(width=160, height=120)


def test_every_shipped_example_house_loads_and_runs():
    scenes = load_example_houses()
    assert len(scenes) >= 4
    for scene in scenes:
        geo = scene.build()
        assert geo.navigable.sum() * 0.05**2 > 10.0  # at least 10 m^2 to walk on
        assert scene.report.skipped == []
        assert scene.goals_present()
        episodes = generate_episodes([scene], per_goal=1, seed=3)
        assert {e.goal for e in episodes} == set(scene.goals_present())
        env = ObjectNavEnv(scene, episodes[0], SMALL)
        obs = env.reset()
        assert obs["rgb"].shape == (120, 160, 3) and obs["rgb"].std() > 0
    total = sum(p.stat().st_size for p in example_houses_path().iterdir())
    assert total < 2_000_000


def test_truncated_and_corrupt_house_files(tmp_path):
    good = json.dumps(box_room(4.0, 4.0))
    bad = tmp_path / "truncated.json"
    bad.write_text(good[: len(good) // 2])
    with pytest.raises(SceneError, match=r"truncated\.json.*not valid JSON"):
        load_houses(bad)
    gz = tmp_path / "houses.jsonl.gz"
    gz.write_bytes(gzip.compress((good + "\n").encode())[:-10])
    with pytest.raises(SceneError, match=r"houses\.jsonl\.gz"):
        load_houses(gz)
    no_rooms = tmp_path / "norooms.json"
    no_rooms.write_text(json.dumps({"walls": []}))
    with pytest.raises(SceneError, match="missing field 'rooms'"):
        load_houses(no_rooms)
    bad_poly = box_room(4.0, 4.0)
    bad_poly["rooms"][0]["floorPolygon"][1] = {"x": "a", "z": 1}
    with pytest.raises(SceneError, match=r"rooms\[0\]\.floorPolygon"):
        scene_from_house(bad_poly, "h", "house.json")
    with pytest.raises(SceneError, match="file not found"):
        load_houses(tmp_path / "absent.json")


def test_house_with_no_navigable_cell():
    tiny = box_room(0.3, 0.3)  # smaller than the agent
    scene = scene_from_house(tiny, "tiny", "tiny.json")
    with pytest.raises(SceneError, match=r"tiny\.json: .*no navigable cell"):
        scene.build()


def test_unknown_assets_kept_by_type_or_skipped_and_counted():
    objs = [
        placed("NoSuchSofa_99", 2.0, 0.4, 1.0, objectType="Sofa"),
        placed("Mystery_1", 1.0, 0.4, 3.0),
        placed("Mystery_2", 1.0, 0.4, 3.0, objectType="Spaceship"),
        placed(first_asset("Bed"), 3.0, 0.3, 3.0, children=[placed("Mystery_3", 3, 1, 3)]),
    ]
    scene = scene_from_house(box_room(5.0, 5.0, objs), "h", "h.json")
    report = scene.report
    assert report.objects == 5 and report.kept == 2 and report.kept_by_type_size == 1
    assert len(report.skipped) == 3 and any("Mystery_1" in s for s in report.skipped)
    sofa = load_categories().goal_index("sofa")
    assert sofa in scene.goals_present()


def test_door_hole_lets_the_agent_through():
    house = box_room(8.0, 4.0, [placed(first_asset("Bed"), 7.0, 0.3, 2.0)])
    house["rooms"].append(dict(house["rooms"][0], id="room|1"))
    house["rooms"][0]["floorPolygon"] = [
        {"x": x, "y": 0, "z": z} for x, z in [(0, 0), (0, 4), (4, 4), (4, 0)]
    ]
    house["rooms"][1]["floorPolygon"] = [
        {"x": x, "y": 0, "z": z} for x, z in [(4, 0), (4, 4), (8, 4), (8, 0)]
    ]
    mid = {"id": "wall|mid", "roomId": "room|0", "polygon": [
        {"x": 4, "y": 0, "z": 0}, {"x": 4, "y": 0, "z": 4},
        {"x": 4, "y": 2.5, "z": 0}, {"x": 4, "y": 2.5, "z": 4}]}  # fmt: skip
    house["walls"].append(mid)
    closed = scene_from_house(house, "closed", "<t>")
    house["doors"] = [{"wall0": "wall|mid", "wall1": "wall|none", "holePolygon": [
        {"x": 1.5, "y": 0, "z": 0}, {"x": 2.5, "y": 2.1, "z": 0}]}]  # fmt: skip
    opened = scene_from_house(house, "open", "<t>")
    bed = load_categories().goal_index("bed")
    frame = opened.geometry.frame
    i, j = frame.cell_of(1.0, 2.0)
    assert np.isinf(closed.distance_field(bed).distance[i, j])
    d = float(opened.distance_field(bed).distance[i, j])
    assert 3.5 < d < 6.0  # 1 m to the door, then to within 1 m of the bed at x = 7 +- 1


def test_episode_generator_is_seeded_and_in_range(tmp_path):
    scenes = load_example_houses()[:2]
    a = generate_episodes(scenes, per_goal=3, seed=7)
    b = generate_episodes(list(reversed(scenes)), per_goal=3, seed=7)
    assert sorted(e.to_json()["episode_id"] for e in a) == sorted(
        e.to_json()["episode_id"] for e in b
    )
    assert {e.episode_id: e.start_position for e in a} == {
        e.episode_id: e.start_position for e in b
    }
    c = generate_episodes(scenes, per_goal=3, seed=8)
    assert [e.start_position for e in a] != [e.start_position for e in c]
    by_key = scene_index(scenes)
    for ep in a:
        scene = by_key[ep.key]
        env = ObjectNavEnv(scene, ep, SimConfig(render=False))
        env.reset()
        assert 1.0 < env._start_distance <= 30.0
        assert env._start_distance == pytest.approx(ep.info["geodesic_distance"], abs=1e-3)
    path = save_episodes(tmp_path / "eps.json.gz", a)
    back = load_episodes(path)
    assert [e.episode_id for e in back] == [e.episode_id for e in a]
    for x, y in zip(back, a, strict=True):
        assert x.start_heading == pytest.approx(y.start_heading)
        assert x.start_position == y.start_position and x.goal == y.goal


def test_quaternion_orders_and_heading_convention():
    h = math.radians(90)
    wxyz = [math.cos(h / 2), 0, math.sin(h / 2), 0]
    xyzw = [0, math.sin(h / 2), 0, math.cos(h / 2)]
    assert heading_from_quaternion(wxyz) == pytest.approx(h)
    assert heading_from_quaternion(xyzw) == pytest.approx(h)
    assert heading_from_quaternion([1, 0, 0, 0]) == 0.0
    with pytest.raises(ValueError):
        heading_from_quaternion([0.5, 0.5, 0.5, 0.5])


def _tiny_semexp(tmp_path, nav_rows=slice(10, 50), nav_cols=slice(10, 70)):
    sem = np.zeros((16, 60, 80), dtype=np.float64)
    sem[0, nav_rows, nav_cols] = 1.0
    sem[1, 30:33, 62:66] = 1.0  # a chair beyond the navigable strip's end
    sem[1, 30:33, 66:70] = 0.0
    sem[0, 30:33, 62:66] = 0.0
    maps = {"Tiny": {0: {"floor_height": 0.1, "sem_map": sem, "origin": np.array([-150, 200])}}}
    path = tmp_path / "tiny_info.pbz2"
    with bz2.open(path, "wb") as fh:
        pickle.dump(maps, fh)
    return path


def test_gibson_world_to_cell_and_heading(tmp_path):
    maps = _tiny_semexp(tmp_path)
    # origin (cm) [-150, 200] -> min_x = -1.5, min_y = 2.0; row along x, col along z
    row, col = 20, 15
    start = [2.0 + (row + 0.5) / 20, 0.1, -1.5 + (col + 0.5) / 20]
    ep = {
        "episode_id": 0,
        "scene_id": "gibson_semantic/Tiny.glb",
        "start_position": start,
        "start_rotation": [math.cos(-math.pi / 4), 0, math.sin(-math.pi / 4), 0],  # -90 deg
        "object_category": "chair",
        "object_id": 0,
        "floor_id": 0,
    }
    content = tmp_path / "eps" / "content"
    content.mkdir(parents=True)
    with gzip.open(content / "Tiny_episodes.json.gz", "wt") as fh:
        json.dump({"episodes": [ep]}, fh)
    scenes, episodes = load_gibson(maps, tmp_path / "eps")
    assert len(episodes) == 1 and episodes[0].key == ("Tiny", 0)
    scene = scene_index(scenes)[episodes[0].key]
    assert scene.geometry.frame.cell_of(start[0], start[2]) == (row, col)
    env = ObjectNavEnv(scene, episodes[0], SMALL)
    env.reset()
    _, _, info = env.step("move_forward")  # heading -90 deg looks along +x: row grows
    x, z, _ = info["pose"]
    assert x == pytest.approx(start[0] + 0.25) and z == pytest.approx(start[2])


def test_gibson_bad_maps(tmp_path):
    maps = _tiny_semexp(tmp_path, nav_rows=slice(0, 0))
    with pytest.raises(SceneError, match="no navigable cell"):
        load_gibson(maps)
    broken = tmp_path / "broken_info.pbz2"
    broken.write_bytes(maps.read_bytes()[:40])
    with pytest.raises(SceneError, match=r"broken_info\.pbz2.*corrupt or truncated"):
        load_gibson(broken)
    with pytest.raises(SceneError, match=r"no .*_episodes\.json\.gz"):
        load_gibson(_tiny_semexp(tmp_path), tmp_path / "empty")


@pytest.mark.slow
def test_gibson_train_scenes_and_generated_starts_on_channel_zero(tmp_path):
    maps_file = shared_path("gibson", "train_info.pbz2")
    with bz2.open(maps_file, "rb") as fh:
        raw = pickle.load(fh)
    scenes = load_gibson(maps_file)[0]
    assert len(scenes) == 25
    from nav_agent.sim.episodes import write_gibson_episodes

    write_gibson_episodes(maps_file, tmp_path, per_goal=2, seed=0)
    scenes, episodes = load_gibson(maps_file, tmp_path)
    assert len(episodes) > 100
    by_key = scene_index(scenes)
    for ep in episodes:
        entry = raw[ep.scene][ep.floor_id]
        min_x, min_y = np.asarray(entry["origin"]) / 100.0
        pos = ep.start_position
        # the benchmark's world -> cell formula, independent of the simulator's code
        r, c = int((pos[0] - min_y) * 20), int((pos[2] - min_x) * 20)
        assert entry["sem_map"][0, r, c] > 0
        assert entry["sem_map"][1 + ep.goal].any()
        assert 1.0 < ep.info["geodesic_distance"] <= 30.0
    for ep in episodes[::40]:
        env = ObjectNavEnv(by_key[ep.key], ep, SMALL)
        obs = env.reset()
        assert obs["depth"].max() > 0


def test_convert_asset_database():
    raw = {
        "Chair": [
            {"assetId": "c1", "boundingBox": {"x": 0.5, "y": 1.0, "z": 0.5}},
            {"assetId": "c2", "boundingBox": {"x": 0.7, "y": 0.8, "z": 0.6}},
        ]
    }
    table = convert_asset_database(raw, "db.json")
    assert table["assets"]["c2"] == ["Chair", 0.7, 0.8, 0.6]
    assert table["type_sizes"]["Chair"] == [0.6, 0.9, 0.55]
    with pytest.raises(SceneError, match=r"db\.json"):
        convert_asset_database({"Chair": [{"assetId": "x"}]}, "db.json")
