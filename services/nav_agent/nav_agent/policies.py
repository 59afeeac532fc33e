"""Frontier-selection policies (one option, `PolicyConfig.name`).

Every policy first ranks the reachable frontiers by the mixed-criteria score and keeps the
best `num_candidates` (n = 8 by default, the paper's 4 with --set frontiers.num_candidates=4),
except `random`, which draws uniformly among all reachable frontiers (seeded).

- `nearest`: the best mixed-criteria frontier; no language model.
- `hro`: one POST /affinity (method "room") for the candidates, their windows sent as partial
  views (`PolicyConfig.window_view`); final score (eq. 8)
  a * term + (1 - a) * S_MC, with the affinity term of `PolicyConfig.decision_rule`
  (`nav_agent.scoring.affinity_term`: `paper` = affinity / max affinity, `prior`, `ratio`).
- `object`: the same with method "object" (L3MVN-style flat object-to-object scoring).
- `rt`: method "room" but without the affinity score: a frontier scores 1 when the argmax
  room of its distribution is one of the response's `target_rooms` (M(target)), else 0; the
  final score mixes it with S_MC like `hro` (rule `paper`: the match is not a probability).
- `oracle-room`: like `hro`, but the client is an oracle that knows the true room type of each
  candidate's object window (the harness builds it from the scene's room polygons,
  `nav_agent.eval.oracle`); the body carries each window's centre and size in start-frame
  metres, and the oracle is asked even when no candidate has objects.
- `oracle-objects`: a diagnostic between `hro` and `oracle-room`: the oracle answers from the
  true rooms of the window's objects only (the rooms the instances of the listed categories
  inside the window stand in), so it knows what the objects tell, perfectly, and nothing of
  the unseen space; asked, like `hro`, only when a candidate has objects.

- `hro-rooms`: the affinity of a frontier is the expected M(target) of the room beyond it
  (`nav_agent.beyond_policy`: the room graph of the map, the regions classified through
  /room-distribution, the same-room / new-room call and /room-adjacency for a doorway),
  mixed with S_MC by eq. 8 under the configured rule; when the candidates' values spread
  (max - min) less than `PolicyConfig.beyond_spread_threshold`, the nearest ordering is kept.
- `oracle-beyond`: the same with the true room type of the area 1-2 m past each frontier
  (the harness's oracle, `nav_agent.eval.oracle_beyond`).
- `oracle-region-rooms`, `oracle-openings`, `oracle-map-rooms`: `hro-rooms` with the true
  room of each region, then also the true same-room / new-room call, then also the true
  segmentation (`nav_agent.stage_oracles`); `oracle-segmentation`: `hro-rooms` on the true
  segmentation only. The door prior and M(target) still come from the service.

`object` uses rule `paper` whatever the configuration (the L3MVN-style baseline as published);
`hro`, `oracle-room` and `oracle-objects` use the configured rule.

When every candidate has an empty object list, the reasoner is not called: all frontiers
would get the same distribution and the same affinity, so the ranking is the mixed-criteria
ranking either way. When the reasoner fails (unreachable, error, malformed answer) the
decision falls back to mixed criteria and is marked degraded.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nav_agent.beyond_policy import ROOM_POLICIES, BeyondScorer, RoomContext
from nav_agent.config import FrontierConfig, PolicyConfig
from nav_agent.contracts import ReasonerClient
from nav_agent.frontiers import Frontier
from nav_agent.reasoner_client import (
    ReasonerError,
    ReasonerRequestError,
    check_affinity_response,
    distribution_labels,
)
from nav_agent.scoring import affinity_term, expected_affinity, mix_scores, mixed_criteria
from nav_agent.stage_oracles import STAGE_ORACLES

log = logging.getLogger(__name__)

ORACLE_POLICY = "oracle-room"
# answered from the scene, never an LM
ORACLE_POLICIES = (ORACLE_POLICY, "oracle-objects", "oracle-beyond")
# the policies that ask the room reasoner service
SERVICE_POLICIES = ("hro", "object", "rt", "hro-rooms", *STAGE_ORACLES)
LM_POLICIES = (*SERVICE_POLICIES, *ORACLE_POLICIES)  # the policies with a reasoner client
RULE_POLICIES = ("hro", "hro-rooms", *STAGE_ORACLES, *ORACLE_POLICIES)  # use decision_rule
TRUTH_POLICIES = (*ORACLE_POLICIES, *STAGE_ORACLES)  # need the scene's room polygons


@dataclass
class Decision:
    """The outcome of one frontier decision (kept on the agent as `last_decision`)."""

    policy: str
    candidates: list[Frontier]
    chosen: int | None  # index into candidates
    reasoner_called: bool = False
    degraded: bool = False
    error: str | None = None
    target_rooms: list[str] = field(default_factory=list)
    kept_nearest: bool = False  # room policies: values spread too little, nearest ordering kept

    @property
    def frontier(self) -> Frontier | None:
        return None if self.chosen is None else self.candidates[self.chosen]


def rt_scores(response: dict[str, Any]) -> list[float]:
    """1.0 where the most probable room of a frontier is in M(target), else 0.0."""
    rooms = list(distribution_labels(response))
    targets = set(response["target_rooms"])
    out = []
    for dist in response["distributions"]:
        best = rooms[int(np.argmax(np.asarray(dist, dtype=np.float64)))] if rooms else None
        out.append(1.0 if best in targets else 0.0)
    return out


class FrontierSelector:
    def __init__(
        self,
        policy: PolicyConfig,
        frontier_config: FrontierConfig,
        client: ReasonerClient | None,
    ) -> None:
        self.policy = policy
        self.frontier_config = frontier_config
        self.client = client
        self.rng = np.random.default_rng(policy.seed)
        self.calls = 0
        self.failures = 0
        self.kept_nearest = 0  # room-policy decisions whose values spread too little to act
        self.seen_affinities: list[float] = []  # S_aff of the episode's frontiers with objects
        self.beyond = BeyondScorer(policy, client) if policy.name in ROOM_POLICIES else None
        # a service that refused `"view": "partial"` (4xx: older than the field) is asked
        # about whole windows from then on
        self.window_view_refused = False

    def reset(self, seed: int | None = None) -> None:
        self.rng = np.random.default_rng(self.policy.seed if seed is None else seed)
        self.calls = 0
        self.failures = 0
        self.kept_nearest = 0
        self.seen_affinities = []
        if self.beyond is not None:
            self.beyond.reset()

    def choose(
        self, frontiers: list[Frontier], target: str, rooms: RoomContext | None = None
    ) -> Decision:
        """The decision; `rooms` (the room graph) is needed by hro-rooms only."""
        name = self.policy.name
        reachable = [f for f in frontiers if np.isfinite(f.distance_m)]
        if not reachable:
            return Decision(policy=name, candidates=[], chosen=None)
        mc = mixed_criteria(
            [f.area for f in reachable], [f.distance_m for f in reachable], self.frontier_config
        )
        for f, s in zip(reachable, mc, strict=True):
            f.mc_score = float(s)
            f.score = float(s)
            f.affinity = None
        if name == "random":
            i = int(self.rng.integers(len(reachable)))
            return Decision(policy=name, candidates=reachable, chosen=i)
        order = sorted(range(len(reachable)), key=lambda i: (-reachable[i].mc_score, i))
        cands = [reachable[i] for i in order[: self.frontier_config.num_candidates]]
        decision = Decision(policy=name, candidates=cands, chosen=0)
        if name == "nearest":
            return decision
        if name in ROOM_POLICIES:
            return self._choose_beyond(decision, target, rooms or RoomContext(None, (0, 0)))
        if name not in LM_POLICIES:
            raise ValueError(f"unknown policy {name!r}")
        oracle = name == "oracle-room"
        if not oracle and not any(f.objects for f in cands):
            return decision
        if self.client is None:
            decision.degraded = True
            decision.error = "no reasoner client configured"
            return decision
        body = self._body(cands, target)
        decision.reasoner_called = True
        self.calls += 1
        try:
            response = self._ask_affinity(body)
            check_affinity_response(body, response)
            aff = (
                rt_scores(response) if name == "rt" else [float(a) for a in response["affinities"]]
            )
        except ReasonerError as exc:
            self.failures += 1
            decision.degraded = True
            decision.error = str(exc)
            return decision
        term = self._affinity_term(response, aff, cands)
        scores = mix_scores(term, [f.mc_score for f in cands], self.policy.affinity_weight)
        for f, a, s in zip(cands, aff, scores, strict=True):
            f.affinity = float(a)
            f.score = float(s)
        decision.target_rooms = list(response.get("target_rooms") or [])
        decision.chosen = int(np.argmax(scores))  # ties: the better mixed-criteria frontier
        return decision

    def _choose_beyond(self, decision: Decision, target: str, rooms: RoomContext) -> Decision:
        """hro-rooms / oracle-beyond: eq. 8 over the values of the room beyond each candidate,
        or the nearest ordering when the values barely differ."""
        cands = decision.candidates
        if self.client is None or self.beyond is None:
            decision.degraded = True
            decision.error = "no reasoner client configured"
            return decision
        decision.reasoner_called = True
        self.calls += 1
        try:
            scored = self.beyond.score(cands, target, rooms)
        except ReasonerError as exc:
            self.failures += 1
            decision.degraded = True
            decision.error = str(exc)
            return decision
        if scored is None:  # no room graph yet: nothing to tell the frontiers apart
            return decision
        decision.target_rooms = scored.target_rooms
        for f, v in zip(cands, scored.values, strict=True):
            f.affinity = float(v)
        self.seen_affinities.extend(
            v for v, e in zip(scored.values, scored.evidence, strict=True) if e
        )
        if max(scored.values) - min(scored.values) < self.policy.beyond_spread_threshold:
            decision.kept_nearest = True  # the values would only amplify noise
            self.kept_nearest += 1
            return decision
        prior = expected_affinity(self.seen_affinities)
        rule = self.policy.decision_rule if prior > 0 else "paper"
        term = affinity_term(rule, scored.values, scored.evidence, prior)
        scores = mix_scores(term, [f.mc_score for f in cands], self.policy.affinity_weight)
        for f, s in zip(cands, scores, strict=True):
            f.score = float(s)
        decision.chosen = int(np.argmax(scores))
        return decision

    def _ask_affinity(self, body: dict[str, Any]) -> dict[str, Any]:
        """POST /affinity. A partial-view request refused with a 4xx is sent again without
        `view`; when that one is answered the service is taken to predate the field, and the
        later windows go without it (logged once)."""
        assert self.client is not None
        try:
            return self.client.affinity(body)
        except ReasonerRequestError as exc:
            if body.get("view") != "partial" or not 400 <= exc.status < 500:
                raise
            whole = {k: v for k, v in body.items() if k != "view"}
            self.calls += 1
            response = self.client.affinity(whole)
            body.pop("view")  # the body that was answered, for check_affinity_response
            self.window_view_refused = True
            log.warning('the reasoner refused "view": "partial" (%s); windows go whole', exc)
            return response

    def _body(self, cands: list[Frontier], target: str) -> dict[str, Any]:
        """The POST /affinity body; for the oracle each frontier's window in start-frame
        metres (centre [forward, left], size [along forward, along left])."""
        name = self.policy.name
        frontiers: list[dict[str, Any]] = [{"objects": list(f.objects)} for f in cands]
        if name in ORACLE_POLICIES:
            size = [self.frontier_config.window_w_m, self.frontier_config.window_h_m]
            for entry, f in zip(frontiers, cands, strict=True):
                if f.position_m is None:
                    raise ValueError(f"{name} needs each frontier's position_m")
                entry["window"] = {"centre_m": list(f.position_m), "size_m": size}
        body = {
            "target": target,
            "frontiers": frontiers,
            "method": "object" if name == "object" else "room",
        }
        partial = self.policy.window_view == "partial" and not self.window_view_refused
        if partial and name == "hro":
            body["view"] = "partial"  # a window is the part of a room seen near a frontier
        return body

    def _affinity_term(
        self, response: dict[str, Any], aff: list[float], cands: list[Frontier]
    ) -> list[float]:
        """Eq. 8's affinity term under the decision rule (rule `paper` for object and rt)."""
        rule = self.policy.decision_rule if self.policy.name in RULE_POLICIES else "paper"
        evidence = response.get("evidence")
        if not isinstance(evidence, list) or len(evidence) != len(cands):
            evidence = [bool(f.objects) for f in cands]
        has = [bool(e) for e in evidence]
        self.seen_affinities.extend(a for a, e in zip(aff, has, strict=True) if e)
        prior = expected_affinity(self.seen_affinities)
        if rule != "paper" and prior <= 0:  # nothing seen has any affinity: no evidence at all
            rule = "paper"
        return [float(t) for t in affinity_term(rule, aff, has, prior)]
