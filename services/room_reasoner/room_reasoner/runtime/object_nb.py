"""The default scoring mode, object_nb: a `RoomClassifier` whose label scores combine
per-object LM scores by naive Bayes (domain.equations.object_nb_score).

Per object o and label r it needs one number, the continuation log-likelihood of a prompt
about o alone: "A {o} is usually found in the {r}." for rooms (query "room") and for the
M(target) fallback (query "target", the target being the one object), and the baseline's
"A room containing {o}, and {goal}." for goals (query "object"). These come from a
`ScoreTable` per (backend, model, revision, template): computed once, kept on disk, so a
decision over known objects costs no LM time; objects never seen are scored on demand, all
missing pairs of one call in one micro-batcher job.

Per query, from the rows of a subject's distinct objects:
- "room", "object": equations.object_nb_score (sum of per-object log-softmaxes, scaled by
  OBJECT_NB_SCALE, fitted for rooms; the goal query reuses it untuned);
- "target": the target's own row (log-softmax, no scale): P(r | g) for eq. 6's LM fallback.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from room_reasoner.domain import equations
from room_reasoner.domain.classifier import Query, ServedBy, Subject
from room_reasoner.domain.prompts import PROMPT_FAMILIES, PromptFamily
from room_reasoner.runtime.backends.base import ScoringBackend
from room_reasoner.runtime.batcher import MicroBatcher
from room_reasoner.runtime.score_table import ScoreTable

# The scoring mode's name (config.ScoringMode).
MODE = "object_nb"
# Which prompt family gives the per-object rows of each query: rooms and target rooms share
# the M(target) template, so one table serves both.
ROW_FAMILY: dict[Query, Query] = {"room": "target", "target": "target", "object": "object"}


def table_identity(backend: ScoringBackend, template: str) -> tuple[list[str], bool]:
    """(identity parts of the backend's table for `template`, whether it may persist).
    Only a backend with a known revision persists (an in-memory test model or a remote
    server without one keeps its table in memory)."""
    revision = backend.info().get("revision")
    identity = [backend.name, backend.model_id, str(revision), template]
    return identity, revision is not None


class ObjectNBClassifier:
    """RoomClassifier of the object_nb mode over a ScoringBackend (thread-safe)."""

    def __init__(
        self, backend: ScoringBackend, *, batcher: MicroBatcher, table_dir: Path | None
    ) -> None:
        """`table_dir`: where the score tables live (None: memory only)."""
        self.backend = backend
        self.batcher = batcher
        backend.need_totals = False
        self.tables: dict[Query, ScoreTable] = {}
        for family_name in dict.fromkeys(ROW_FAMILY.values()):
            family = PROMPT_FAMILIES[family_name]
            identity, persist = table_identity(backend, family.template)
            self.tables[family_name] = ScoreTable.in_dir(identity, table_dir if persist else None)

    @property
    def served_by(self) -> ServedBy:
        return ServedBy(self.backend.name, self.backend.model_id, MODE)

    def object_rows(
        self, query: Query, objects: Sequence[str], labels: Sequence[str]
    ) -> list[list[float]]:
        """One row of continuation log-likelihoods per object (scoring the missing pairs)."""
        family_name = ROW_FAMILY[query]
        family: PromptFamily = PROMPT_FAMILIES[family_name]
        table = self.tables[family_name]
        todo = table.missing(objects, labels)
        if todo:
            prompts = [family.make((obj,), label) for obj, label in todo]
            scores = self.batcher.submit(prompts)
            table.add({pair: s.cont_logprob for pair, s in zip(todo, scores, strict=True)})
        return table.rows(objects, labels)

    def label_scores(
        self, query: Query, subjects: Sequence[Subject], labels: Sequence[str]
    ) -> list[list[float]]:
        objects = list(dict.fromkeys(o for subject in subjects for o in subject))
        rows = dict(zip(objects, self.object_rows(query, objects, labels), strict=True))
        out = []
        for subject in subjects:
            distinct = list(dict.fromkeys(subject))
            if query == "target":
                out.append(equations.log_softmax(rows[distinct[0]]))
            else:
                out.append(equations.object_nb_score([rows[o] for o in distinct]))
        return out

    def close(self) -> None:
        self.batcher.stop()
