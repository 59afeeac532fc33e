"""The LM-prompt room classifier: a `RoomClassifier` (domain.classifier) whose label scores
are prompt log-likelihoods of a causal LM.

For each (subject, label) it scores the query's prompt (domain.prompts.PROMPT_FAMILIES) and
applies the scoring mode's formula (domain.equations.lm_score; in the calibrated mode minus
the label's content-free score, equations.calibrated_score). All prompts of one call, plus
any content-free prompts not cached yet, go to the micro-batcher as one job, so a cache-cold
4-frontier request is a single forward pass.
"""

from __future__ import annotations

from collections.abc import Sequence

from room_reasoner.config import ScoringMode
from room_reasoner.domain import equations
from room_reasoner.domain.classifier import Query, ServedBy, Subject
from room_reasoner.domain.prompts import PROMPT_FAMILIES, PromptFamily, PromptScore
from room_reasoner.domain.reasoner import LookupCounter, Memo, ignore_lookup
from room_reasoner.runtime.backends.base import ScoringBackend
from room_reasoner.runtime.batcher import MicroBatcher


class LMPromptClassifier:
    """RoomClassifier over a ScoringBackend under one scoring mode (thread-safe: the caches
    lock, the batcher serialises the backend)."""

    def __init__(
        self,
        backend: ScoringBackend,
        mode: ScoringMode,
        *,
        batcher: MicroBatcher,
        content_free: Memo[PromptScore],
        count_lookup: LookupCounter = ignore_lookup,
    ) -> None:
        """`batcher` runs `backend.score`; `content_free` caches each label's content-free
        score (calibrated mode)."""
        self.backend = backend
        self.mode = mode
        self.batcher = batcher
        self._content_free = content_free
        self._count = count_lookup
        backend.need_totals = equations.needs_totals(mode)
        backend.first_token_only = False

    @property
    def served_by(self) -> ServedBy:
        return ServedBy(self.backend.name, self.backend.model_id, self.mode)

    def _free_key(self, family: PromptFamily, label: str) -> tuple[object, ...]:
        return (self.backend.name, self.backend.model_id, self.mode, family.query, label)

    @property
    def _calibrated(self) -> bool:
        return equations.needs_content_free(self.mode)

    def _cached_free(self, family: PromptFamily, labels: Sequence[str]) -> dict[str, PromptScore]:
        """The content-free scores of `labels` already cached (none unless calibrated)."""
        found: dict[str, PromptScore] = {}
        if not self._calibrated:
            return found
        for label in labels:
            score = self._content_free.get(self._free_key(family, label))
            self._count("calibration", score is not None)
            if score is not None:
                found[label] = score
        return found

    def label_scores(
        self, query: Query, subjects: Sequence[Subject], labels: Sequence[str]
    ) -> list[list[float]]:
        """The mode's score of each (subject, label) prompt, minus the label's content-free
        score in the calibrated mode; one batcher job for all of them."""
        family = PROMPT_FAMILIES[query]
        prompts = [family.make(subject, label) for subject in subjects for label in labels]
        free = self._cached_free(family, labels)
        todo = [lab for lab in labels if lab not in free] if self._calibrated else []
        scores = self.batcher.submit(prompts + [family.make_free(lab) for lab in todo])
        for label, score in zip(todo, scores[len(prompts) :], strict=True):
            free[label] = score
            self._content_free.put(self._free_key(family, label), score)
        n = len(labels)
        return [self._row(scores[k * n : (k + 1) * n], labels, free) for k in range(len(subjects))]

    def _row(
        self, scores: Sequence[PromptScore], labels: Sequence[str], free: dict[str, PromptScore]
    ) -> list[float]:
        if self._calibrated:
            return [
                equations.calibrated_score(s, free[lab])
                for s, lab in zip(scores, labels, strict=True)
            ]
        return [equations.lm_score(s, self.mode) for s in scores]

    def close(self) -> None:
        self.batcher.stop()
