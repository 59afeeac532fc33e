"""Can the camera see the goal instances? A check of scene building, not of an agent.

For each instance (an 8-connected component of a goal category's footprint cells) up to
``POSES_PER_INSTANCE`` navigable poses within ``VIEW_RADIUS_M`` (straight line) of it are
sampled, seeded; each pose faces the instance's centre with the camera level (tilt 0, the
agent's default) and renders one semantic frame. The instance counts as *visible* from a pose
when at least ``VISIBLE_MIN_PIXELS`` pixels carry its category, have a valid depth reading
(inside the sensor's range, so the agent's map would take them) and back-project to within
``NEAR_INSTANCE_M`` of the instance's cells. Poses lie on navigable cells connected to a
start cell, so the agent could stand there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ..categories import load_categories
from .config import SimConfig
from .geometry import disk
from .render import get_renderer
from .scene import Scene

VIEW_RADIUS_M = 3.0  # poses: navigable cells within this straight-line distance of the instance
POSES_PER_INSTANCE = 24  # at most this many poses per instance
VISIBLE_MIN_PIXELS = 10  # labelled pixels (valid depth, on the instance) that make it visible
NEAR_INSTANCE_M = 0.3  # a labelled pixel's back-projection within this of the instance's cells
VISIBILITY_RESOLUTION = (160, 120)  # the evaluation's sensor resolution
_EIGHT = np.ones((3, 3), dtype=bool)


@dataclass(frozen=True)
class InstanceVisibility:
    scene: str
    goal: int
    cells: int  # footprint cells of the instance
    centre_xz: tuple[float, float]
    poses: int  # poses tried
    visible_poses: int  # poses from which it is visible
    best_pixels: int  # most labelled on-instance pixels in one frame

    @property
    def visible(self) -> bool:
        return self.visible_poses > 0


def goal_instances(mask: np.ndarray) -> list[np.ndarray]:
    """Boolean masks of the 8-connected components of a footprint grid."""
    lab, n = ndimage.label(mask, structure=_EIGHT)
    return [lab == k for k in range(1, n + 1)]


def reachable_cells(scene: Scene) -> np.ndarray:
    """Navigable cells connected (8-neighbourhood) to at least one start cell."""
    geo = scene.geometry
    lab, _ = ndimage.label(geo.navigable, structure=_EIGHT)
    keep = np.unique(lab[geo.start_cells & geo.navigable])
    keep = keep[keep > 0]
    return np.isin(lab, keep)


def _pixel_offsets(config: SimConfig) -> np.ndarray:
    """x / depth of every pixel column (camera right positive)."""
    focal = config.width / 2.0 / math.tan(math.radians(config.hfov_deg) / 2.0)
    cols = np.arange(config.width, dtype=np.float64) + 0.5 - config.width / 2.0
    return np.broadcast_to(cols / focal, (config.height, config.width))


def _on_instance_pixels(
    scene: Scene,
    config: SimConfig,
    category: int,
    near: np.ndarray,
    eye_xz: tuple[float, float],
    heading: float,
) -> int:
    geo = scene.geometry
    renderer = get_renderer(config.width, config.height, config.hfov_deg)
    eye = np.array([eye_xz[0], config.camera_height_m, eye_xz[1]])
    _rgb, depth, sem = renderer.render(
        scene.uid, geo.vertices, geo.vertex_categories, eye, heading, 0.0
    )
    sel = (sem == category) & (depth >= config.min_depth_m) & (depth <= config.max_depth_m)
    if not sel.any():
        return 0
    d = depth[sel].astype(np.float64)
    right = d * _pixel_offsets(config)[sel]
    s, c = math.sin(heading), math.cos(heading)
    # forward = (-sin h, -cos h), right = (cos h, -sin h) in world (x, z)
    xs = eye_xz[0] - d * s + right * c
    zs = eye_xz[1] - d * c - right * s
    cells = geo.frame.cells_of(np.stack([xs, zs], axis=1))
    h, w = near.shape
    ok = (cells[:, 0] >= 0) & (cells[:, 0] < h) & (cells[:, 1] >= 0) & (cells[:, 1] < w)
    cells = cells[ok]
    return int(near[cells[:, 0], cells[:, 1]].sum())


def scene_visibility(
    scene: Scene,
    goals: list[int] | None = None,
    poses_per_instance: int = POSES_PER_INSTANCE,
    view_radius_m: float = VIEW_RADIUS_M,
    seed: int = 0,
) -> list[InstanceVisibility]:
    """Visibility of every instance of the given (default: all present) goal categories."""
    geo = scene.geometry
    table = load_categories()
    config = SimConfig(*VISIBILITY_RESOLUTION)
    stand = reachable_cells(scene)
    res = geo.frame.res
    rng = np.random.default_rng(seed)
    out = []
    for goal in goals if goals is not None else scene.goals_present():
        category = table.goal_id(goal)
        for inst in goal_instances(geo.goal_cells[goal]):
            near = ndimage.binary_dilation(inst, structure=disk(NEAR_INSTANCE_M / res))
            dist = ndimage.distance_transform_edt(~inst) * res
            cand = np.argwhere(stand & (dist <= view_radius_m))
            ii, jj = np.nonzero(inst)
            cx = geo.frame.x0 + (float(ii.mean()) + 0.5) * res  # the instance's centroid
            cz = geo.frame.z0 + (float(jj.mean()) + 0.5) * res
            if len(cand) > poses_per_instance:
                cand = cand[np.sort(rng.choice(len(cand), poses_per_instance, replace=False))]
            counts = []
            for i, j in cand:
                x, z = geo.frame.center_of(int(i), int(j))
                heading = math.atan2(-(cx - x), -(cz - z))  # face the instance's centre
                counts.append(_on_instance_pixels(scene, config, category, near, (x, z), heading))
            out.append(
                InstanceVisibility(
                    scene.name,
                    goal,
                    int(inst.sum()),
                    (round(cx, 2), round(cz, 2)),
                    len(cand),
                    sum(c >= VISIBLE_MIN_PIXELS for c in counts),
                    max(counts, default=0),
                )
            )
    return out
