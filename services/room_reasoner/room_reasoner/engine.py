"""The reasoner: room distributions, target rooms M(target) and frontier affinities.

All LM work goes through one MicroBatcher; a request's frontiers x labels sentences (plus any
missing content-free calibration sentences) are one scoring job, so a cache-cold 4-frontier
request is a single forward pass. Per-frontier distributions are cached by
(backend, model, scoring mode, template, labels, canonical objects).
"""

from __future__ import annotations

import logging
from collections.abc import Callable

from room_reasoner.backends.base import ScoringBackend
from room_reasoner.batcher import MicroBatcher
from room_reasoner.cache import LRUCache
from room_reasoner.config import DEFAULT_GOALS, DEFAULT_ROOMS, Settings
from room_reasoner.knowledge_base import KnowledgeBase, load_default_kb
from room_reasoner.labels import CanonicalObjects, canonical_objects, normalize_label
from room_reasoner.metrics import Metrics
from room_reasoner.prompts import (
    OBJECT_TEMPLATE,
    ROOM_TEMPLATE,
    TARGET_ROOM_TEMPLATE,
    Prompt,
    object_prompt,
    object_prompt_content_free,
    room_prompt,
    room_prompt_content_free,
    target_room_prompt,
    target_room_prompt_content_free,
)
from room_reasoner.schemas import (
    AffinityRequest,
    AffinityResponse,
    RoomDistributionRequest,
    RoomDistributionResponse,
)
from room_reasoner.scoring import (
    PromptScore,
    mode_value,
    needs_content_free,
    needs_totals,
    softmax,
    uniform,
)

log = logging.getLogger(__name__)

# LM fallback for M(target): keep every room whose probability is at least this fraction of the
# best room's (i.e. within ln 2 = 0.69 nats of the best score).
KB_FALLBACK_RATIO = 0.5
# Entries of the small caches (content-free calibration scores, LM-derived target rooms).
AUX_CACHE_SIZE = 1024


class _Template:
    """A prompt family: how to build the scored and the content-free prompt of a label."""

    def __init__(
        self,
        name: str,
        text: str,
        make: Callable[..., Prompt],
        make_free: Callable[[str], Prompt],
    ) -> None:
        self.name, self.text, self.make, self.make_free = name, text, make, make_free


ROOM = _Template("room", ROOM_TEMPLATE, room_prompt, room_prompt_content_free)
OBJECT = _Template("object", OBJECT_TEMPLATE, object_prompt, object_prompt_content_free)
TARGET = _Template(
    "target", TARGET_ROOM_TEMPLATE, target_room_prompt, target_room_prompt_content_free
)


class ReasonerEngine:
    def __init__(
        self,
        settings: Settings,
        backend: ScoringBackend,
        *,
        kb: KnowledgeBase | None = None,
        metrics: Metrics | None = None,
    ) -> None:
        self.settings = settings
        self.backend = backend
        self.kb = kb or load_default_kb()
        self.metrics = metrics or Metrics()
        self.mode = settings.scoring
        backend.need_totals = needs_totals(self.mode)
        self.batcher = MicroBatcher(
            backend.score,
            max_sentences=settings.max_batch_sentences,
            window_ms=settings.batch_window_ms,
            max_queue=settings.max_queue,
            retry_after_s=settings.retry_after_s,
            metrics=self.metrics,
        )
        self.cache: LRUCache[tuple[float, ...]] = LRUCache(settings.cache_size)
        self.calibration: LRUCache[float] = LRUCache(AUX_CACHE_SIZE)
        self.target_rooms_cache: LRUCache[tuple[str, ...]] = LRUCache(AUX_CACHE_SIZE)

    # -- shared scoring -------------------------------------------------------------------
    def _key(self, *parts: object) -> tuple:
        return (self.backend.name, self.backend.model_id, self.mode, *parts)

    def _count(self, cache: str, hit: bool) -> None:
        (self.metrics.cache_hits if hit else self.metrics.cache_misses).labels(cache).inc()

    def _distributions(
        self, tpl: _Template, subjects: list[tuple[str, ...]], labels: tuple[str, ...]
    ) -> list[list[float]]:
        """Softmax over `labels` for each subject (object tuple, or (target,) for TARGET)."""
        out: list[tuple[float, ...] | None] = [None] * len(subjects)
        missing: dict[tuple[str, ...], list[int]] = {}
        for i, subject in enumerate(subjects):
            if not subject:
                out[i] = tuple(uniform(len(labels)))
                continue
            cached = self.cache.get(self._key(tpl.name, labels, subject))
            self._count("distribution", cached is not None)
            if cached is not None:
                out[i] = cached
            else:
                missing.setdefault(subject, []).append(i)
        if missing:
            computed = self._score_subjects(tpl, list(missing), labels)
            for subject, dist in zip(missing, computed, strict=True):
                self.cache.put(self._key(tpl.name, labels, subject), dist)
                for i in missing[subject]:
                    out[i] = dist
        return [list(d) for d in out if d is not None]

    def _score_subjects(
        self, tpl: _Template, subjects: list[tuple[str, ...]], labels: tuple[str, ...]
    ) -> list[tuple[float, ...]]:
        prompts = [
            tpl.make(subject[0], lab) if tpl is TARGET else tpl.make(subject, lab)
            for subject in subjects
            for lab in labels
        ]
        free_needed: list[str] = []
        free_values: dict[str, float] = {}
        if needs_content_free(self.mode):
            for lab in labels:
                value = self.calibration.get(self._key(tpl.name, lab))
                self._count("calibration", value is not None)
                if value is None:
                    free_needed.append(lab)
                else:
                    free_values[lab] = value
        scores = self.batcher.submit(prompts + [tpl.make_free(lab) for lab in free_needed])
        for lab, score in zip(free_needed, scores[len(prompts) :], strict=True):
            free_values[lab] = score.cont_logprob
            self.calibration.put(self._key(tpl.name, lab), score.cont_logprob)
        n = len(labels)
        results = []
        for k in range(len(subjects)):
            row: list[PromptScore] = scores[k * n : (k + 1) * n]
            values = [mode_value(s, self.mode) for s in row]
            if free_values:
                values = [v - free_values[lab] for v, lab in zip(values, labels, strict=True)]
            results.append(tuple(softmax(values)))
        return results

    # -- public operations ----------------------------------------------------------------
    @staticmethod
    def _canonical(req_frontiers: list) -> list[CanonicalObjects]:
        return [canonical_objects(f.objects) for f in req_frontiers]

    def _served(self) -> dict[str, str]:
        return {"model": self.backend.model_id, "backend": self.backend.name, "scoring": self.mode}

    def room_distribution(self, req: RoomDistributionRequest) -> RoomDistributionResponse:
        rooms = tuple(normalize_label(r) for r in req.rooms) if req.rooms else DEFAULT_ROOMS
        canon = self._canonical(req.frontiers)
        dists = self._distributions(ROOM, [c.kept for c in canon], rooms)
        return RoomDistributionResponse(
            rooms=list(rooms),
            distributions=dists,
            evidence=[c.evidence for c in canon],
            objects=[list(c.kept) for c in canon],
            dropped=[list(c.dropped) for c in canon],
            **self._served(),
        )

    def target_rooms(self, target: str, rooms: tuple[str, ...]) -> tuple[tuple[str, ...], str]:
        """M(target) within `rooms`: from the knowledge base, else derived with the LM."""
        kb_rooms = self.kb.rooms_for(target)
        if kb_rooms:
            kept = tuple(r for r in rooms if r in kb_rooms)
            if kept:
                return kept, "knowledge_base"
        key = self._key("target_rooms", target, rooms)
        cached = self.target_rooms_cache.get(key)
        self._count("target_rooms", cached is not None)
        if cached is None:
            (dist,) = self._distributions(TARGET, [(target,)], rooms)
            best = max(dist)
            cached = tuple(
                r for r, p in zip(rooms, dist, strict=True) if p >= KB_FALLBACK_RATIO * best
            )
            self.target_rooms_cache.put(key, cached)
            log.info("M(%s) derived by the LM: %s", target, list(cached))
        return cached, "language_model"

    def affinity(self, req: AffinityRequest) -> AffinityResponse:
        target = normalize_label(req.target)
        canon = self._canonical(req.frontiers)
        subjects = [c.kept for c in canon]
        if req.method == "room":
            rooms = tuple(normalize_label(r) for r in req.rooms) if req.rooms else DEFAULT_ROOMS
            target_rooms, source = self.target_rooms(target, rooms)
            labels = rooms
            dists = self._distributions(ROOM, subjects, rooms)
            idx = [rooms.index(r) for r in target_rooms]
            affinities = [max(d[i] for i in idx) for d in dists]
        else:
            goals = tuple(normalize_label(g) for g in req.goals) if req.goals else DEFAULT_GOALS
            goal = target if target in goals else self.kb.resolve(target)
            if goal not in goals:
                goal = target
                goals = (*goals, target)  # an unlisted target joins the candidate goals
            labels = goals
            target_rooms, source = [], None
            dists = self._distributions(OBJECT, subjects, goals)
            affinities = [d[goals.index(goal)] for d in dists]
        top = max(affinities)
        normalized = [a / top if top > 0 else 0.0 for a in affinities]
        return AffinityResponse(
            target=target,
            method=req.method,
            target_rooms=list(target_rooms),
            target_rooms_source=source,
            labels=list(labels),
            affinities=affinities,
            normalized=normalized,
            distributions=dists,
            evidence=[c.evidence for c in canon],
            objects=[list(c.kept) for c in canon],
            dropped=[list(c.dropped) for c in canon],
            **self._served(),
        )

    def warmup(self) -> None:
        """One real request, so the first client does not pay for lazy initialisation."""
        self.room_distribution(RoomDistributionRequest(frontiers=[{"objects": ["bed"]}]))

    def close(self) -> None:
        self.batcher.stop()
