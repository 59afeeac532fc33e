"""Depth -> semantic map projection on synthetic images with known geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nav_agent.config import MapConfig
from nav_agent.contracts import SensorSpec
from nav_agent.mapping import AgentPose, SemanticMap, camera_points

CAM = SensorSpec(width=160, height=120)
RES = 0.05


def wall_depth(distance_m: float, cam: SensorSpec = CAM) -> np.ndarray:
    """A wall perpendicular to the optical axis at `distance_m`, floor below, level camera."""
    f = cam.focal_px
    yz = (np.arange(cam.height) + 0.5 - cam.height / 2) / f
    z_floor = np.where(yz > 0, cam.camera_height_m / np.maximum(yz, 1e-9), np.inf)
    z = np.minimum(z_floor, distance_m)[:, None] * np.ones((1, cam.width))
    return z[..., None].astype(np.float32)


def make_map(size_m: float = 12.0) -> SemanticMap:
    return SemanticMap(MapConfig(map_size_m=size_m), CAM, num_categories=5)


def test_points_of_a_wall_lie_on_the_wall_plane():
    pc = camera_points(wall_depth(2.0), CAM, 0.0, AgentPose(0, 0, 0))
    wall = np.abs(pc.forward - 2.0) < 1e-4
    assert wall.sum() > 0.5 * CAM.width * CAM.height
    half = 2.0 * math.tan(math.radians(CAM.hfov_deg) / 2)
    assert np.all(np.abs(pc.left[wall]) <= half + 1e-3)
    assert np.all(np.abs(pc.up[~wall]) < 1e-4)  # the rest is floor


def test_wall_lands_in_the_right_cells():
    m = make_map()
    m.update(wall_depth(2.0), None, AgentPose(0.0, 0.0, 0.0))
    c0 = m.centre
    obst = m.obstacles.astype(bool)
    rows, cols = np.nonzero(obst)
    assert set(np.unique(cols)) <= {c0 + 40, c0 + 41}  # 2.0 m / 5 cm = 40 cells ahead
    half_cells = 2.0 * math.tan(math.radians(CAM.hfov_deg) / 2) / RES
    assert rows.min() >= c0 - half_cells - 1 and rows.max() <= c0 + half_cells + 1
    assert rows.max() - rows.min() >= 2 * half_cells - 2  # the whole width is mapped
    expl = m.explored.astype(bool)
    # free space between the agent and the wall is explored, nothing beyond the wall
    assert expl[c0, c0 + 5 : c0 + 40].all()
    assert not expl[:, c0 + 42 :].any()
    assert not expl[:, : c0 - 7].any()  # behind the agent only its own disc is known


def test_heading_and_position_rotate_the_projection():
    m = make_map()
    # agent 1 m forward and 0.5 m right of the start, facing left (+90 degrees)
    pose = AgentPose.from_obs(np.array([1.0, 0.5]), np.array([math.pi / 2]))
    m.update(wall_depth(1.5), None, pose)
    rows, cols = np.nonzero(m.obstacles)
    ar, ac = m.pose_cell(pose)
    assert (ar, ac) == (m.centre + 10, m.centre + 20)
    assert set(np.unique(rows)) <= {ar - 30, ar - 31}  # 1.5 m toward smaller rows (= left)
    assert abs(np.mean(cols) - ac) < 2


def test_tilt_down_maps_only_floor_and_its_near_edge():
    tilt = -math.radians(30)
    f = CAM.focal_px
    yz = (np.arange(CAM.height) + 0.5 - CAM.height / 2) / f
    xz = (np.arange(CAM.width) + 0.5 - CAM.width / 2) / f
    vert = math.sin(tilt) - yz * math.cos(tilt)  # upward per unit depth
    z = np.where(vert < 0, CAM.camera_height_m / -np.minimum(vert, -1e-9), 0.0)
    depth = np.repeat(z[:, None], CAM.width, axis=1)
    depth = np.where(depth <= CAM.max_depth_m, depth, 0.0)[..., None].astype(np.float32)
    pc = camera_points(depth, CAM, tilt, AgentPose(0, 0, 0))
    assert np.allclose(pc.up, 0.0, atol=1e-4)
    m = make_map()
    m.update(depth, None, AgentPose(0, 0, 0), tilt_rad=tilt)
    assert not m.obstacles.any()
    vfov_half = math.atan(CAM.height / 2 / f)
    near = CAM.camera_height_m / math.tan(vfov_half + math.radians(30))
    nearest_pt = pc.forward[np.abs(pc.left) < 0.05].min()
    assert nearest_pt == pytest.approx(near, abs=0.03)
    del xz


def test_labelled_points_fill_their_category_channel():
    m = make_map()
    sem = np.zeros((CAM.height, CAM.width), np.int32)
    sem[30:60, 70:90] = 3  # a labelled patch on the wall, near the image centre
    m.update(wall_depth(2.0), sem, AgentPose(0, 0, 0))
    rows, cols = np.nonzero(m.category(3))
    assert rows.size > 0 and set(np.unique(cols)) <= {m.centre + 40, m.centre + 41}
    assert abs(rows.mean() - m.centre) < 3
    assert m.mapped_categories == {3}
    assert not m.category(2).any()


def test_only_the_local_window_changes_and_map_fits_a_large_house():
    m = SemanticMap(MapConfig(), CAM, num_categories=53)
    assert m.grid.shape == (55, 960, 960) and m.grid.dtype == np.uint8
    m.update(wall_depth(3.0), None, AgentPose(5.0, 0.0, 0.0))
    r0, r1, c0, c1 = m.bbox
    assert r1 - r0 <= 2 * m.window_radius + 1 and c1 - c0 <= 2 * m.window_radius + 1
    assert not m.grid[:, :, : m.centre + 100 - m.window_radius - 1].any()


def test_bad_depth_shape_is_a_clear_error():
    m = make_map()
    with pytest.raises(ValueError, match="does not match sensor"):
        m.update(np.zeros((10, 10, 1), np.float32), None, AgentPose(0, 0, 0))


def test_target_cells_count_the_frames_that_saw_them():
    m = make_map()
    m.count_category(3)
    sem = np.zeros((CAM.height, CAM.width), np.int32)
    sem[30:60, 70:90] = 3
    sem[30:60, 10:30] = 2
    m.update(wall_depth(2.0), sem, AgentPose(0, 0, 0))
    assert m.hit_frames.max() == 1
    assert not m.hit_frames[m.category(2).astype(bool)].any()  # only the target is counted
    m.update(wall_depth(2.0), sem, AgentPose(0, 0, 0))
    seen_twice = m.hit_frames >= 2
    assert seen_twice.any() and np.array_equal(seen_twice, m.category(3).astype(bool))
    cells = m.counted_cells(2)
    assert cells.shape[0] == seen_twice.sum() and seen_twice[cells[:, 0], cells[:, 1]].all()
    assert m.counted_cells(3).shape[0] == 0  # no cell seen three times yet
    kept = m.counted_cells(2, exclude=cells[:5])
    assert kept.shape[0] == cells.shape[0] - 5 and np.array_equal(kept, cells[5:])


def test_query_api_windows_and_the_changed_window():
    m = make_map()
    m.update(wall_depth(2.0), None, AgentPose(0, 0, 0))
    changed = m.take_changed_window()
    assert changed is not None and m.take_changed_window() is None  # taken once
    win = m.window_around((m.centre, m.centre), 50)
    obst = m.obstacle_mask(win)
    assert obst.dtype == bool and obst.any()  # the wall 2 m ahead (40 cells)
    assert not m.blocked_mask(win).any()
    m.mark_blocked(AgentPose(0, 0, 0), 0.15, 0.2, 0.2)
    assert m.take_changed_window() is not None
    both = m.obstacle_mask(win, with_blocked=True)
    assert (both >= obst).all() and both.sum() > obst.sum()
    rows, cols = np.nonzero(m.blocked)
    assert m.occupied_count(rows, cols) == rows.size
    assert m.occupied_count(np.array([-1, m.cells]), np.array([0, 0])) == 0  # outside: ignored


def box_front_depth(distance_m: float, top_m: float, cam: SensorSpec = CAM) -> np.ndarray:
    """Floor with a box face `top_m` high across the view at `distance_m` (nothing behind it
    within the sensor's range but more floor), level camera."""
    f = cam.focal_px
    yz = (np.arange(cam.height) + 0.5 - cam.height / 2) / f
    z_floor = np.where(yz > 0, cam.camera_height_m / np.maximum(yz, 1e-9), cam.max_depth_m)
    up_at_box = cam.camera_height_m - distance_m * yz
    on_box = (z_floor > distance_m) & (up_at_box >= 0.0) & (up_at_box <= top_m)
    z = np.where(on_box, distance_m, np.minimum(z_floor, cam.max_depth_m))
    return (z[:, None] * np.ones((1, cam.width)))[..., None].astype(np.float32)


def test_top_heights_tell_a_low_box_from_a_wall():
    step = MapConfig().top_height_step_m
    low = make_map()
    low.update(box_front_depth(1.5, 0.4), None, AgentPose(0, 0, 0))
    whole = low.window_around((low.centre, low.centre), low.window_radius)
    tops = low.top_heights_m(whole)
    obstacles = low.obstacle_mask(whole)
    assert obstacles.any() and (tops > 0).sum() == obstacles.sum()  # a top for each obstacle
    assert tops.max() == pytest.approx(0.4, abs=step + 1e-6)
    wall = make_map()
    wall.update(wall_depth(2.0), None, AgentPose(0, 0, 0))
    top_band = CAM.camera_height_m + MapConfig().obstacle_above_camera_m
    wall_tops = wall.top_heights_m(whole)[wall.obstacle_mask(whole)]
    assert wall_tops.min() == pytest.approx(top_band, abs=step + 1e-6)  # the band's top
    wall.reset()
    assert not wall.tops.obstacle.any() and not wall.tops.target.any()


def test_target_top_holds_the_highest_labelled_point_of_the_counted_category():
    m = make_map()
    m.count_category(3)
    sem = np.zeros((CAM.height, CAM.width), np.int32)
    sem[40:60, 70:90] = 3  # on the wall, from just below the image centre row up
    sem[10:30, 70:90] = 2  # higher, but not the counted category
    m.update(wall_depth(2.0), sem, AgentPose(0, 0, 0))
    whole = m.window_around((m.centre, m.centre), m.window_radius)
    tops = m.top_heights_m(whole, of="target")
    labelled = m.category(3)[whole[0] : whole[1], whole[2] : whole[3]].astype(bool)
    assert np.array_equal(tops > 0, labelled)
    yz_top = (40 + 0.5 - CAM.height / 2) / CAM.focal_px  # the patch's highest pixel row
    expected = CAM.camera_height_m - 2.0 * yz_top
    assert tops.max() == pytest.approx(expected, abs=MapConfig().top_height_step_m + 1e-3)
    with pytest.raises(ValueError, match="'walls'"):
        m.top_heights_m(whole, of="walls")  # type: ignore[arg-type]
