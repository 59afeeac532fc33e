"""The reasoner: room distributions P(r | O), target rooms M(target) and frontier affinities,
over any `RoomClassifier` (domain.classifier), with the formulas of `domain.equations`; and
room adjacency over its `domain.adjacency.RoomAdjacency`.

Every P(label | subject) of the service comes from `Reasoner.posteriors`: subjects without
objects get the no-evidence posterior, the others eq. 4 of the classifier's scores, cached
per (classifier, view, query, labels, subject). Room queries on partial views (a request's
`view` "partial") are scored by the `partial_view` classifier when the reasoner has one
(the embedding backend's partial-view fit), else by the same classifier as whole rooms.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass
from typing import Any, Literal, Protocol, TypeVar

from room_reasoner.config import DEFAULT_GOALS, DEFAULT_ROOMS
from room_reasoner.domain import equations
from room_reasoner.domain.adjacency import RoomAdjacency
from room_reasoner.domain.classifier import Query, RoomClassifier, Subject
from room_reasoner.domain.knowledge_base import KnowledgeBase
from room_reasoner.domain.labels import CanonicalObjects, canonical_objects, normalize_label
from room_reasoner.domain.schemas import (
    AffinityRequest,
    AffinityResponse,
    Frontier,
    RoomAdjacencyRequest,
    RoomAdjacencyResponse,
    RoomDistributionRequest,
    RoomDistributionResponse,
    View,
)
from room_reasoner.errors import NotReady

log = logging.getLogger(__name__)

V = TypeVar("V")
# Called with (cache name, hit) on every cache lookup (the service counts them in /metrics).
LookupCounter = Callable[[str, bool], None]
# Where M(target) came from (AffinityResponse.target_rooms_source).
TargetRoomsSource = Literal["knowledge_base", "language_model"]


class Memo(Protocol[V]):
    """A key-value cache (runtime.cache.LRUCache is one)."""

    def get(self, key: Hashable) -> V | None: ...

    def put(self, key: Hashable, value: V) -> None: ...

    def clear(self) -> None: ...


def ignore_lookup(cache: str, hit: bool) -> None:
    """A LookupCounter that counts nothing."""


@dataclass(frozen=True)
class _Affinities:
    """What one method of /affinity computed for the frontiers of a request."""

    labels: tuple[str, ...]
    distributions: list[list[float]]
    affinities: list[float]
    target_rooms: tuple[str, ...]
    source: TargetRoomsSource | None


def candidate_labels(override: list[str] | None, default: tuple[str, ...]) -> tuple[str, ...]:
    """The request's override list (normalised) or the default candidates."""
    return tuple(normalize_label(x) for x in override) if override else default


class Reasoner:
    """/room-distribution and /affinity over a RoomClassifier. `posteriors` caches
    P(label | subject) per (classifier, query, labels, subject), `lm_target_rooms` the
    M(target) derived with the classifier; `count_lookup` sees every cache lookup."""

    def __init__(
        self,
        classifier: RoomClassifier,
        *,
        kb: KnowledgeBase,
        posteriors: Memo[tuple[float, ...]],
        lm_target_rooms: Memo[tuple[str, ...]],
        count_lookup: LookupCounter = ignore_lookup,
        adjacency: RoomAdjacency | None = None,
        partial_view: RoomClassifier | None = None,
    ) -> None:
        self.classifier = classifier
        self.partial_view = partial_view
        self.adjacency = adjacency
        self.kb = kb
        self._posteriors = posteriors
        self._lm_target_rooms = lm_target_rooms
        self._count = count_lookup

    def forget_answers(self) -> None:
        """Empty the posterior and LM target-room caches (a benchmark's cold start); the
        classifier's own caches (vectors, score tables) stay."""
        self._posteriors.clear()
        self._lm_target_rooms.clear()

    # -- P(label | subject): the one path --------------------------------------------------
    def _key(self, *parts: object) -> tuple[object, ...]:
        served = self.classifier.served_by
        return (served.backend, served.model, served.scoring, *parts)

    def served_view(self, query: Query, view: View) -> View:
        """The fit that scores `view` lists of `query`: partial only for the room query of a
        reasoner with a partial-view classifier."""
        return "partial" if view == "partial" and query == "room" and self.partial_view else "whole"

    def posteriors(
        self,
        query: Query,
        subjects: Sequence[Subject],
        labels: tuple[str, ...],
        view: View = "whole",
    ) -> list[list[float]]:
        """P(label | subject) over `labels` for each subject: eq. 4 of the classifier's
        scores (the partial-view classifier's for `served_view` partial), the no-evidence
        posterior for a subject without objects."""
        view = self.served_view(query, view)
        classifier = self.partial_view if view == "partial" else self.classifier
        assert classifier is not None
        out: list[tuple[float, ...] | None] = [None] * len(subjects)
        missing: dict[Subject, list[int]] = {}
        for i, subject in enumerate(subjects):
            if not subject:
                out[i] = tuple(equations.no_evidence_posterior(len(labels)))
                continue
            cached = self._posteriors.get(self._key(view, query, labels, subject))
            self._count("distribution", cached is not None)
            if cached is not None:
                out[i] = cached
            else:
                missing.setdefault(subject, []).append(i)
        if missing:
            scores = classifier.label_scores(query, list(missing), labels)
            for subject, row in zip(missing, scores, strict=True):
                posterior = tuple(equations.label_posterior(row))
                self._posteriors.put(self._key(view, query, labels, subject), posterior)
                for i in missing[subject]:
                    out[i] = posterior
        return [list(p) for p in out if p is not None]

    # -- eq. 6 -----------------------------------------------------------------------------
    def target_rooms(
        self, target: str, rooms: tuple[str, ...]
    ) -> tuple[tuple[str, ...], TargetRoomsSource]:
        """M(target) within `rooms`: from the knowledge base, else derived with the LM."""
        kb_rooms = self.kb.rooms_for(target)
        if kb_rooms:
            kept = equations.target_rooms_from_kb(kb_rooms, rooms)
            if kept:
                return kept, "knowledge_base"
        key = self._key("target_rooms", target, rooms)
        cached = self._lm_target_rooms.get(key)
        self._count("target_rooms", cached is not None)
        if cached is None:
            (posterior,) = self.posteriors("target", [(target,)], rooms)
            cached = equations.target_rooms_from_lm(posterior, rooms)
            self._lm_target_rooms.put(key, cached)
            log.info("M(%s) derived by the LM: %s", target, list(cached))
        return cached, "language_model"

    # -- the two operations ----------------------------------------------------------------
    @staticmethod
    def _canonical(frontiers: list[Frontier]) -> list[CanonicalObjects]:
        return [canonical_objects(f.objects) for f in frontiers]

    def _described(self, canon: list[CanonicalObjects]) -> dict[str, Any]:
        """The response fields every operation shares: what was observed (evidence, objects
        used, objects dropped by the prompt cap) and what scored it."""
        served = self.classifier.served_by
        return {
            "evidence": [c.evidence for c in canon],
            "objects": [list(c.kept) for c in canon],
            "dropped": [list(c.dropped) for c in canon],
            "model": served.model,
            "backend": served.backend,
            "scoring": served.scoring,
        }

    def room_distribution(self, req: RoomDistributionRequest) -> RoomDistributionResponse:
        rooms = candidate_labels(req.rooms, DEFAULT_ROOMS)
        canon = self._canonical(req.frontiers)
        return RoomDistributionResponse(
            rooms=list(rooms),
            distributions=self.posteriors("room", [c.kept for c in canon], rooms, req.view),
            view=self.served_view("room", req.view),
            **self._described(canon),
        )

    def _room_affinities(
        self, target: str, subjects: list[Subject], override: list[str] | None, view: View
    ) -> _Affinities:
        """HRO: eq. 7 over P(r | O) with M(target) (eq. 6)."""
        rooms = candidate_labels(override, DEFAULT_ROOMS)
        target_rooms, source = self.target_rooms(target, rooms)
        dists = self.posteriors("room", subjects, rooms, view)
        affinities = [equations.room_affinity(d, rooms, target_rooms) for d in dists]
        return _Affinities(rooms, dists, affinities, target_rooms, source)

    def _object_affinities(
        self, target: str, subjects: list[Subject], override: list[str] | None
    ) -> _Affinities:
        """The object baseline: P(goal | O) of the target's goal category."""
        goals = candidate_labels(override, DEFAULT_GOALS)
        goal = target if target in goals else self.kb.resolve(target)
        if goal is None or goal not in goals:
            goal = target
            goals = (*goals, target)  # an unlisted target joins the candidate goals
        dists = self.posteriors("object", subjects, goals)
        affinities = [equations.object_affinity(d, goals, goal) for d in dists]
        return _Affinities(goals, dists, affinities, (), None)

    def affinity(self, req: AffinityRequest) -> AffinityResponse:
        target = normalize_label(req.target)
        canon = self._canonical(req.frontiers)
        subjects = [c.kept for c in canon]
        if req.method == "room":
            found = self._room_affinities(target, subjects, req.rooms, req.view)
        else:
            found = self._object_affinities(target, subjects, req.goals)
        return AffinityResponse(
            target=target,
            method=req.method,
            target_rooms=list(found.target_rooms),
            target_rooms_source=found.source,
            labels=list(found.labels),
            affinities=found.affinities,
            normalized=equations.normalized_affinities(found.affinities),
            distributions=found.distributions,
            view=self.served_view(req.method, req.view),
            **self._described(canon),
        )

    def room_adjacency(self, req: RoomAdjacencyRequest) -> RoomAdjacencyResponse:
        """P(room through a door | from room, seen rooms) (domain.adjacency)."""
        if self.adjacency is None:
            raise NotReady("this reasoner was built without a room-adjacency scorer")
        return self.adjacency.answer(req)

    def close(self) -> None:
        self.classifier.close()
        if self.partial_view is not None:
            self.partial_view.close()
        if self.adjacency is not None:
            self.adjacency.close()
