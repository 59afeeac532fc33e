"""The frontier values of policies `hro-rooms` and `oracle-beyond`: the expected M(target) of
the room beyond each candidate frontier (nav_agent.room_beyond).

- M(target): the `target_rooms` of one POST /affinity for the target with a single frontier
  without objects (the service's knowledge base, or its LM for a target the base lacks),
  asked once per target and kept.
- `hro-rooms`: P(room beyond) from the room graph, the region beliefs (/room-distribution)
  and the adjacency prior (/room-adjacency) by `RoomBeyondEstimator`; a room type already
  found and fully explored keeps `PolicyConfig.beyond_explored_discount` of its value.
- `oracle-beyond`: P(room beyond) answered by the client's `room_beyond` from the true room
  polygons under each frontier's `beyond_m` points (the harness builds that client,
  `nav_agent.eval.oracle_beyond`); no region beliefs, hence no explored-type discount;
  everything else (M(target), the spread fallback, eq. 8) as in `hro-rooms`.
- `oracle-region-rooms`, `oracle-openings`, `oracle-map-rooms`: `hro-rooms` with the true room
  of each region, then also the true same-room / new-room call, then also the true
  segmentation; `oracle-segmentation`: `hro-rooms` on the true segmentation only
  (nav_agent.stage_oracles).

The value of frontier f is sum_r P(r beyond f) * value(r). The selector
(`nav_agent.policies`) mixes the values through eq. 8 with the configured decision rule, or
keeps the nearest ordering when they spread less than `PolicyConfig.beyond_spread_threshold`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, cast

from nav_agent.config import PolicyConfig
from nav_agent.contracts import RoomAdjacencyClient, RoomDistributionClient
from nav_agent.frontiers import Frontier
from nav_agent.mapping.frontier_rooms import FrontierRoom
from nav_agent.mapping.room_graph import RoomGraph
from nav_agent.reasoner_client import ReasonerResponseError, check_affinity_response
from nav_agent.region_rooms import RegionRoomClassifier, check_distribution_response
from nav_agent.room_beyond import (
    BeyondBelief,
    RoomBeyondEstimator,
    expected_value,
    explored_room_types,
    target_values,
)
from nav_agent.stage_oracles import (
    STAGE_ORACLES,
    TRUE_CALL_ORACLES,
    TRUE_REGION_ORACLES,
    Points,
    true_openings,
    true_regions,
)

ROOM_POLICIES = ("hro-rooms", "oracle-beyond", *STAGE_ORACLES)


@dataclass(frozen=True)
class RoomContext:
    """What the agent's map tells the room policies at a decision."""

    graph: RoomGraph | None  # None: nothing segmented yet
    agent_cell: tuple[int, int]
    region_points_m: Mapping[int, Points] | None = None  # the stage oracles' region samples
    error: str | None = None  # the truth could not be asked (a stage oracle): degraded


@dataclass(frozen=True)
class BeyondScores:
    values: list[float]  # expected M(target) of the room beyond, per candidate
    evidence: list[bool]
    target_rooms: list[str]
    beliefs: list[BeyondBelief]


def target_rooms_body(target: str) -> dict[str, Any]:
    """The /affinity body that asks for M(target) only."""
    return {"target": target, "frontiers": [{"objects": []}], "method": "room"}


class BeyondScorer:
    """Values of the candidates for `hro-rooms` / `oracle-beyond` (module docstring); reasoner
    failures raise `ReasonerError`."""

    def __init__(self, policy: PolicyConfig, client: Any) -> None:
        self.policy = policy
        self.client = client
        self.oracle = policy.name == "oracle-beyond"
        self.estimator: RoomBeyondEstimator | None = None
        if not self.oracle and hasattr(client, "room_distribution"):
            adjacency = client if hasattr(client, "room_adjacency") else None
            open_share = (
                policy.beyond_explored_share
                if policy.region_views == "partial-while-open"
                else None
            )
            classifier = RegionRoomClassifier(
                cast(RoomDistributionClient, client), open_share=open_share
            )
            self.estimator = RoomBeyondEstimator(
                classifier, cast(RoomAdjacencyClient | None, adjacency)
            )
        self._targets: dict[str, list[str]] = {}

    def reset(self) -> None:
        if self.estimator is not None:
            self.estimator.reset()

    def target_rooms(self, target: str) -> list[str]:
        if target not in self._targets:
            body = target_rooms_body(target)
            response = self.client.affinity(body)
            check_affinity_response(body, response)
            rooms = response.get("target_rooms")
            if not isinstance(rooms, list) or not rooms:
                raise ReasonerResponseError(f"no target_rooms for {target!r}: {response!r:.200}")
            self._targets[target] = [str(r) for r in rooms]
        return self._targets[target]

    def score(
        self, cands: Sequence[Frontier], target: str, context: RoomContext
    ) -> BeyondScores | None:
        """The candidates' values; None when the map has no room graph yet (hro-rooms)."""
        targets = self.target_rooms(target)
        explored: set[str] = set()
        if self.oracle:
            beliefs = self._oracle_beliefs(cands)
        else:
            if context.error is not None:
                raise ReasonerResponseError(context.error)
            if context.graph is None:
                return None
            if self.estimator is None:
                raise ReasonerResponseError("the reasoner client has no room_distribution")
            calls = [
                FrontierRoom(f.region, "same-room" if f.opening == "same-room" else "new-room", 0.0)
                for f in cands
            ]
            truth = None
            if self.policy.name in TRUE_REGION_ORACLES:
                if context.region_points_m is None:
                    raise ReasonerResponseError(f"{self.policy.name} needs region_points_m")
                truth = true_regions(self.client, context.graph, context.region_points_m)
                if self.policy.name in TRUE_CALL_ORACLES:
                    here = context.graph.region_at(context.agent_cell)
                    calls = true_openings(self.client, cands, calls, truth, here)
            beliefs = self.estimator.estimate(
                context.graph,
                calls,
                context.agent_cell,
                truth.beliefs if truth else None,
                calibrated=self.policy.beyond_call == "calibrated",
            )
            explored = explored_room_types(
                context.graph, self.estimator.beliefs, self.policy.beyond_explored_share
            )
        discount = self.policy.beyond_explored_discount
        values = [
            expected_value(b.probs, target_values(b.rooms, targets, explored, discount))
            for b in beliefs
        ]
        return BeyondScores(values, [b.evidence for b in beliefs], list(targets), beliefs)

    def _oracle_beliefs(self, cands: Sequence[Frontier]) -> list[BeyondBelief]:
        """P(room beyond) from the client's `room_beyond` (the true room polygons)."""
        ask = getattr(self.client, "room_beyond", None)
        if ask is None:
            raise ReasonerResponseError("oracle-beyond needs a client with room_beyond")
        body = {"frontiers": [{"points_m": [list(p) for p in f.beyond_m or []]} for f in cands]}
        response = ask(body)
        rooms, dists = check_distribution_response(len(cands), response)
        evidence = response.get("evidence") or [True] * len(cands)
        if not isinstance(evidence, list) or len(evidence) != len(cands):
            raise ReasonerResponseError(
                f"expected {len(cands)} evidence flags, got {evidence!r:.80}"
            )
        return [
            BeyondBelief(tuple(rooms), tuple(d), bool(e), "oracle")
            for d, e in zip(dists, evidence, strict=True)
        ]
