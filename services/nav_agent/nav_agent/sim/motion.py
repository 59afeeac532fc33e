"""The agent's discrete motion on the navigable grid: one forward step, and whether a start
pose lets the agent drive away at all (used by the episode generator)."""

from __future__ import annotations

import heapq
import math

import numpy as np

from .config import COLLISION_SAMPLE_M, FORWARD_STEP_M, TURN_DEG
from .scene import SceneGeometry

# A generated start is kept when forward steps and turns can take the agent at least this far
# (straight line) from it; starts in a pocket of the navigable grid (a 20 cm gap, a sliver
# between furniture) are rejected. The search stops, answering yes, after this many poses.
DRIVE_OUT_M = 1.0
DRIVE_OUT_MAX_POSES = 20000


def forward_vector(heading: float) -> tuple[float, float]:
    """World (x, z) of the view direction; heading 0 looks along -z, positive turns left."""
    return -math.sin(heading), -math.cos(heading)


def step_target(
    geo: SceneGeometry, x: float, z: float, heading: float, distance: float
) -> tuple[float, float] | None:
    """Where a forward step of `distance` ends, or None when one of its samples (every
    `COLLISION_SAMPLE_M`) leaves the navigable grid (a collision: the pose stays)."""
    fx, fz = forward_vector(heading)
    n = max(1, math.ceil(distance / COLLISION_SAMPLE_M))
    t = np.linspace(distance / n, distance, n)
    pts = np.stack([x + fx * t, z + fz * t], axis=1)
    cells = geo.frame.cells_of(pts)
    h, w = geo.navigable.shape
    inside = (cells[:, 0] >= 0) & (cells[:, 0] < h) & (cells[:, 1] >= 0) & (cells[:, 1] < w)
    if not inside.all() or not geo.navigable[cells[:, 0], cells[:, 1]].all():
        return None
    return float(pts[-1, 0]), float(pts[-1, 1])


def can_drive_out(
    geo: SceneGeometry,
    x: float,
    z: float,
    heading: float,
    reach_m: float = DRIVE_OUT_M,
    forward_m: float = FORWARD_STEP_M,
    turn_deg: float = TURN_DEG,
) -> bool:
    """True when some sequence of forward steps and turns from the pose ends at least
    `reach_m` from it. Best-first search (farthest pose first) over poses deduplicated on a
    `COLLISION_SAMPLE_M` lattice and the turn count."""
    turns = round(360.0 / turn_deg)
    step = math.radians(turn_deg)
    seen: set[tuple[int, int, int]] = set()
    heap: list[tuple[float, int, float, float, int]] = [(0.0, 0, x, z, 0)]
    order = 1
    while heap:
        _, _, px, pz, k = heapq.heappop(heap)
        key = (round(px / COLLISION_SAMPLE_M), round(pz / COLLISION_SAMPLE_M), k % turns)
        if key in seen:
            continue
        seen.add(key)
        if math.hypot(px - x, pz - z) >= reach_m or len(seen) >= DRIVE_OUT_MAX_POSES:
            return True
        nexts: list[tuple[float, float, int]] = [(px, pz, k + 1), (px, pz, k - 1)]
        target = step_target(geo, px, pz, heading + k * step, forward_m)
        if target is not None:
            nexts.append((target[0], target[1], k))
        for nx, nz, nk in nexts:
            heapq.heappush(heap, (-math.hypot(nx - x, nz - z), order, nx, nz, nk))
            order += 1
    return False
