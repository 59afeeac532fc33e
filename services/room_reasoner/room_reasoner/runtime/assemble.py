"""Assembly of the reasoner for the Settings: which room classifier scores the labels, and
the caches around it. The one place a new classifier (sentence embeddings, an
ensemble) is chosen; the domain and the HTTP layer do not change for it."""

from __future__ import annotations

from room_reasoner.config import DEFAULT_EMBEDDING_MODEL, EMBEDDING_SCORING_MODES, Settings
from room_reasoner.domain.adjacency import AdjacencyScorer, RoomAdjacency
from room_reasoner.domain.calibration import partial_view_calibration
from room_reasoner.domain.classifier import RoomClassifier, ServedBy
from room_reasoner.domain.knowledge_base import KnowledgeBase, empty_kb, load_default_kb
from room_reasoner.domain.prompts import PromptScore
from room_reasoner.domain.reasoner import Reasoner
from room_reasoner.errors import BackendConfigError
from room_reasoner.runtime.backends.base import ScoringBackend
from room_reasoner.runtime.backends.packaged import MODEL_NAME as PACKAGED_MODEL
from room_reasoner.runtime.backends.packaged import PackagedBackend
from room_reasoner.runtime.batcher import MicroBatcher
from room_reasoner.runtime.cache import LRUCache
from room_reasoner.runtime.lm_adjacency import (
    ADJACENCY_SCORING,
    LazyLMAdjacencyScorer,
    LMAdjacencyScorer,
)
from room_reasoner.runtime.lm_classifier import LMPromptClassifier
from room_reasoner.runtime.metrics import Metrics
from room_reasoner.runtime.object_nb import ObjectNBClassifier

# Entries of the small caches (content-free calibration scores, LM-derived target rooms).
AUX_CACHE_SIZE = 1024
# Folder of the object_nb score tables under the cache dir (runtime.score_table).
SCORE_TABLE_SUBDIR = "score_tables"


def make_batcher(settings: Settings, backend: ScoringBackend, metrics: Metrics) -> MicroBatcher:
    """The micro-batcher of the settings over `backend.score` (stop it when done)."""
    return MicroBatcher(
        backend.score,
        max_sentences=settings.max_batch_sentences,
        window_ms=settings.batch_window_ms,
        max_queue=settings.max_queue,
        retry_after_s=settings.retry_after_s,
        max_wait_ms=settings.max_queue_wait_ms,
        metrics=metrics,
    )


def is_language_model(backend: ScoringBackend) -> bool:
    """Whether the backend gives token log-likelihoods (the embedding backend does not)."""
    from room_reasoner.runtime.backends.embedding import EmbeddingBackend

    return not isinstance(backend, EmbeddingBackend)


def build_classifier(
    settings: Settings,
    backend: ScoringBackend,
    metrics: Metrics,
    *,
    batcher: MicroBatcher | None = None,
) -> RoomClassifier:
    """The classifier of the settings over the (loaded) backend, with its micro-batcher
    (`batcher`, or a new one; the classifier stops it on close): the embedding classifier
    for the embedding backend, object_nb's per-object naive Bayes, or the LM-prompt
    classifier of the other scoring modes."""
    if not is_language_model(backend):
        from room_reasoner.runtime.backends.embedding import EmbeddingBackend
        from room_reasoner.runtime.embedding_classifier import EmbeddingClassifier

        if settings.scoring not in EMBEDDING_SCORING_MODES:
            raise BackendConfigError(
                f"backend embedding supports scoring {list(EMBEDDING_SCORING_MODES)} only, "
                f"got {settings.scoring!r}"
            )
        assert isinstance(backend, EmbeddingBackend)
        return EmbeddingClassifier(backend, label_weights=settings.label_weights)
    batcher = batcher or make_batcher(settings, backend, metrics)
    if settings.scoring in ("object_nb", "object_nb_prefix"):
        table_dir = settings.cache_dir / SCORE_TABLE_SUBDIR if settings.score_tables else None
        prefix_only = settings.scoring == "object_nb_prefix"
        try:
            return ObjectNBClassifier(
                backend, batcher=batcher, table_dir=table_dir, prefix_only=prefix_only
            )
        except BaseException:
            batcher.stop()
            raise
    content_free: LRUCache[PromptScore] = LRUCache(AUX_CACHE_SIZE)
    return LMPromptClassifier(
        backend,
        settings.scoring,
        batcher=batcher,
        content_free=content_free,
        count_lookup=metrics.count_lookup,
    )


def build_partial_view_classifier(
    settings: Settings, backend: ScoringBackend
) -> RoomClassifier | None:
    """The classifier of partial views: the embedding classifier with the model's
    partial-view fit (sharing the backend and its vector cache); None for a language-model
    backend or a model without that fit (partial views are then scored as whole rooms)."""
    if is_language_model(backend):
        return None
    from room_reasoner.runtime.backends.embedding import EmbeddingBackend
    from room_reasoner.runtime.embedding_classifier import EmbeddingClassifier

    assert isinstance(backend, EmbeddingBackend)
    fit = partial_view_calibration(
        backend.model_id, settings.label_weights, DEFAULT_EMBEDDING_MODEL
    )
    return None if fit is None else EmbeddingClassifier(backend, calibration=fit)


def packaged_adjacency_scorer(settings: Settings, metrics: Metrics) -> LazyLMAdjacencyScorer:
    """The adjacency scorer of a service without an LM backend: the packaged offline
    SmolLM2, built, loaded and given its own batcher on the first adjacency request."""

    def build() -> LMAdjacencyScorer:
        backend = PackagedBackend(
            settings.cache_dir,
            device=settings.device,
            max_batch=settings.max_batch_sentences,
            torch_threads=settings.resolved_torch_threads(),
        )
        backend.need_totals = False
        backend.load()
        batcher = make_batcher(settings, backend, metrics)
        return LMAdjacencyScorer(backend, batcher.submit, close=batcher.stop)

    served = ServedBy(PackagedBackend.name, PACKAGED_MODEL, ADJACENCY_SCORING)
    return LazyLMAdjacencyScorer(build, served, retry_after_s=settings.retry_after_s)


def build_adjacency(
    settings: Settings, backend: ScoringBackend, batcher: MicroBatcher | None, metrics: Metrics
) -> RoomAdjacency:
    """Room adjacency over the service's LM backend (sharing its batcher), or over the lazily
    loaded packaged SmolLM2 when the backend is not an LM (`batcher` None)."""
    scorer: AdjacencyScorer
    if batcher is not None:
        scorer = LMAdjacencyScorer(backend, batcher.submit)
    else:
        scorer = packaged_adjacency_scorer(settings, metrics)
    return RoomAdjacency(
        scorer, memo=LRUCache(settings.cache_size), count_lookup=metrics.count_lookup
    )


def knowledge_base_of(settings: Settings) -> KnowledgeBase:
    """The packaged knowledge base, or an empty one when the setting turns it off."""
    kb = load_default_kb()
    return kb if settings.knowledge_base else empty_kb(kb.rooms)


def build_reasoner(
    settings: Settings,
    backend: ScoringBackend,
    *,
    metrics: Metrics | None = None,
    kb: KnowledgeBase | None = None,
) -> Reasoner:
    """The reasoner of the settings over a loaded backend (close it when done)."""
    metrics = metrics or Metrics()
    batcher = make_batcher(settings, backend, metrics) if is_language_model(backend) else None
    try:
        classifier = build_classifier(settings, backend, metrics, batcher=batcher)
    except BaseException:
        if batcher is not None:
            batcher.stop()
        raise
    return Reasoner(
        classifier,
        kb=kb or knowledge_base_of(settings),
        posteriors=LRUCache(settings.cache_size),
        lm_target_rooms=LRUCache(AUX_CACHE_SIZE),
        count_lookup=metrics.count_lookup,
        adjacency=build_adjacency(settings, backend, batcher, metrics),
        partial_view=build_partial_view_classifier(settings, backend),
    )
