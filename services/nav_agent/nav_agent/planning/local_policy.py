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

from nav_agent.contracts import MOVE_FORWARD, STOP, TURN_LEFT, TURN_RIGHT
from nav_agent.grid import disc_in_window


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
    # the look-ahead disc, without the rounding allowance (as recorded; see grid.py)
    (r0, r1, c0, c1), in_disc = disc_in_window(agent, lookahead_cells, dist.shape, tolerance=0.0)
    here = dist[agent]
    local = np.where(in_disc, dist[r0:r1, c0:c1], np.inf)
    width = c1 - c0
    order = np.argsort(local, axis=None, kind="stable")  # ties: row-major, on any CPU
    for flat in order[:32]:  # the lowest few candidates, nearest-to-goal first
        v = local.flat[flat]
        if not np.isfinite(v) or v >= here:
            break
        sub = (r0 + int(flat) // width, c0 + int(flat) % width)
        if sub == agent or not line_of_sight(traversable, agent, sub):
            continue
        err = wrap_angle(heading_to(agent, sub) - heading_rad)
        if abs(err) > math.radians(turn_threshold_deg):
            return (TURN_LEFT if err > 0 else TURN_RIGHT), sub
        return MOVE_FORWARD, sub
    return STOP, None
