"""Fitted numbers of the room query: one inverse temperature and one offset per default room,
per classifier, fitted on real homes.

Fitted by bench/eval_real_rooms.py (`--fit`) on the real tuning rooms only: the 673 rooms of
the 7 types in the 60 tuning buildings of the Gibson 3D Scene Graph medium split (building
split with seed 20261222, docs/results/2026-12-22-real-room-scoring/), by the mean negative
log-likelihood of the true room (scipy L-BFGS-B, offsets centred to mean 0). Nothing was
fitted on the validation buildings or the ProcTHOR sets.

The offsets b_r are a room prior learned from real rooms together with the correction of
the classifier's bias for or against room names (`equations.with_room_offsets`). A label a
request adds that is not one of the default rooms gets offset 0 (the mean). They apply to the
room query only; M(target) and the goal query use the scale alone.

Label weights w(o, r) (`equations.with_label_weights`) are fitted the same way, together with
their own scale and offsets, by bench/fit_label_weights.py, for the default embedding model
only, and shipped as data/label_weights/<model>.json (`LABEL_WEIGHTED`). They exist for the
labels seen in at least a few real tuning rooms (COCO-style names: chair, couch, book, ...);
any other label has none and is scored by the embedding alone. Setting `label_weights` off
serves the zero-shot numbers (`EMBEDDING`).

Partial views (a request's `view` "partial": the objects seen so far of a room, as an agent's
frontier window or map region holds them) have their own label-weighted fit, shipped as
data/label_weights/<model>.partial-view.json (`PARTIAL_VIEW`) by bench/fit_partial_views.py:
fitted on whole real tuning rooms and random views of them. The whole-room fit reads few
objects as a hallway (hallways hold few objects); on a partial view few objects means little
seen, not a small room. A model without a partial-view fit (or `label_weights` off) serves
its whole-room numbers for partial views too.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources


@dataclass(frozen=True)
class RoomCalibration:
    """score(r | O) = scale * sum_o row_o(r) + offsets[r] (offset 0 for other labels)."""

    scale: float
    offsets: Mapping[str, float] = field(default_factory=dict)
    # w(o, r): object label -> room label -> weight (rooms of the fit only; others 0).
    label_weights: Mapping[str, Mapping[str, float]] = field(default_factory=dict)

    def offsets_for(self, labels: Sequence[str]) -> list[float]:
        return [float(self.offsets.get(label, 0.0)) for label in labels]

    def label_weight_rows(self, objects: Sequence[str], labels: Sequence[str]) -> list[list[float]]:
        """One row of w(o, r) over `labels` per object that has fitted weights."""
        return [
            [float(self.label_weights[o].get(label, 0.0)) for label in labels]
            for o in objects
            if o in self.label_weights
        ]


LABEL_WEIGHTS_DIR = "label_weights"  # package data: room_reasoner/data/label_weights/
PARTIAL_VIEW_SUFFIX = ".partial-view"  # <model>.partial-view.json: the fit for partial views


def shipped_fits_digest() -> str:
    """16 hex digits of sha256 over the packaged label-weight fits (names and bytes, in name
    order): it changes whenever a fit is shipped again, so an evaluation that resumes can tell
    (nav_agent.eval.run_settings)."""
    folder = resources.files("room_reasoner").joinpath("data", LABEL_WEIGHTS_DIR)
    digest = hashlib.sha256()
    for entry in sorted((e for e in folder.iterdir() if e.is_file()), key=lambda e: e.name):
        digest.update(entry.name.encode() + b"\0" + entry.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def load_label_weighted(model: str) -> RoomCalibration | None:
    """The fitted calibration with label weights shipped for `model`, or None."""
    path = resources.files("room_reasoner").joinpath("data", LABEL_WEIGHTS_DIR, f"{model}.json")
    if not path.is_file():
        return None
    data = json.loads(path.read_text())
    rooms = data["rooms"]
    return RoomCalibration(
        scale=float(data["scale"]),
        offsets={r: float(b) for r, b in zip(rooms, data["offsets"], strict=True)},
        label_weights={
            o: {r: float(w) for r, w in zip(rooms, ws, strict=True)}
            for o, ws in data["label_weights"].items()
        },
    )


# LM backends, mode object_nb: per-token rows log P(" {r}." | "A {o} is usually found in the")
# / |tokens of " {r}."| (`equations.per_token_row`), fitted for the packaged SmolLM2-135M
# (another LM gets the same numbers unless refitted with the bench script).
LM_OBJECT_NB = RoomCalibration(
    scale=1.4711,
    offsets={
        "living room": -0.7973,
        "bedroom": -0.1477,
        "bathroom": 0.2668,
        "kitchen": -4.5482,
        "dining room": -0.5429,
        "office": 2.0443,
        "hallway": 3.7251,
    },
)
# Embedding backend: rows cos("a {o}", r) averaged over the room texts
# (runtime.embedding_classifier), per packaged model; a local model folder gets the default
# model's numbers.
EMBEDDING: dict[str, RoomCalibration] = {
    "all-mpnet-base-v2": RoomCalibration(
        scale=17.1512,
        offsets={
            "living room": -0.5723,
            "bedroom": 0.4926,
            "bathroom": -0.8862,
            "kitchen": -1.7395,
            "dining room": -3.0324,
            "office": 2.2761,
            "hallway": 3.4616,
        },
    ),
    "all-MiniLM-L6-v2": RoomCalibration(
        scale=14.9444,
        offsets={
            "living room": 1.7814,
            "bedroom": 0.2383,
            "bathroom": -1.0525,
            "kitchen": -2.3062,
            "dining room": -3.1612,
            "office": 1.6730,
            "hallway": 2.8272,
        },
    ),
}
# Embedding backend with fitted label weights (setting label_weights, the default), per
# packaged model that has a fit shipped.
LABEL_WEIGHTED: dict[str, RoomCalibration] = {
    m: c for m in EMBEDDING if (c := load_label_weighted(m)) is not None
}
# Embedding backend, partial views (request `view` "partial"), per packaged model with a fit.
PARTIAL_VIEW: dict[str, RoomCalibration] = {
    m: c for m in EMBEDDING if (c := load_label_weighted(m + PARTIAL_VIEW_SUFFIX)) is not None
}


def fitted_model(model: str, default_model: str) -> str:
    """The model whose numbers serve `model`: itself when it has a fit, else (a local
    folder) `default_model`."""
    return model if model in EMBEDDING or model in LABEL_WEIGHTED else default_model


def room_calibration(model: str, label_weights: bool, default_model: str) -> RoomCalibration:
    """The numbers the embedding classifier serves for `model`: its label-weighted fit when
    `label_weights` is on and one is shipped, else its zero-shot fit; a model with neither (a
    local folder) gets `default_model`'s numbers by the same rule."""
    model = fitted_model(model, default_model)
    if label_weights and model in LABEL_WEIGHTED:
        return LABEL_WEIGHTED[model]
    return EMBEDDING[model]


def partial_view_calibration(
    model: str, label_weights: bool, default_model: str
) -> RoomCalibration | None:
    """The partial-view fit served for `model` (same fallback as `room_calibration`), or None
    when there is none (the whole-room numbers then serve partial views)."""
    return PARTIAL_VIEW.get(fitted_model(model, default_model)) if label_weights else None
