"""The `oracle-beyond` policy's reasoner: the true room type of the area beyond each frontier.

`OracleBeyondReasoner.room_beyond(body)` answers, for each entry of `frontiers`, from its
`points_m` (start-frame [forward, left] metres: the points 1.0, 1.25, ..., 2.0 m past the
frontier point along its outward direction, `nav_agent.room_beyond.beyond_cells`, computed by
the agent from its own map): each point inside a room polygon of the house counts for that
room's type, and the distribution is the oracle's smoothed share
(`nav_agent.eval.oracle.room_distribution`). A frontier with no point inside any room (no
outward direction, or past the outer wall) has no evidence (uniform).

`affinity` answers M(target) from the service's knowledge base as `OracleRoomReasoner` does;
a frontier sent without a window (the policy asks for M(target) only) gets the uniform
distribution without evidence. The harness builds it and calls `begin_episode` before each
episode; the agent core never sees the simulator.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from nav_agent.eval.episode_loop import start_frame_to_world
from nav_agent.eval.oracle import OracleRoomReasoner, room_distribution
from nav_agent.reasoner_client import ReasonerRequestError

BEYOND_INFO = {"model": "oracle (true room beyond each frontier)", "backend": "oracle"}


class OracleBeyondReasoner(OracleRoomReasoner):
    """A client for policy `oracle-beyond` (module docstring)."""

    def __init__(self) -> None:
        super().__init__("window")

    def info(self) -> dict[str, Any]:
        return dict(BEYOND_INFO)

    def _frontier_counts(self, k: int, frontier: dict[str, Any]) -> dict[str, int]:
        if "window" not in frontier:
            return {}
        return super()._frontier_counts(k, frontier)

    def point_rooms(self, points_m: list[Any]) -> dict[str, int]:
        """Points per room type among start-frame (forward, left) points."""
        if self._episode is None:
            raise ReasonerRequestError(409, "oracle: begin_episode was not called")
        if not points_m:
            return {}
        pts_m = np.asarray(points_m, dtype=np.float64)
        if pts_m.ndim != 2 or pts_m.shape[1] != 2:
            raise ReasonerRequestError(
                422, f"oracle: points_m must be [[fwd, left], ...], got {points_m!r:.80}"
            )
        xs, zs = start_frame_to_world(self._episode, pts_m[:, 0], pts_m[:, 1])
        pts = np.stack([xs, zs], axis=1)
        return self._count_rooms(pts, np.ones(len(pts), dtype=bool))

    def room_beyond(self, body: dict[str, Any]) -> dict[str, Any]:
        frontiers = body.get("frontiers")
        if not isinstance(frontiers, list):
            raise ReasonerRequestError(422, "oracle: room_beyond needs a list of frontiers")
        counts = [self.point_rooms(list(f.get("points_m") or [])) for f in frontiers]
        self.calls += 1
        return {
            "rooms": list(self.labels),
            "distributions": [room_distribution(c, self.labels) for c in counts],
            "evidence": [bool(c) for c in counts],
            **BEYOND_INFO,
        }
