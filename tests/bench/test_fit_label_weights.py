"""bench/fit_label_weights.py: the penalised fit recovers a label that names a room, the
penalty shrinks it, folds keep a building together, and the rule picks the best eligible."""

from __future__ import annotations

import numpy as np
from fit_label_weights import Features, building_folds, choose, fit, predict
from room_sets import LabelledRoom, RoomSet

from room_reasoner.config import DEFAULT_ROOMS


def _synthetic(n: int = 140) -> Features:
    rng = np.random.default_rng(0)
    truth = rng.integers(0, 7, size=n)
    E = rng.normal(scale=0.05, size=(n, 7))  # an uninformative embedding
    B = np.zeros((n, 2))
    B[:, 0] = truth == 5  # label 0 present exactly in the offices
    B[:, 1] = rng.integers(0, 2, size=n)  # label 1: noise
    M = np.zeros((n, 7), dtype=bool)
    M[np.arange(n), truth] = True
    return Features(E, B, M)


def test_fit_learns_the_label_that_names_a_room_and_the_penalty_shrinks_it() -> None:
    f = _synthetic()
    weak = fit(f, 0.003)["W"]
    strong = fit(f, 0.3)["W"]
    office = list(DEFAULT_ROOMS).index("office")
    assert weak[0, office] == weak[0].max() and weak[0, office] > 1.0
    assert abs(strong[0, office]) < weak[0, office]
    assert np.abs(weak[1]).max() < 0.5 * weak[0, office]
    P = predict(fit(f, 0.003), f)
    assert np.all(P[f.B[:, 0] == 1].argmax(1) == office)
    assert fit(f, None)["W"].size == 0
    assert abs(fit(f, 0.003)["offsets"].sum()) < 1e-9


def test_folds_keep_each_building_together() -> None:
    rooms = tuple(LabelledRoom(frozenset({"office"}), ("book",), f"b{i % 12}") for i in range(48))
    folds = building_folds(RoomSet("real-tuning", "tuning", rooms, ""))
    for b in {r.where for r in rooms}:
        assert len({int(k) for r, k in zip(rooms, folds, strict=True) if r.where == b}) == 1
    assert set(folds.tolist()) == set(range(5))


def _cand(top1: float, recall: float, hits: list[float]) -> dict:
    col = {"top1": top1, "recall": {"office": recall}, "hits": hits}
    return {
        "columns": {"real-tuning (out-of-fold)": col, "large/agent": col, "dev-train/agent": col}
    }


def test_rule_takes_the_best_eligible_candidate() -> None:
    base = [1.0, 0.0, 1.0, 0.0] * 10
    results = {
        "candidates": {
            "none": _cand(0.5, 0.2, base),
            "lambda 0.003": _cand(0.9, 0.3, [1.0] * 40),  # best, but office < 0.40
            "lambda 0.01": _cand(0.7, 0.5, [1.0] * 40),
            "lambda 0.03": _cand(0.6, 0.5, [1.0] * 40),
        }
    }
    assert choose(results) == "lambda 0.01"
    assert results["candidates"]["lambda 0.003"]["eligible"] is False
