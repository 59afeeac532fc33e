"""The room-classifier study's inputs (bench/eval_room_classifiers.py): the room sets as rows
of one subject list, and the features every candidate is built from (the LM's scores through
the service's backend, the embedding model's cosines, and the reference counts of the tuning
rooms)."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import lm_room_scores as lms
import numpy as np
import room_classifiers as rc
from embedding_scorer import EmbeddingScorer
from room_sets import RoomSet

from room_reasoner.config import DEFAULT_ROOMS
from room_reasoner.domain.labels import canonical_objects, join_objects
from room_reasoner.runtime.backends.base import ScoringBackend

ROOMS: tuple[str, ...] = DEFAULT_ROOMS

# Embedding texts. Subjects: the objects of a room; rooms: the label side. The first pair is
# the untuned setting ("A room containing {objects}" vs "a {room}").
EMB_SUBJECT_TEXTS = {
    "containing": "A room containing {objects}.",
    "list": "{objects}",
    "with": "A room with {objects}.",
}
EMB_ROOM_TEXTS = {
    "bare": "{room}",
    "a": "a {room}",
    "the": "the {room}",
    "this-is": "This is a {room}.",
    "in-house": "a {room} in a house",
}
EMB_CONTENT_FREE = "things"  # the same content-free object list as the LM's calibration
# (A per-object embedding naive Bayes, sum_o log softmax_room(cos(o, room) / tau), equals the
# per-object mean cosine up to a per-subject constant and a scale, so it is not a separate
# candidate: each object's log-normaliser does not depend on the room.)


@dataclass
class SetData:
    room_set: RoomSet
    index: np.ndarray  # rows into the global subject list
    truth: np.ndarray  # (n, rooms) bool


def prepare(sets: list[RoomSet]) -> tuple[list[tuple[str, ...]], list[SetData]]:
    subjects: dict[tuple[str, ...], int] = {}
    out = []
    for s in sets:
        idx, truth = [], []
        for room in s.rooms:
            kept = canonical_objects(list(room.objects)).kept
            idx.append(subjects.setdefault(kept, len(subjects)))
            truth.append([r in room.truth for r in ROOMS])
        out.append(SetData(s, np.asarray(idx), np.asarray(truth, dtype=bool)))
    return list(subjects), out


def lm_features(
    backend: ScoringBackend, cache: lms.ScoreCache, subjects: list[tuple[str, ...]]
) -> dict[str, np.ndarray]:
    objects = sorted({o for s in subjects for o in s})
    start = time.perf_counter()

    def progress(what: str) -> Callable[[int, int], None]:
        def show(i: int, n: int) -> None:
            print(f"  LM {what}: {i}/{n} ({time.perf_counter() - start:.0f} s)", flush=True)

        return show

    lms.score_cached(backend, cache, lms.object_prompt_groups(objects, ROOMS), progress("objects"))
    groups = lms.room_prompt_groups(subjects, ROOMS, backend.tokenizer)
    lms.score_cached(backend, cache, groups, progress("room prompts"))
    arr = lms.room_score_arrays(cache, subjects, ROOMS, backend.tokenizer)
    table, cf = lms.object_score_arrays(cache, objects, ROOMS)
    feats = {
        "lm.sentence_mean": arr["sentence_mean"],
        "lm.room_loglik": arr["room_loglik"],
        "lm.room_mean": arr["room_mean"],
        "lm.calibrated": rc.contextual_calibration(arr["room_loglik"], arr["cf_loglik"]),
        "lm.prefix": arr["prefix"],
        "lm.prefix_cal": rc.contextual_calibration(arr["prefix"], arr["cf_prefix"]),
    }
    per_obj_cal = {o: rc.log_softmax(v - cf) for o, v in table.items()}
    per_obj_raw = {o: rc.log_softmax(v) for o, v in table.items()}
    feats["lm.nb"] = rc.naive_bayes_scores(subjects, per_obj_cal)
    feats["lm.nb_raw"] = rc.naive_bayes_scores(subjects, per_obj_raw)
    return feats


class VectorCache:
    """text -> embedding vector, persisted as .npz, so reruns encode only new texts."""

    def __init__(self, scorer: EmbeddingScorer, path: Path) -> None:
        self.scorer, self.path = scorer, path
        self.vectors: dict[str, np.ndarray] = {}
        if path.is_file():
            with np.load(path, allow_pickle=False) as z:
                self.vectors = dict(zip(z["texts"].tolist(), z["vectors"], strict=True))

    def encode(self, texts: Sequence[str]) -> np.ndarray:
        todo = [t for t in dict.fromkeys(texts) if t not in self.vectors]
        if todo:
            self.vectors.update(zip(todo, self.scorer.encode(todo), strict=True))
        return np.stack([self.vectors[t] for t in texts])

    def save(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        texts = list(self.vectors)
        tmp = self.path.with_name(self.path.stem + ".tmp.npz")
        np.savez(tmp, texts=np.asarray(texts), vectors=np.stack([self.vectors[t] for t in texts]))
        tmp.replace(self.path)


def emb_features(encoder: VectorCache, subjects: list[tuple[str, ...]]) -> dict[str, np.ndarray]:
    """Cosine features "emb.{subject text}.{room text}" (rows: subjects), ".ens" = mean over
    the room texts, "emb.all.ens" = mean over every pair; each with its content-free row
    (suffix ".cf", the subject text with the objects "things"). Per object:
    "emb.obj.{subject text}" = mean over a subject's objects of the one-object cosine with the
    room-text ensemble."""
    feats: dict[str, np.ndarray] = {}
    rooms = {k: [t.format(room=r) for r in ROOMS] for k, t in EMB_ROOM_TEXTS.items()}
    labels = {k: encoder.encode(t) for k, t in rooms.items()}
    objects = sorted({o for s in subjects for o in s})
    for sk, st in EMB_SUBJECT_TEXTS.items():
        vecs = encoder.encode([st.format(objects=join_objects(s)) for s in subjects])
        free = encoder.encode([st.format(objects=EMB_CONTENT_FREE)])
        for rk, lab in labels.items():
            feats[f"emb.{sk}.{rk}"] = vecs @ lab.T
            feats[f"emb.{sk}.{rk}.cf"] = (free @ lab.T)[0]
        feats[f"emb.{sk}.ens"] = np.mean([feats[f"emb.{sk}.{rk}"] for rk in rooms], axis=0)
        feats[f"emb.{sk}.ens.cf"] = np.mean([feats[f"emb.{sk}.{rk}.cf"] for rk in rooms], axis=0)
        ovec = encoder.encode([st.format(objects=o) for o in objects])
        ocos = np.mean([ovec @ lab.T for lab in labels.values()], axis=0)
        per = dict(zip(objects, ocos, strict=True))
        feats[f"emb.obj.{sk}"] = np.stack([np.mean([per[o] for o in s], axis=0) for s in subjects])
        feats[f"emb.obj.{sk}.cf"] = feats[f"emb.{sk}.ens.cf"]
    for suffix in ("", ".cf"):
        feats[f"emb.all.ens{suffix}"] = np.mean(
            [feats[f"emb.{sk}.ens{suffix}"] for sk in EMB_SUBJECT_TEXTS], axis=0
        )
    return feats


def counted_naive_bayes(
    subjects: list[tuple[str, ...]], tuning: list[SetData], laplace: float = 1.0
) -> np.ndarray:
    """Reference only: naive Bayes with object counts and room frequencies counted on the
    tuning rooms (Laplace smoothing; objects never seen in tuning are ignored)."""
    counts: dict[str, np.ndarray] = {}
    prior = np.full(len(ROOMS), laplace)
    for d in tuning:
        for row, truth in zip(d.index, d.truth, strict=True):
            prior += truth
            for o in subjects[row]:
                counts.setdefault(o, np.zeros(len(ROOMS)))
                counts[o] += truth
    totals = sum(counts.values()) + laplace * len(counts)
    log_like = {o: np.log((c + laplace) / totals) for o, c in counts.items()}
    log_prior = np.log(prior / prior.sum())
    return np.stack(
        [
            log_prior + sum((log_like[o] for o in s if o in log_like), np.zeros(len(ROOMS)))
            for s in subjects
        ]
    )


def prior_only(subjects: list[tuple[str, ...]], tuning: list[SetData]) -> np.ndarray:
    """Reference: the tuning rooms' room frequencies (add-one), whatever the objects."""
    counts = np.ones(len(ROOMS)) + sum(d.truth.sum(axis=0) for d in tuning)
    return np.tile(np.log(counts / counts.sum()), (len(subjects), 1))


def member_array(feats: dict[str, np.ndarray], name: str) -> np.ndarray:
    if name.endswith(":cal"):
        base = name[: -len(":cal")]
        return rc.contextual_calibration(feats[base], feats[base + ".cf"])
    return feats[name]
