"""Frontier-selection policies (one option, `PolicyConfig.name`).

Every policy first ranks the reachable frontiers by the mixed-criteria score and keeps the
best `num_candidates` (n = 4), except `random`, which draws uniformly among all reachable
frontiers (seeded).

- `nearest`: the best mixed-criteria frontier; no language model.
- `hro`: one POST /affinity (method "room") for the candidates; final score (eq. 8,
  `nav_agent.scoring.final_scores`) a * affinity / max affinity + (1 - a) * S_MC.
- `object`: the same with method "object" (L3MVN-style flat object-to-object scoring).
- `rt`: method "room" but without the affinity score: a frontier scores 1 when the argmax
  room of its distribution is one of the response's `target_rooms` (M(target)), else 0; the
  final score mixes it with S_MC like `hro`.

When every candidate has an empty object list, the reasoner is not called: all frontiers
would get the same distribution and the same affinity, so the ranking is the mixed-criteria
ranking either way. When the reasoner fails (unreachable, error, malformed answer) the
decision falls back to mixed criteria and is marked degraded.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nav_agent.config import FrontierConfig, PolicyConfig
from nav_agent.contracts import ReasonerClient
from nav_agent.frontiers import Frontier
from nav_agent.reasoner_client import (
    ReasonerError,
    check_affinity_response,
    distribution_labels,
)
from nav_agent.scoring import final_scores, mixed_criteria

LM_POLICIES = ("hro", "object", "rt")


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

    def reset(self, seed: int | None = None) -> None:
        self.rng = np.random.default_rng(self.policy.seed if seed is None else seed)
        self.calls = 0
        self.failures = 0

    def choose(self, frontiers: list[Frontier], target: str) -> Decision:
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
        if name not in LM_POLICIES:
            raise ValueError(f"unknown policy {name!r}")
        if not any(f.objects for f in cands):
            return decision
        if self.client is None:
            decision.degraded = True
            decision.error = "no reasoner client configured"
            return decision
        body = {
            "target": target,
            "frontiers": [{"objects": list(f.objects)} for f in cands],
            "method": "object" if name == "object" else "room",
        }
        decision.reasoner_called = True
        self.calls += 1
        try:
            response = self.client.affinity(body)
            check_affinity_response(body, response)
            aff = (
                rt_scores(response) if name == "rt" else [float(a) for a in response["affinities"]]
            )
        except ReasonerError as exc:
            self.failures += 1
            decision.degraded = True
            decision.error = str(exc)
            return decision
        scores = final_scores(aff, [f.mc_score for f in cands], self.policy.affinity_weight)
        for f, a, s in zip(cands, aff, scores, strict=True):
            f.affinity = float(a)
            f.score = float(s)
        decision.target_rooms = list(response.get("target_rooms") or [])
        decision.chosen = int(np.argmax(scores))  # ties: the better mixed-criteria frontier
        return decision
