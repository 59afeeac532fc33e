"""bench/fit_partial_views.py: the views of a room, the weighting of whole rooms against their
views, the out-of-fold split and the rule."""

from __future__ import annotations

import json

import fit_partial_views as fpv
import numpy as np
import pytest
from fit_label_weights import Features, fit
from room_sets import LabelledRoom, RoomSet

ROOMS = (
    LabelledRoom(frozenset({"kitchen"}), ("oven", "sink", "oven", "fridge", "cup"), "b1"),
    LabelledRoom(frozenset({"hallway"}), ("shoe",), "b2"),  # one object: no views
    LabelledRoom(frozenset({"bathroom"}), ("toilet", "sink"), "b2"),
)


def test_views_are_sub_lists_of_the_distinct_objects() -> None:
    views, owner = fpv.room_views(RoomSet("t", "tuning", ROOMS, ""), 20, seed=1)
    assert owner.tolist() == [0] * 20 + [2] * 20
    for view, i in zip(views.rooms, owner, strict=True):
        distinct = set(ROOMS[i].objects)
        assert 1 <= len(view.objects) < len(distinct) and set(view.objects) <= distinct
        assert len(set(view.objects)) == len(view.objects) and view.truth == ROOMS[i].truth
    sizes = {len(v.objects) for v, i in zip(views.rooms, owner, strict=True) if i == 0}
    assert sizes == {1, 2, 3}  # 4 distinct objects: sizes 1 .. 3
    again, _ = fpv.room_views(RoomSet("t", "tuning", ROOMS, ""), 20, seed=1)
    assert again.rooms == views.rooms


def _features(n: int, kind: int, evidence: float) -> Features:
    """n rows of true room `kind` whose summed cosines favour room 0 by `evidence`."""
    E = np.zeros((n, 7))
    E[:, 0] = evidence
    M = np.zeros((n, 7), dtype=bool)
    M[:, kind] = True
    return Features(E, np.zeros((n, 1)), M)


def test_views_share_moves_the_fit_towards_the_views() -> None:
    # whole rooms are hallways (room 6), their views kitchens (room 3): the share decides
    full, views = _features(10, 6, 0.0), _features(40, 3, 0.0)
    owner = np.repeat(np.arange(10), 4)
    alone = fpv.fit_with_views(full, views, owner, 0.003, 0.0)
    assert np.allclose(alone["offsets"], fit(full, 0.003)["offsets"])
    mostly_views = fpv.fit_with_views(full, views, owner, 0.003, 0.75)
    assert mostly_views["offsets"].argmax() == 3
    assert fpv.fit_with_views(full, views, owner, 0.003, 0.25)["offsets"].argmax() == 6


def _fold_features(folds: np.ndarray) -> Features:
    """Row i is room folds[i] and carries a label present in that fold's rows only."""
    n = folds.size
    M = np.zeros((n, 7), dtype=bool)
    M[np.arange(n), folds] = True
    B = np.zeros((n, fpv.FOLDS))
    B[np.arange(n), folds] = 1.0
    return Features(np.zeros((n, 7)), B, M)


def test_out_of_fold_predicts_each_row_from_the_other_folds() -> None:
    folds = np.arange(20) % fpv.FOLDS  # room k and label k live in fold k alone
    owner = np.repeat(np.arange(20), 2)
    full, views = _fold_features(folds), _fold_features(folds[owner])
    P_full, P_views = fpv.out_of_fold(full, views, owner, folds, 0.003, 0.5)
    assert P_full.shape == (20, 7) and np.allclose(P_views.sum(1), 1.0)
    # had a row's own fold been fitted, its label would name its room; out of fold it cannot
    assert not np.any(P_full.argmax(1) == folds) and not np.any(P_views.argmax(1) == folds[owner])
    inside = fpv.predict(fpv.fit_with_views(full, views, owner, 0.003, 0.5), full)
    assert np.all(inside.argmax(1) == folds)


def _cand(tops: list[float], recall: float) -> dict:
    cols = [fpv.FULL_OOF, fpv.VIEWS_OOF, *fpv.AGENT_TUNING]
    out = {c: {"top1": t, "recall": {"hallway": 0.9}} for c, t in zip(cols, tops, strict=True)}
    out[fpv.FULL_OOF]["recall"] = {"hallway": recall, "office": 0.8}
    return {"columns": out}


def test_rule_takes_the_best_mean_among_candidates_recalling_every_whole_room_type() -> None:
    results = {
        "candidates": {
            "today": _cand([0.9, 0.5, 0.8, 0.8], 0.6),
            "views": _cand([0.9, 0.7, 0.8, 0.8], 0.39),  # better mean, hallway below 0.40
            "some views": _cand([0.88, 0.6, 0.8, 0.8], 0.45),
        }
    }
    assert fpv.choose(results) == "some views"
    assert results["candidates"]["views"]["eligible"] is False
    assert results["candidates"]["today"]["mean_top1"] == pytest.approx(0.75)
    with pytest.raises(fpv.NoEligibleFit, match="no candidate"):
        fpv.choose({"candidates": {"views": _cand([0.9, 0.7, 0.8, 0.8], 0.1)}})


def _views_cand(share: float, nll: list[float], hallway: float = 0.5) -> dict:
    cols = [fpv.VIEWS_OOF, *fpv.AGENT_TUNING]
    out: dict = {"share": share, "columns": {c: {"nll": x} for c, x in zip(cols, nll, strict=True)}}
    out["columns"][fpv.VIEWS_OOF]["recall"] = {"bedroom": 0.9, "hallway": hallway}
    return out


def test_partial_rule_takes_the_lowest_views_nll_among_fits_that_recall_every_type() -> None:
    results = {
        "candidates": {
            "today": _views_cand(0.0, [0.1, 0.1, 0.1]),  # best NLL, but no views: not a candidate
            "half": _views_cand(0.5, [1.0, 0.4, 0.3]),
            "views": _views_cand(1.0, [0.8, 0.5, 0.3]),
            "blind": _views_cand(1.0, [0.5, 0.3, 0.2], hallway=0.39),  # best NLL, blind
        }
    }
    assert fpv.choose_partial(results) == "views"
    assert results["candidates"]["half"]["views_nll"] == pytest.approx(1.7 / 3)
    assert results["candidates"]["blind"]["views_eligible"] is False
    for c in results["candidates"].values():
        c["columns"][fpv.VIEWS_OOF]["recall"]["hallway"] = 0.0
    with pytest.raises(fpv.NoEligibleFit, match="no candidate with views"):
        fpv.choose_partial(results)


def test_no_eligible_fit_exits_2_with_the_table_and_ships_nothing(
    tmp_path, monkeypatch, capsys
) -> None:
    blind = _cand([0.9, 0.7, 0.8, 0.8], 0.1) | {"share": 0.5, "params": {"a": np.ones(2)}}
    blind["columns"][fpv.VIEWS_OOF] |= {"nll": 1.0}
    monkeypatch.setattr(fpv, "sets_and_cosines", lambda *a: ({}, {}))
    monkeypatch.setattr(fpv, "candidates", lambda sets, cos: {"candidates": {"blind": blind}})
    shipped: list = []
    monkeypatch.setattr(fpv, "ship", lambda *a: shipped.append(a))
    assert fpv.main(["--out", str(tmp_path), "--write"]) == 2
    assert "no candidate recalls every room type" in capsys.readouterr().err
    assert not (tmp_path / "fits.md").exists() and not shipped
    table = json.loads((tmp_path / "fits.json").read_text())
    assert table["candidates"]["blind"]["params"] == {"a": [1.0, 1.0]}


def test_validation_interval_resamples_whole_buildings() -> None:
    # one building all better, one all equal: resampling buildings, the mean is 0, 0.5 or 1
    diff = np.r_[np.ones(100), np.zeros(100)]
    mean, lo, hi = fpv.building_paired(diff, ["a"] * 100 + ["b"] * 100)
    assert mean == pytest.approx(0.5) and lo == 0.0 and hi == 1.0
    assert fpv.building_paired(np.ones(10), ["a"] * 10) == (1.0, 1.0, 1.0)


def test_the_shipped_partial_view_fit_is_the_records_eligible_choice() -> None:
    """The packaged partial-view fit is the candidate the record's fits.json chose, and that
    candidate recalls every room type on the tuning views (a fit blind to a type is not
    shipped)."""
    import json

    record = json.loads((fpv.DEFAULT_OUT / "fits.json").read_text())
    chosen = record["candidates"][record["chosen_partial"]]
    assert chosen["views_eligible"] is True
    recall = chosen["columns"][fpv.VIEWS_OOF]["recall"]
    assert min(recall.values()) >= fpv.MIN_RECALL and len(recall) == 7
    shipped = json.loads(fpv.partial_fit_path("all-mpnet-base-v2").read_text())["fit"]
    assert (shipped["lambda"], shipped["view_share"]) == (chosen["lambda"], chosen["share"])
