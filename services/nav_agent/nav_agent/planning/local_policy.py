"""Deterministic local policy: follow the FMM distance field with turn/forward actions.

The subgoal is the cell with the lowest distance within `lookahead` of the agent that is in
straight line of sight through traversable cells. The agent turns (30 degrees) toward it
while the heading error exceeds the threshold (15 degrees by default), else moves forward.
Headings are CCW from the start heading; a map direction (drow, dcol) has heading
atan2(-drow, dcol).
"""

from __future__ import annotations

import math

import numpy as np

STOP, FORWARD, TURN_LEFT, TURN_RIGHT, LOOK_UP, LOOK_DOWN = 0, 1, 2, 3, 4, 5


def wrap_angle(a: float) -> float:
    """Wrap to (-pi, pi]."""
    w = math.fmod(a + math.pi, 2 * math.pi)
    if w <= 0:
        w += 2 * math.pi
    return w - math.pi


def heading_to(src: tuple[float, float], dst: tuple[float, float]) -> float:
    return math.atan2(-(dst[0] - src[0]), dst[1] - src[1])


def line_of_sight(
    free: np.ndarray, a: tuple[int, int], b: tuple[int, int], skip_end: int = 0
) -> bool:
    """True when every cell on the segment a-b (excluding the last `skip_end` cells) is free."""
    n = max(abs(b[0] - a[0]), abs(b[1] - a[1]))
    if n == 0:
        return bool(free[a])
    t = np.linspace(0.0, 1.0, 2 * n + 1)
    rows = np.rint(a[0] + t * (b[0] - a[0])).astype(np.int64)
    cols = np.rint(a[1] + t * (b[1] - a[1])).astype(np.int64)
    if skip_end > 0:
        far = np.maximum(np.abs(rows - b[0]), np.abs(cols - b[1])) >= skip_end
        rows, cols = rows[far], cols[far]
    return bool(free[rows, cols].all())


def local_action(
    dist: np.ndarray,
    traversable: np.ndarray,
    agent: tuple[int, int],
    heading_rad: float,
    lookahead_cells: float,
    turn_threshold_deg: float,
) -> tuple[int, tuple[int, int] | None]:
    """Next action and the subgoal cell; (STOP, None) when no lower cell is reachable."""
    h, w = dist.shape
    rad = math.ceil(lookahead_cells)
    r, c = agent
    r0, r1 = max(r - rad, 0), min(r + rad + 1, h)
    c0, c1 = max(c - rad, 0), min(c + rad + 1, w)
    rr, cc = np.mgrid[r0:r1, c0:c1]
    in_disc = (rr - r) ** 2 + (cc - c) ** 2 <= lookahead_cells**2
    here = dist[r, c]
    local = np.where(in_disc, dist[r0:r1, c0:c1], np.inf)
    order = np.argsort(local, axis=None)
    for flat in order[:32]:  # the lowest few candidates, nearest-to-goal first
        v = local.flat[flat]
        if not np.isfinite(v) or v >= here:
            break
        sub = (int(rr.flat[flat]), int(cc.flat[flat]))
        if sub == agent or not line_of_sight(traversable, agent, sub):
            continue
        err = wrap_angle(heading_to(agent, sub) - heading_rad)
        if abs(err) > math.radians(turn_threshold_deg):
            return (TURN_LEFT if err > 0 else TURN_RIGHT), sub
        return FORWARD, sub
    return STOP, None
