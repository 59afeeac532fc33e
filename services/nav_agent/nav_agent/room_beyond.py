"""P(room beyond): which room type lies past each candidate frontier, from the room graph.

Inputs per decision: the room graph of the agent's map (mapping/room_graph.py), the region
beliefs P(room | region's objects) (`RegionRoomClassifier`, region_rooms.py) and each
frontier's same-room / new-room call (mapping/frontier_rooms.py). Per frontier:

- same room (the frontier continues the region it borders): P(r beyond) = P(r | region);
- new room (a doorway or narrow passage): `room_beyond`, the one-door look-ahead

      P(r beyond) = sum_r' P(r' | region) * P_adj(r | r', rooms already seen)

  with P_adj from the reasoner's POST /room-adjacency (`RoomAdjacencyClient`), asked once for
  every candidate room as `from_rooms` and the seen room types (the most probable type of
  each region with objects) as `seen_rooms`, cached per seen set;
- a frontier that borders no region: the new-room look-ahead from the region the agent
  stands in; when the agent stands in no region either, uniform over the rooms;
- with `calibrated` (PolicyConfig.beyond_call "calibrated") the call is not taken as true: a
  frontier with a region gets (1 - q) * P(r | region) + q * look-ahead, q =
  `frontier_rooms.new_room_probability` of its call (source "mixed").

A frontier's belief has evidence when its source region has objects (else the region's
belief is uniform and so is its look-ahead's input); the decision rules of
`nav_agent.scoring` treat a frontier without evidence as they treat one without objects.

The value of a room type for the target (`target_values`): 1 for a room of M(target), 0
otherwise, times `explored_discount` (PolicyConfig.beyond_explored_discount, 0.5) for a type
already found and fully explored without the target: the most probable type of a region with
objects whose frontier share (its boundary cells still touching unexplored space) is at most
`explored_share` (PolicyConfig.beyond_explored_share, 0.05). Houses have second bedrooms and
bathrooms, so the type keeps half its value rather than none; both numbers are set by hand,
not tuned. The frontier's affinity is then the expected value of the room beyond
(`expected_value`). Pure computation over the agent's map and the reasoner's answers: no
simulator.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from nav_agent.contracts import RoomAdjacencyClient
from nav_agent.mapping.frontier_rooms import FrontierRoom, new_room_probability
from nav_agent.mapping.room_graph import RoomGraph
from nav_agent.reasoner_client import ReasonerResponseError, check_adjacency_response
from nav_agent.region_rooms import RegionRoomClassifier, RoomBelief

BEYOND_M = (1.0, 1.25, 1.5, 1.75, 2.0)  # the area beyond a frontier: points this far past it
LOOK_M = 1.0  # unexplored cells this close to the frontier point give the outward direction


@dataclass(frozen=True)
class BeyondBelief:
    """P(room beyond a frontier) over `rooms`; `source` says how it was formed."""

    rooms: tuple[str, ...]
    probs: tuple[float, ...]
    evidence: bool
    source: str  # "same-room", "new-room", "mixed", "agent-region", "uniform" or "oracle"


def room_beyond(region_probs: Sequence[float], adjacency: np.ndarray) -> np.ndarray:
    """The new-room look-ahead: P(r beyond) = sum_r' P(r' | region) * P_adj(r | r', seen).
    `adjacency[i, j]` = P_adj(rooms[j] | rooms[i]); the result is renormalised to sum 1."""
    p = np.asarray(region_probs, dtype=np.float64)
    adj = np.asarray(adjacency, dtype=np.float64)
    if adj.shape != (p.size, p.size):
        raise ValueError(f"adjacency {adj.shape} does not match {p.size} rooms")
    out: np.ndarray = p @ adj
    total = out.sum()
    return out / total if total > 0 else np.full(p.size, 1.0 / p.size)


def mixed_beyond(region_probs: Sequence[float], adjacency: np.ndarray, p_new: float) -> Any:
    """The calibrated call: P(r beyond) = (1 - q) P(r | region) + q * room_beyond, q = p_new."""
    if not 0.0 <= p_new <= 1.0:
        raise ValueError(f"p_new must be in [0, 1], got {p_new}")
    own = np.asarray(region_probs, dtype=np.float64)
    return (1.0 - p_new) * own + p_new * room_beyond(region_probs, adjacency)


def explored_room_types(
    graph: RoomGraph, beliefs: Mapping[int, RoomBelief | None], max_share: float
) -> set[str]:
    """Most probable types of the regions with objects whose frontier share <= max_share."""
    out = set()
    for region in graph.regions:
        belief = beliefs.get(region.id)
        if belief is not None and belief.evidence and region.frontier_share <= max_share:
            out.add(belief.rooms[int(np.argmax(belief.probs))])
    return out


def target_values(
    rooms: Sequence[str], target_rooms: Sequence[str], explored: set[str], discount: float
) -> np.ndarray:
    """Value per room type: [r in M(target)], times `discount` for an explored type."""
    targets = set(target_rooms)
    return np.array(
        [(1.0 if r in targets else 0.0) * (discount if r in explored else 1.0) for r in rooms]
    )


def expected_value(probs: Sequence[float], values: np.ndarray) -> float:
    """The frontier's affinity: sum_r P(r beyond) * value(r)."""
    return float(np.dot(np.asarray(probs, dtype=np.float64), values))


def adjacency_matrix(response: dict[str, Any], rooms: Sequence[str]) -> np.ndarray:
    """P_adj[i, j] = P(rooms[j] beyond | rooms[i]) from a /room-adjacency answer (asked with
    `from_rooms` = `rooms`), checked and reordered to `rooms`."""
    labels, dists = response.get("rooms"), response.get("distributions")
    if not isinstance(labels, list) or not isinstance(dists, list) or len(dists) != len(rooms):
        raise ReasonerResponseError(
            f"room-adjacency: expected rooms and {len(rooms)} distributions, got {response!r:.200}"
        )
    if sorted(map(str, labels)) != sorted(rooms):
        raise ReasonerResponseError(f"room-adjacency answered rooms {labels}, asked {rooms}")
    order = [labels.index(r) for r in rooms]
    out = np.zeros((len(rooms), len(rooms)))
    for i, d in enumerate(dists):
        if not isinstance(d, list) or len(d) != len(labels):
            raise ReasonerResponseError("room-adjacency: one value per room in each distribution")
        if not all(isinstance(p, int | float) and p >= 0 for p in d):
            raise ReasonerResponseError(f"room-adjacency: probabilities must be >= 0, got {d!r}")
        out[i] = np.asarray(d, dtype=np.float64)[order]
    return out


def outward_direction(explored: np.ndarray, point: tuple[int, int], look_cells: int) -> Any:
    """Unit (row, col) vector from a frontier point to the mean of the unexplored cells within
    `look_cells` (outside the array counts as unexplored); None when there are none."""
    k = look_cells
    r, c = point
    h, w = explored.shape
    unknown = np.ones((2 * k + 1, 2 * k + 1), dtype=bool)
    r0, r1, c0, c1 = max(r - k, 0), min(r + k + 1, h), max(c - k, 0), min(c + k + 1, w)
    if r0 < r1 and c0 < c1:
        sub = ~explored[r0:r1, c0:c1].astype(bool)
        unknown[r0 - r + k : r1 - r + k, c0 - c + k : c1 - c + k] = sub
    rows, cols = np.nonzero(unknown)
    if rows.size == 0:
        return None
    d = np.array([rows.mean() - k, cols.mean() - k])
    norm = float(np.linalg.norm(d))
    return None if norm < 1e-6 else d / norm


def beyond_cells(explored: np.ndarray, point: tuple[int, int], cell_size_m: float) -> Any:
    """(N, 2) float cells BEYOND_M past the frontier point along `outward_direction` (None
    when the direction is undefined); in the coordinates of `explored`."""
    d = outward_direction(explored, point, round(LOOK_M / cell_size_m))
    if d is None:
        return None
    steps = np.asarray(BEYOND_M) / cell_size_m
    return np.stack([point[0] + d[0] * steps, point[1] + d[1] * steps], axis=1)


class RoomBeyondEstimator:
    """P(room beyond) per frontier from the room graph (module docstring); failures of the
    reasoner raise `ReasonerError` (the policy falls back, degraded)."""

    def __init__(self, classifier: RegionRoomClassifier, adjacency: RoomAdjacencyClient | None):
        self.classifier = classifier
        self.adjacency = adjacency
        self._adjacency: dict[tuple[tuple[str, ...], tuple[str, ...]], np.ndarray] = {}
        self.beliefs: dict[int, RoomBelief | None] = {}

    def reset(self) -> None:
        self.classifier.reset()
        self.beliefs = {}

    def estimate(
        self,
        graph: RoomGraph,
        calls: Sequence[FrontierRoom],
        agent_cell: tuple[int, int],
        region_beliefs: Mapping[int, RoomBelief | None] | None = None,
        calibrated: bool = False,
    ) -> list[BeyondBelief]:
        """One belief per call; `region_beliefs` replace the classifier's (a stage oracle);
        `calibrated` mixes the same-room and new-room beliefs (module docstring)."""
        failures = self.classifier.failures
        if region_beliefs is None:
            region_beliefs = self.classifier.classify(graph)
        self.beliefs = beliefs = dict(region_beliefs)
        known = [b for b in beliefs.values() if b is not None]
        if not known:
            why = "the region classifier failed" if self.classifier.failures > failures else ""
            raise ReasonerResponseError(why or "no region belief: the room graph has no region")
        rooms = known[0].rooms
        seen = tuple(sorted({b.rooms[int(np.argmax(b.probs))] for b in known if b.evidence}))
        adjacency = _Lazy(lambda: self._matrix(rooms, seen))
        here = graph.region_at(agent_cell)
        return [self._one(call, beliefs, here, rooms, adjacency, calibrated) for call in calls]

    def _one(
        self,
        call: FrontierRoom,
        beliefs: Mapping[int, RoomBelief | None],
        here: int,
        rooms: tuple[str, ...],
        adjacency: _Lazy,
        calibrated: bool,
    ) -> BeyondBelief:
        region, source = (call.region, call.opening) if call.region else (here, "agent-region")
        belief = beliefs.get(region) if region else None
        if belief is None:
            return BeyondBelief(rooms, tuple(1.0 / len(rooms) for _ in rooms), False, "uniform")
        if calibrated and call.region:
            probs = mixed_beyond(belief.probs, adjacency.get(), new_room_probability(call))
            return BeyondBelief(rooms, tuple(float(p) for p in probs), belief.evidence, "mixed")
        if source == "same-room":
            return BeyondBelief(rooms, belief.probs, belief.evidence, source)
        probs = room_beyond(belief.probs, adjacency.get())
        return BeyondBelief(rooms, tuple(float(p) for p in probs), belief.evidence, source)

    def _matrix(self, rooms: tuple[str, ...], seen: tuple[str, ...]) -> np.ndarray:
        key = (rooms, seen)
        if key not in self._adjacency:
            if self.adjacency is None:
                raise ReasonerResponseError("the reasoner client has no room_adjacency")
            body = {"from_rooms": list(rooms), "rooms": list(rooms), "seen_rooms": list(seen)}
            response = self.adjacency.room_adjacency(body)
            check_adjacency_response(body, response)
            self._adjacency[key] = adjacency_matrix(response, rooms)
        return self._adjacency[key]


class _Lazy:
    """A value computed on first use (the adjacency is asked only for a new-room frontier)."""

    def __init__(self, make: Callable[[], np.ndarray]) -> None:
        self._make = make
        self._value: np.ndarray | None = None

    def get(self) -> np.ndarray:
        if self._value is None:
            self._value = self._make()
        return self._value
