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
distribution without evidence. `region_rooms(body)` answers the same for each entry of
`regions` (a region's sample points, for the stage oracles of `nav_agent.stage_oracles`); both
answers also carry `room_ids`, the index of the polygon holding most of an entry's points (ties:
the first; None when no point lies in a room); `cell_rooms` the polygon index of each point
(oracle-map-rooms' segmentation). The harness builds it and calls
`begin_episode` before each episode; the agent core never sees the simulator.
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

    def _world(self, points_m: Any) -> np.ndarray:
        """World (x, z) points of start-frame (forward, left) points, checked; (0, 2) for none."""
        if self._episode is None:
            raise ReasonerRequestError(409, "oracle: begin_episode was not called")
        if len(points_m) == 0:
            return np.zeros((0, 2))
        pts_m = np.asarray(points_m, dtype=np.float64)
        if pts_m.ndim != 2 or pts_m.shape[1] != 2:
            raise ReasonerRequestError(
                422, f"oracle: points_m must be [[fwd, left], ...], got {points_m!r:.80}"
            )
        xs, zs = start_frame_to_world(self._episode, pts_m[:, 0], pts_m[:, 1])
        return np.stack([xs, zs], axis=1)

    def point_polygons(self, points_m: list[Any]) -> np.ndarray:
        """Points per room polygon of the scene among start-frame (forward, left) points."""
        pts = self._world(points_m)
        return self._polygon_counts(pts, np.ones(len(pts), dtype=bool))

    def cell_rooms(self, body: dict[str, Any]) -> dict[str, Any]:
        """The polygon index of each of `points_m` (an (N, 2) array; -1: in no room), for
        oracle-map-rooms' true segmentation (in process only)."""
        pts = self._world(body.get("points_m", []))
        self.calls += 1
        return {"room_ids": self._point_polygons(pts)}

    def _answer(self, entries: Any, what: str) -> dict[str, Any]:
        """Distributions, evidence and majority polygons of entries with `points_m`."""
        if not isinstance(entries, list):
            raise ReasonerRequestError(422, f"oracle: {what} needs a list")
        per_polygon = [self.point_polygons(list(e.get("points_m") or [])) for e in entries]
        counts = [self._by_type(c) for c in per_polygon]
        self.calls += 1
        return {
            "rooms": list(self.labels),
            "distributions": [room_distribution(c, self.labels) for c in counts],
            "evidence": [bool(c) for c in counts],
            "room_ids": [int(np.argmax(c)) if c.sum() > 0 else None for c in per_polygon],
            **BEYOND_INFO,
        }

    def room_beyond(self, body: dict[str, Any]) -> dict[str, Any]:
        """The room past each of `frontiers` (their `points_m`)."""
        return self._answer(body.get("frontiers"), "room_beyond's frontiers")

    def region_rooms(self, body: dict[str, Any]) -> dict[str, Any]:
        """The room under each of `regions` (their sample `points_m`), for the stage oracles."""
        return self._answer(body.get("regions"), "region_rooms' regions")
