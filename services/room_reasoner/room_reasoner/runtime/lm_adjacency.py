"""The LM room-adjacency scorer (/room-adjacency): a `domain.adjacency.AdjacencyScorer` whose
score(b | a) is the adjacency prompt's continuation log-likelihood, debiased by the
content-free from-room and scaled (`equations.adjacency_scores` over
`prompts.adjacency_prompt`).

- `LMAdjacencyScorer` scores through a causal-LM backend's micro-batcher: the service's own
  backend when it is an LM (hf, packaged, openai), sharing its batcher (one thread calls the
  backend); all prompts of one call (|from rooms| x |rooms|, plus the content-free prompts of
  labels not seen before) are one batcher job.
- `LazyLMAdjacencyScorer` builds and loads an LM on the first request that needs it and then
  delegates to an `LMAdjacencyScorer` over it: the service's default backend (embedding) has
  no token log-likelihoods, so adjacency comes from the packaged offline SmolLM2 there
  (`runtime.assemble`). The first request waits for that load (a few seconds); its scoring
  job then gets the batcher's default queue budget, not what the load left of its own.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable, Sequence

from room_reasoner.domain import equations
from room_reasoner.domain.classifier import ServedBy
from room_reasoner.domain.prompts import (
    Prompt,
    PromptScore,
    adjacency_prompt,
    adjacency_prompt_content_free,
)
from room_reasoner.errors import BackendUnavailable, ReasonerError
from room_reasoner.runtime.admission import request_deadline
from room_reasoner.runtime.backends.base import ScoringBackend

log = logging.getLogger(__name__)

# The `scoring` an adjacency answer names: the adjacency prompt, debiased by the content-free
# from-room, both directions pooled; with "-first-token" when the backend reads only each
# name's first token (scoring mode object_nb_prefix sets that path on the shared backend).
ADJACENCY_SCORING = "lm-prompt-debiased-symmetric"
FIRST_TOKEN_SUFFIX = "-first-token"

Submit = Callable[[Sequence[Prompt]], list[PromptScore]]


class LMAdjacencyScorer:
    """AdjacencyScorer over a loaded LM backend; `submit` is its batcher's (thread-safe)."""

    def __init__(
        self, backend: ScoringBackend, submit: Submit, *, close: Callable[[], None] | None = None
    ) -> None:
        """`close`: what to release on close (a batcher this scorer owns; None: nothing)."""
        self.backend = backend
        self._submit = submit
        self._close = close
        self._free: dict[str, float] = {}  # content-free score of each label
        self._lock = threading.Lock()

    @property
    def served_by(self) -> ServedBy:
        scoring = ADJACENCY_SCORING
        if self.backend.first_token_only:
            scoring += FIRST_TOKEN_SUFFIX
        return ServedBy(self.backend.name, self.backend.model_id, scoring)

    def adjacency_scores(
        self, from_rooms: Sequence[str], rooms: Sequence[str]
    ) -> list[list[float]]:
        with self._lock:
            todo = [b for b in dict.fromkeys(rooms) if b not in self._free]
        prompts = [adjacency_prompt(a, b) for a in from_rooms for b in rooms]
        scores = self._submit(prompts + [adjacency_prompt_content_free(b) for b in todo])
        with self._lock:
            for b, s in zip(todo, scores[len(prompts) :], strict=True):
                self._free[b] = s.cont_logprob
            free = [self._free[b] for b in rooms]
        n = len(rooms)
        return [
            equations.adjacency_scores([s.cont_logprob for s in scores[k * n : (k + 1) * n]], free)
            for k in range(len(from_rooms))
        ]

    def close(self) -> None:
        if self._close is not None:
            self._close()


class LazyLMAdjacencyScorer:
    """AdjacencyScorer that builds its LM on first use: `build()` returns a loaded backend
    and the scorer over it; `served` names it before it is built (for the cache keys)."""

    def __init__(
        self, build: Callable[[], LMAdjacencyScorer], served: ServedBy, *, retry_after_s: int
    ) -> None:
        self._build = build
        self._served = served
        self._retry_after_s = retry_after_s
        self._scorer: LMAdjacencyScorer | None = None
        self._lock = threading.Lock()
        self.loads = 0  # builds done (tests read it)

    @property
    def served_by(self) -> ServedBy:
        return self._served

    @property
    def loaded(self) -> bool:
        return self._scorer is not None

    def _ready_scorer(self) -> LMAdjacencyScorer:
        with self._lock:
            if self._scorer is None:
                log.info("loading %s for room adjacency (first request)", self._served.model)
                try:
                    self._scorer = self._build()
                except ReasonerError:
                    raise
                except Exception as exc:  # a missing or broken packaged model
                    raise BackendUnavailable(
                        f"room adjacency needs the LM {self._served.model!r}, which failed to "
                        f"load: {type(exc).__name__}: {exc}",
                        retry_after_s=self._retry_after_s,
                    ) from exc
                self.loads += 1
            return self._scorer

    def adjacency_scores(
        self, from_rooms: Sequence[str], rooms: Sequence[str]
    ) -> list[list[float]]:
        was_loaded = self.loaded
        scorer = self._ready_scorer()
        if was_loaded:
            return scorer.adjacency_scores(from_rooms, rooms)
        with request_deadline(None):  # the load used the request's budget
            return scorer.adjacency_scores(from_rooms, rooms)

    def close(self) -> None:
        with self._lock:
            if self._scorer is not None:
                self._scorer.close()
                self._scorer.backend.close()
