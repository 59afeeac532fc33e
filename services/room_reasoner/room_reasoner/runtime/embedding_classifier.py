"""The embedding backend's `RoomClassifier`: per-object cosines between sentence embeddings,
combined as in domain.equations.embedding_object_score (scoring mode object_nb), plus, for the
room query, the model's fitted per-room offsets and, with setting `label_weights` (the
default), its fitted per-label weights (domain.calibration.LABEL_WEIGHTED; off:
domain.calibration.EMBEDDING, zero-shot). A classifier built with `calibration` (the
partial-view fit, domain.calibration.PARTIAL_VIEW) serves those numbers instead.

The object side is "a {o}" (OBJECT_TEXT; the real-room study's choice on its tuning rooms,
docs/results/2026-12-22-real-room-scoring/); the label side is the mean cosine over LABEL_TEXTS
(the study's room-text ensemble). The same rows serve the three queries: "room" (labels are
rooms), "target" (the target is the one object; eq. 6's LM fallback) and "object" (labels are
goal categories; untuned there). Vectors are cached by the backend, so a decision over known
objects encodes nothing.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from room_reasoner.config import DEFAULT_EMBEDDING_MODEL
from room_reasoner.domain import equations
from room_reasoner.domain.calibration import RoomCalibration, room_calibration
from room_reasoner.domain.classifier import Query, ServedBy, Subject
from room_reasoner.runtime.backends.embedding import EmbeddingBackend

MODE = "object_nb"
# The text embedded for an object o.
OBJECT_TEXT = "a {o}"
# Label texts whose cosines are averaged (docs/results/2026-12-16-room-classifier-study:
# "room-text ensemble").
LABEL_TEXTS: tuple[str, ...] = (
    "{label}",
    "a {label}",
    "the {label}",
    "This is a {label}.",
    "a {label} in a house",
)


class EmbeddingClassifier:
    """RoomClassifier over an EmbeddingBackend (thread-safe: the backend locks its cache)."""

    def __init__(
        self,
        backend: EmbeddingBackend,
        label_weights: bool = True,
        calibration: RoomCalibration | None = None,
    ) -> None:
        self.backend = backend
        self.calibration: RoomCalibration = calibration or room_calibration(
            backend.model_id, label_weights, DEFAULT_EMBEDDING_MODEL
        )

    @property
    def served_by(self) -> ServedBy:
        return ServedBy(self.backend.name, self.backend.model_id, MODE)

    def object_cosines(self, objects: Sequence[str], labels: Sequence[str]) -> np.ndarray:
        """(len(objects), len(labels)) cosines, each averaged over LABEL_TEXTS."""
        texts = [t.format(label=lab) for t in LABEL_TEXTS for lab in labels]
        label_vecs = self.backend.encode(texts).reshape(len(LABEL_TEXTS), len(labels), -1)
        obj_vecs = self.backend.encode([OBJECT_TEXT.format(o=o) for o in objects])
        cos: np.ndarray = np.einsum("od,tld->ol", obj_vecs, label_vecs) / len(LABEL_TEXTS)
        return cos

    def label_scores(
        self, query: Query, subjects: Sequence[Subject], labels: Sequence[str]
    ) -> list[list[float]]:
        objects = list(dict.fromkeys(o for subject in subjects for o in subject))
        cos = self.object_cosines(objects, labels)
        rows = {o: [float(x) for x in cos[k]] for k, o in enumerate(objects)}
        scale = self.calibration.scale
        if query != "room":  # M(target) and the goal query: the scale alone
            return [
                equations.embedding_object_score([rows[o] for o in dict.fromkeys(s)], scale)
                for s in subjects
            ]
        offsets = self.calibration.offsets_for(labels)
        out = []
        for subject in subjects:
            objs = list(dict.fromkeys(subject))
            score = equations.embedding_object_score([rows[o] for o in objs], scale)
            score = equations.with_room_offsets(score, offsets)
            weights = self.calibration.label_weight_rows(objs, labels)
            out.append(equations.with_label_weights(score, weights))
        return out

    def close(self) -> None:
        """Nothing to release (the backend owns the model)."""
