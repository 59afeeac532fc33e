"""Time per cold 4-frontier request of each timing component of the room-classifier study
(bench/eval_room_classifiers.py): the service's LM scoring modes, the prefix-only LM path, the
embedding model and the per-object LM rows, on requests drawn from the tuning rooms."""

from __future__ import annotations

import random
import statistics
import time
from collections.abc import Callable

import lm_room_scores as lms
import torch
from classifier_features import EMB_ROOM_TEXTS, EMB_SUBJECT_TEXTS, ROOMS, SetData
from embedding_scorer import EmbeddingScorer
from room_sets import LabelledRoom

from room_reasoner.config import Settings
from room_reasoner.domain.labels import canonical_objects, join_objects
from room_reasoner.domain.prompts import ROOM_TEMPLATE
from room_reasoner.domain.reasoner import Reasoner
from room_reasoner.domain.schemas import RoomDistributionRequest
from room_reasoner.runtime.assemble import build_reasoner
from room_reasoner.runtime.backends.base import ScoringBackend

# Frontiers per timed request (the agent's request size) and timed requests per component.
REQUEST_FRONTIERS = 4
DEFAULT_TIMING_REQUESTS = 20
TIMING_SEED = 0


def timing_requests(data: list[SetData], n: int) -> list[list[list[str]]]:
    """n requests of REQUEST_FRONTIERS frontiers, objects of tuning rooms in the agent's view."""
    rng = random.Random(TIMING_SEED)
    pool: list[LabelledRoom] = [
        r for d in data if d.room_set.name.endswith("/agent") for r in d.room_set.rooms
    ]
    return [[list(r.objects) for r in rng.sample(pool, REQUEST_FRONTIERS)] for _ in range(n)]


def _median_ms(fn: Callable[[list[list[str]]], object], requests: list[list[list[str]]]) -> float:
    fn(requests[0])  # warm-up (lazy init, content-free and label caches)
    times = []
    for req in requests:
        start = time.perf_counter()
        fn(req)
        times.append(time.perf_counter() - start)
    return 1000 * statistics.median(times)


def measure_times(
    backend: ScoringBackend, scorer: EmbeddingScorer, data: list[SetData], n: int
) -> dict[str, float]:
    settings = Settings.from_env().with_overrides(backend="packaged")
    threads = settings.resolved_torch_threads()
    torch.set_num_threads(threads)
    requests = timing_requests(data, n)
    times: dict[str, float] = {}
    for mode in ("sentence_mean", "room_loglik", "room_mean", "calibrated"):
        # cache_size 1: each request's frontiers miss the posterior cache (cold), as new
        # frontiers do; the content-free calibration scores stay cached, as in the service.
        reasoner = build_reasoner(settings.with_overrides(scoring=mode, cache_size=1), backend)

        def served(req: list[list[str]], reasoner: Reasoner = reasoner) -> object:
            return reasoner.room_distribution(
                RoomDistributionRequest(frontiers=[{"objects": o} for o in req])
            )

        times[f"engine:{mode}"] = _median_ms(served, requests)
        reasoner.close()
    prefix = ROOM_TEMPLATE.split(" {room}")[0]
    ids = lms.first_token_ids(backend.tokenizer, ROOMS)
    model = backend.model  # type: ignore[attr-defined]

    def prefix_only(req: list[list[str]]) -> object:
        subjects = [canonical_objects(o).kept for o in req]
        texts = [prefix.format(objects=join_objects(s)) for s in subjects]
        return lms.prefix_first_token_logprobs(model, backend.tokenizer, texts, ids)

    times["lm:prefix"] = _median_ms(prefix_only, requests)
    labels = [EMB_ROOM_TEXTS[k].format(room=r) for k in EMB_ROOM_TEXTS for r in ROOMS]

    def embed(req: list[list[str]]) -> object:
        subjects = [canonical_objects(o).kept for o in req]
        texts = [EMB_SUBJECT_TEXTS["containing"].format(objects=join_objects(s)) for s in subjects]
        return scorer.cosine(texts, labels)

    times["emb"] = _median_ms(embed, requests)
    # Per-object tables: warm = every object's row precomputed (the agent's 53 categories can be
    # scored at start-up), so a request only sums looked-up rows.
    times["lm:objects(warm)"] = 0.0
    times["emb:objects(warm)"] = 0.0

    def lm_objects_cold(req: list[list[str]]) -> object:
        objs = sorted({o for f in req for o in canonical_objects(f).kept})
        prompts = [p for g in lms.object_prompt_groups(objs, ROOMS)[:-1] for p in g]
        backend.need_totals = False
        return backend.score(prompts)

    times["lm:objects(cold)"] = _median_ms(lm_objects_cold, requests)
    times["threads"] = float(threads)
    return times
