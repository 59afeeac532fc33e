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
- "room" (mode object_nb): each row divided by its room name's token count
  (equations.per_token_row: the LM's prior against two-token names divided out), then
  equations.object_nb_score with the scale of domain.calibration.LM_OBJECT_NB, plus its
  fitted per-room offsets (equations.with_room_offsets; fitted on real homes). The token
  counts are kept as rows are scored (for a table read from disk: from each label's
  content-free prompt, "A thing is usually found in the {r}.", scored once per label);
- "object": equations.object_nb_score (sum of per-object log-softmaxes, scaled by
  OBJECT_NB_SCALE; untuned for goals);
- "target": the target's own row (log-softmax, no scale): P(r | g) for eq. 6's LM fallback.

Mode object_nb_prefix (`prefix_only=True`): each number is log P(first token of " {r}" |
"A {o} is usually found in the") instead, from one pass over the prefix per object (the
backend's first-token path), combined with its own fitted scale
(equations.object_nb_prefix_score). It needs a backend that supports it (the local torch
backends) and labels whose first tokens differ (checked once per label set, at start-up for
the default rooms and goals): two labels with one first token would get one score.
Its tables are separate from the full path's (the path is part of the table identity).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

from room_reasoner.config import DEFAULT_GOALS, DEFAULT_ROOMS
from room_reasoner.domain import equations
from room_reasoner.domain.calibration import LM_OBJECT_NB
from room_reasoner.domain.classifier import Query, ServedBy, Subject
from room_reasoner.domain.prompts import PROMPT_FAMILIES, PromptFamily
from room_reasoner.errors import BackendConfigError, RequestValidationFailed
from room_reasoner.runtime.backends.base import FirstTokenError, ScoringBackend
from room_reasoner.runtime.batcher import MicroBatcher
from room_reasoner.runtime.cache import LRUCache
from room_reasoner.runtime.score_table import ScoreTable

# The scoring modes' names (config.ScoringMode): the full continuation, or its first token.
MODE = "object_nb"
PREFIX_MODE = "object_nb_prefix"
# The table identity's part naming the path, so full and prefix-only tables never mix.
ROW_PATHS = {MODE: "rows=continuation", PREFIX_MODE: "rows=first-token"}
# Stand-in object of the first-token check of a label set (a label's first token follows
# the prefix's last word, "the" or "and", whatever the object).
PROBE_OBJECT = "bed"
# Label sets whose first tokens were checked, remembered (LRU; request overrides are
# client-chosen, so the memory is bounded).
CHECKED_LABEL_SETS = 1024
# Which prompt family gives the per-object rows of each query: rooms and target rooms share
# the M(target) template, so one table serves both.
ROW_FAMILY: dict[Query, Query] = {"room": "target", "target": "target", "object": "object"}


def table_identity(
    backend: ScoringBackend, template: str, mode: str = MODE
) -> tuple[list[str], bool]:
    """(identity parts of the backend's table for `template` under `mode`, whether it may
    persist). Only a backend with a known revision persists (an in-memory test model or a
    remote server without one keeps its table in memory)."""
    revision = backend.info().get("revision")
    identity = [backend.name, backend.model_id, str(revision), template, ROW_PATHS[mode]]
    return identity, revision is not None


class SharedFirstTokenError(FirstTokenError):
    """Labels whose first tokens are one token: prefix-only scoring cannot tell them apart."""


def check_distinct_first_tokens(
    labels: Sequence[str], token_ids: Sequence[int], describe: Callable[[int], str]
) -> None:
    """SharedFirstTokenError naming the first two labels that share a first-token id
    (`describe` turns an id into its text)."""
    seen: dict[int, str] = {}
    for label, tok in zip(labels, token_ids, strict=True):
        if tok in seen and seen[tok] != label:
            raise SharedFirstTokenError(
                f"labels {seen[tok]!r} and {label!r} start with the same token "
                f"{describe(tok)!r}; scoring object_nb_prefix reads only each label's first "
                "token and cannot tell them apart (use scoring object_nb)"
            )
        seen[tok] = label


class ObjectNBClassifier:
    """RoomClassifier of the object_nb mode over a ScoringBackend (thread-safe)."""

    def __init__(
        self,
        backend: ScoringBackend,
        *,
        batcher: MicroBatcher,
        table_dir: Path | None,
        prefix_only: bool = False,
    ) -> None:
        """`table_dir`: where the score tables live (None: memory only); `prefix_only`: mode
        object_nb_prefix (BackendConfigError for a backend without first-token scoring or
        default labels that share a first token)."""
        if prefix_only and not backend.supports_first_token:
            raise BackendConfigError(
                f"scoring {PREFIX_MODE} needs a backend with first-token scoring from one "
                f"prefix pass (hf, packaged); backend {backend.name!r} has none"
            )
        self.backend = backend
        self.batcher = batcher
        self.prefix_only = prefix_only
        self.mode = PREFIX_MODE if prefix_only else MODE
        backend.need_totals = False
        backend.first_token_only = prefix_only
        self.tables: dict[Query, ScoreTable] = {}
        for family_name in dict.fromkeys(ROW_FAMILY.values()):
            family = PROMPT_FAMILIES[family_name]
            identity, persist = table_identity(backend, family.template, self.mode)
            self.tables[family_name] = ScoreTable.in_dir(identity, table_dir if persist else None)
        self._checked: LRUCache[bool] = LRUCache(CHECKED_LABEL_SETS)
        # tokens of each label's continuation " {r}." (the same after any object)
        self._label_tokens: LRUCache[int] = LRUCache(CHECKED_LABEL_SETS)
        if prefix_only:
            defaults: tuple[tuple[Query, tuple[str, ...]], ...] = (
                ("room", DEFAULT_ROOMS),
                ("object", DEFAULT_GOALS),
            )
            for query, labels in defaults:
                try:
                    self._check_labels(query, labels)
                except FirstTokenError as exc:
                    raise BackendConfigError(
                        f"model {backend.model_id!r}: default {query} {exc}"
                    ) from exc

    @property
    def served_by(self) -> ServedBy:
        return ServedBy(self.backend.name, self.backend.model_id, self.mode)

    def _check_labels(self, query: Query, labels: Sequence[str]) -> None:
        """SharedFirstTokenError when two of `labels` share a first token, the backend's
        FirstTokenError when one does not split at the prefix (prefix-only mode; each label
        set is checked once)."""
        key = (query, tuple(labels))
        if self._checked.get(key):
            return
        family = PROMPT_FAMILIES[ROW_FAMILY[query]]
        prompts = [family.make((PROBE_OBJECT,), label) for label in labels]
        ids = self.backend.first_token_ids(prompts)
        tokenizer = getattr(self.backend, "tokenizer", None)
        describe: Callable[[int], str] = (
            (lambda t: str(tokenizer.decode([t]))) if tokenizer is not None else str
        )
        check_distinct_first_tokens(labels, ids, describe)
        self._checked.put(key, True)

    def object_rows(
        self, query: Query, objects: Sequence[str], labels: Sequence[str]
    ) -> list[list[float]]:
        """One row of continuation log-likelihoods per object (scoring the missing pairs)."""
        family_name = ROW_FAMILY[query]
        family: PromptFamily = PROMPT_FAMILIES[family_name]
        table = self.tables[family_name]
        if self.prefix_only:
            try:
                self._check_labels(query, labels)
            except FirstTokenError as exc:
                raise RequestValidationFailed(str(exc)) from exc
        todo = table.missing(objects, labels)
        if todo:
            if self.backend.first_token_only != self.prefix_only:
                # the path is the backend's flag, set by the classifier built last on it
                raise RuntimeError(
                    f"backend {self.backend.name!r} was switched to another scoring path by a "
                    f"classifier built on it after this {self.mode} one; one backend serves "
                    "one object_nb mode (build a backend per mode)"
                )
            prompts = [family.make((obj,), label) for obj, label in todo]
            scores = self.batcher.submit(prompts)
            table.add({pair: s.cont_logprob for pair, s in zip(todo, scores, strict=True)})
            if family_name == ROW_FAMILY["room"]:
                for (_, label), s in zip(todo, scores, strict=True):
                    self._label_tokens.put(label, s.cont_tokens)
        return table.rows(objects, labels)

    def label_tokens(self, labels: Sequence[str]) -> list[int]:
        """Token count of each label's continuation " {r}." in the room prompt: seen when a
        row was scored, else from the label's content-free prompt (scored once per label,
        for tables read from disk)."""
        todo = [lab for lab in dict.fromkeys(labels) if self._label_tokens.get(lab) is None]
        if todo:
            family = PROMPT_FAMILIES[ROW_FAMILY["room"]]
            scores = self.batcher.submit([family.make_free(lab) for lab in todo])
            for lab, s in zip(todo, scores, strict=True):
                self._label_tokens.put(lab, s.cont_tokens)
        return [self._label_tokens.get(lab) or 1 for lab in labels]

    def _room_score(
        self, rows: list[list[float]], labels: Sequence[str], tokens: Sequence[int]
    ) -> list[float]:
        """object_nb's room score over per-token rows plus the fitted room offsets."""
        per_token = [equations.per_token_row(row, tokens) for row in rows]
        score = equations.object_nb_score(per_token, LM_OBJECT_NB.scale)
        return equations.with_room_offsets(score, LM_OBJECT_NB.offsets_for(labels))

    def label_scores(
        self, query: Query, subjects: Sequence[Subject], labels: Sequence[str]
    ) -> list[list[float]]:
        objects = list(dict.fromkeys(o for subject in subjects for o in subject))
        rows = dict(zip(objects, self.object_rows(query, objects, labels), strict=True))
        per_token_room = query == "room" and not self.prefix_only
        tokens = self.label_tokens(labels) if per_token_room else []
        out = []
        for subject in subjects:
            distinct = list(dict.fromkeys(subject))
            if query == "target":
                out.append(equations.log_softmax(rows[distinct[0]]))
            elif self.prefix_only:
                out.append(equations.object_nb_prefix_score([rows[o] for o in distinct]))
            elif per_token_room:
                out.append(self._room_score([rows[o] for o in distinct], labels, tokens))
            else:
                out.append(equations.object_nb_score([rows[o] for o in distinct]))
        return out

    def close(self) -> None:
        self.batcher.stop()
