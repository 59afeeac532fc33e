"""The corrections of the room-name prior (domain.equations) and the fitted calibrations
(domain.calibration): each formula on numbers worked by hand."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from reasoner_paths import RECORDS

from room_reasoner.config import DEFAULT_ROOMS
from room_reasoner.domain import calibration, equations

RECORD = RECORDS / "2026-12-22-real-room-scoring" / "results.json"


def lsm(x: list[float]) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64)
    return a - np.log(np.exp(a).sum())


def test_debiased_row_divides_out_the_content_free_row() -> None:
    row, free = [-2.0, -5.0, -3.0], [-1.0, -6.0, -3.0]
    assert np.allclose(equations.debiased_row(row, free), lsm([-1.0, 1.0, 0.0]))
    # a room the LM likes whatever the object loses its head start
    assert np.argmax(equations.debiased_row(row, free)) == 1 != np.argmax(row)


def test_per_token_row_divides_by_the_token_count() -> None:
    got = equations.per_token_row([-7.0, -4.0, -3.0], [2, 1, 0])
    assert np.allclose(got, lsm([-3.5, -4.0, -3.0]))  # a count of 0 counts as 1


def test_phrasing_ensemble_is_the_mean_probability_of_the_phrasings() -> None:
    rows = [[-1.0, -3.0], [-2.0]]
    free = [[0.5, -0.5], [0.0]]
    want = lsm([math.log((math.exp(-1.5) + math.exp(-2.5)) / 2), -2.0])
    assert np.allclose(equations.phrasing_ensemble_row(rows, free), want)
    with pytest.raises(ValueError):
        equations.phrasing_ensemble_row(rows, free[:1])


def test_template_ensemble_is_the_renormalised_mean() -> None:
    rows = [lsm([0.0, 1.0]).tolist(), lsm([2.0, 0.0]).tolist()]
    want = lsm(list(np.mean(rows, axis=0)))
    assert np.allclose(equations.template_ensemble_row(rows), want)


def test_room_offsets_and_product_of_experts() -> None:
    assert equations.with_room_offsets([1.0, 2.0], [0.5, -1.0]) == [1.5, 1.0]
    with pytest.raises(ValueError):
        equations.with_room_offsets([1.0, 2.0], [0.5])
    got = equations.product_of_experts([[1.0, 0.0, 3.0], [0.0, 2.0, 1.0]], [2.0, 0.5])
    assert np.allclose(got, [2.0, 1.0, 6.5])
    with pytest.raises(ValueError, match="2 experts but 1 weights"):
        equations.product_of_experts([[1.0], [2.0]], [1.0])
    with pytest.raises(ValueError, match="2 experts but 3 weights"):
        equations.product_of_experts([[1.0, 0.0], [2.0, 0.0]], [1.0, 1.0, 1.0])


def test_offsets_cover_the_default_rooms_and_give_other_labels_zero() -> None:
    for cal in (calibration.LM_OBJECT_NB, *calibration.EMBEDDING.values()):
        assert set(cal.offsets) == set(DEFAULT_ROOMS)
        assert abs(sum(cal.offsets.values())) < 1e-3  # centred when fitted
        assert cal.offsets_for(["office", "closet"]) == [cal.offsets["office"], 0.0]


def test_calibrations_are_the_recorded_fit() -> None:
    """The committed numbers are those bench/eval_real_rooms.py --fit wrote in the record."""
    if not RECORD.is_file():
        pytest.skip(f"no record at {RECORD}")
    results = json.loads(RECORD.read_text())["results"]
    fits = {
        "packaged/object_nb": calibration.LM_OBJECT_NB,
        "embedding/all-mpnet-base-v2, zero-shot (label weights off)": calibration.EMBEDDING[
            "all-mpnet-base-v2"
        ],
        "embedding/all-MiniLM-L6-v2": calibration.EMBEDDING["all-MiniLM-L6-v2"],
    }
    for name, cal in fits.items():
        fitted = results[name]["fitted"]
        assert abs(fitted["scale"] - cal.scale) < 0.01 * cal.scale, name
        for room, b in fitted["offsets"].items():
            assert abs(b - cal.offsets[room]) < 0.02, (name, room)


def test_label_weights_add_one_row_per_weighted_object() -> None:
    assert equations.with_label_weights([1.0, 2.0], []) == [1.0, 2.0]
    got = equations.with_label_weights([1.0, 2.0], [[0.5, -1.0], [0.25, 3.0]])
    assert got == [1.75, 4.0]
    with pytest.raises(ValueError, match="weight row of 3 for 2 labels"):
        equations.with_label_weights([1.0, 2.0], [[0.0, 0.0, 0.0]])


def test_label_weight_rows_cover_weighted_labels_only() -> None:
    cal = calibration.RoomCalibration(
        scale=1.0,
        offsets={},
        label_weights={"chair": {"office": 0.5, "kitchen": -0.25}, "book": {"office": 1.0}},
    )
    rows = cal.label_weight_rows(["chair", "hoverboard", "book"], ["office", "kitchen", "closet"])
    assert rows == [[0.5, -0.25, 0.0], [1.0, 0.0, 0.0]]


def test_shipped_label_weights_are_the_chosen_cross_validated_fit() -> None:
    """The packaged file is what bench/fit_label_weights.py chose on the tuning buildings."""
    from room_reasoner.domain.labels import normalize_label

    cal = calibration.LABEL_WEIGHTED["all-mpnet-base-v2"]
    assert set(cal.offsets) == set(DEFAULT_ROOMS) and abs(sum(cal.offsets.values())) < 1e-3
    assert len(cal.label_weights) >= 20
    for label, row in cal.label_weights.items():
        assert normalize_label(label) == label  # the form requests are matched in
        assert set(row) == set(DEFAULT_ROOMS) and all(math.isfinite(w) for w in row.values())
    cv = RECORD.parent / "label_weights" / "cv.json"
    if not cv.is_file():
        pytest.skip(f"no record at {cv}")
    record = json.loads(cv.read_text())
    chosen = record["candidates"][record["chosen"]]["params"]
    assert abs(chosen["scale"] - cal.scale) < 1e-4
    assert np.allclose(chosen["offsets"], [cal.offsets[r] for r in DEFAULT_ROOMS], atol=1e-4)
    weights = dict(zip(record["vocab"], chosen["W"], strict=True))
    assert set(weights) == set(cal.label_weights)
    for label, row in weights.items():
        assert np.allclose(row, [cal.label_weights[label][r] for r in DEFAULT_ROOMS], atol=1e-5)
