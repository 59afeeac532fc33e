"""The interface between the reasoner and whatever scores labels: a room classifier.

A `RoomClassifier` gives, for each subject and each candidate label, a real-valued score in
log space (any offset per subject); the reasoner turns one subject's scores into
P(label | subject) with eq. 4 (`equations.label_posterior`), caches the result, and builds
the room distributions, M(target) and the affinities on top (`domain.reasoner`). Nothing in
the domain or the HTTP layer knows how the scores are made.

Implementations:
- `runtime.lm_classifier.LMPromptClassifier`: prompt log-likelihoods of a causal LM (eq. 3
  and the project's other scoring modes, `equations.lm_score`).
- a sentence-embedding classifier (cosine between "A room containing {objects}"
  and each room, as a score) or an ensemble (for example a weighted sum of the members'
  log-posteriors) plugs in the same way, chosen by `runtime.assemble.build_classifier`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, Protocol

# What is classified:
#   "room":   the objects near a frontier -> room types (eq. 2-4 of the paper);
#   "object": the objects near a frontier -> goal categories (the L3MVN-style baseline);
#   "target": one target object -> the rooms it is found in (the LM fallback of M(target)).
Query = Literal["room", "object", "target"]
# A subject: canonical object labels (queries "room", "object") or (target,) (query "target").
Subject = tuple[str, ...]


@dataclass(frozen=True)
class ServedBy:
    """What produced the scores; named in every response and part of every cache key."""

    backend: str
    model: str
    scoring: str


class RoomClassifier(Protocol):
    """Per-label scores of subjects. Implementations must be thread-safe (requests call
    `label_scores` concurrently) and deterministic (results are cached)."""

    @property
    def served_by(self) -> ServedBy: ...

    def label_scores(
        self, query: Query, subjects: Sequence[Subject], labels: Sequence[str]
    ) -> list[list[float]]:
        """One row per subject, one log-space score per label, in the order given. Subjects
        are never empty (a frontier without objects has no evidence and is not scored)."""
        ...

    def close(self) -> None:
        """Release what the classifier holds (worker threads, connections)."""
        ...
