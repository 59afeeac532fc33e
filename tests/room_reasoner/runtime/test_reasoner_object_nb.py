"""The default scoring mode object_nb: its formula, the persistent per-object score table,
and the classifier over a real (tiny) LM."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from reasoner_fakes import CountingBackend
from reasoner_paths import RECORDS

from room_reasoner.config import DEFAULT_ROOMS, DEFAULT_SCORING, Settings
from room_reasoner.domain import equations
from room_reasoner.domain.calibration import LM_OBJECT_NB
from room_reasoner.domain.prompts import target_room_prompt
from room_reasoner.inprocess import InProcessReasoner
from room_reasoner.runtime.batcher import MicroBatcher
from room_reasoner.runtime.object_nb import ObjectNBClassifier
from room_reasoner.runtime.score_table import ScoreTable, table_key

STUDY = RECORDS / "2026-12-16-room-classifier-study" / "results.json"


class RevisionedBackend(CountingBackend):
    """The tiny GPT-2 with a known revision, so its score table may persist."""

    def info(self) -> dict[str, Any]:
        return {**super().info(), "revision": "test-rev"}


def test_default_mode_is_object_nb() -> None:
    assert DEFAULT_SCORING == "object_nb" and Settings().scoring == "object_nb"


def test_object_nb_score_is_scaled_sum_of_per_object_log_softmax() -> None:
    rows = [[-1.0, -2.0, -4.0], [-3.0, -1.0, -2.0]]
    want = 0.5 * sum(np.asarray(r) - np.log(np.exp(r).sum()) for r in rows)
    got = equations.object_nb_score(rows, scale=0.5)
    assert np.allclose(got, want)
    # The scale changes the spread, not the order.
    assert np.argmax(equations.object_nb_score(rows)) == np.argmax(want)
    with pytest.raises(ValueError):
        equations.object_nb_score([])


def test_fitted_scales_are_the_study_s() -> None:
    """The named constants are the numbers fitted in the room-classifier study."""
    study = json.loads(STUDY.read_text())
    fitted = {c["name"]: c["weights"] for c in study["candidates"]}
    assert study["chosen"] == "LM per-object NB (uncalibrated) + T"
    assert abs(fitted[study["chosen"]][0] - equations.OBJECT_NB_SCALE) < 1e-4


def test_embedding_object_score_is_scaled_sum_of_cosines() -> None:
    got = equations.embedding_object_score([[0.1, 0.5], [0.3, 0.1]], scale=10.0)
    assert np.allclose(got, [4.0, 6.0])
    with pytest.raises(ValueError):
        equations.embedding_object_score([], scale=1.0)


def test_score_table_persists_and_rejects_other_files(tmp_path: Path) -> None:
    identity = ["hf", "m", "rev", "A {target} is usually found in the {room}."]
    table = ScoreTable.in_dir(identity, tmp_path)
    assert table.missing(["bed", "bed"], ["bedroom", "kitchen"]) == [
        ("bed", "bedroom"),
        ("bed", "kitchen"),
    ]
    table.add({("bed", "bedroom"): -1.5, ("bed", "kitchen"): -4.0})
    path = tmp_path / f"{table_key(identity)}.json"
    again = ScoreTable.in_dir(identity, tmp_path)
    assert again.rows(["bed"], ["kitchen", "bedroom"]) == [[-4.0, -1.5]]
    assert again.missing(["bed", "sofa"], ["bedroom"]) == [("sofa", "bedroom")]
    again.forget()  # a benchmark's cold start: memory emptied, the file kept
    assert len(again) == 0 and again.get("bed", "kitchen") is None
    assert ScoreTable.in_dir(identity, tmp_path).get("bed", "kitchen") == -4.0
    # another model never reads this table (different key, different file)
    assert ScoreTable.in_dir(["hf", "other", "rev", identity[3]], tmp_path).missing(
        ["bed"], ["bedroom"]
    ) == [("bed", "bedroom")]
    # a file with another key in it, or a broken one, is ignored and rebuilt
    raw = json.loads(path.read_text())
    path.write_text(json.dumps({**raw, "key": "0" * 16}))
    assert len(ScoreTable(identity, path)) == 0
    path.write_text("{not json")
    broken = ScoreTable(identity, path)
    assert len(broken) == 0
    broken.add({("sofa", "living room"): -0.5})
    assert ScoreTable(identity, path).get("sofa", "living room") == -0.5


def _classifier(backend: CountingBackend, table_dir: Path | None) -> ObjectNBClassifier:
    backend.load()
    batcher = MicroBatcher(
        backend.score, max_sentences=64, window_ms=0.0, max_queue=8, retry_after_s=1
    )
    return ObjectNBClassifier(backend, batcher=batcher, table_dir=table_dir)


def test_classifier_scores_each_object_once_and_reuses_the_disk_table(
    tiny_gpt2: Any, tmp_path: Path
) -> None:
    rooms = list(DEFAULT_ROOMS)
    first = RevisionedBackend(*tiny_gpt2)
    clf = _classifier(first, tmp_path)
    scores = clf.label_scores("room", [("bed", "lamp"), ("lamp",)], rooms)
    assert first.prompts_scored == 2 * len(rooms)  # bed and lamp, once each
    # the formula: the scaled sum of each object's log-softmax over its own prompts' scores
    # over per-token rows, plus the fitted room offsets
    raw = {o: first.score([target_room_prompt(o, r) for r in rooms]) for o in ("bed", "lamp")}
    rows = {o: [s.cont_logprob for s in raw[o]] for o in raw}
    tokens = [s.cont_tokens for s in raw["bed"]]
    assert tokens != [1] * len(rooms)  # "living room." is more than one token

    def want(objs: list[str]) -> list[float]:
        per_token = [equations.per_token_row(rows[o], tokens) for o in objs]
        score = equations.object_nb_score(per_token, LM_OBJECT_NB.scale)
        return equations.with_room_offsets(score, LM_OBJECT_NB.offsets_for(rooms))

    assert np.allclose(scores[0], want(["bed", "lamp"]), atol=1e-5)
    assert np.allclose(scores[1], want(["lamp"]), atol=1e-5)
    # the target query reads the same table, unscaled
    (target,) = clf.label_scores("target", [("bed",)], rooms)
    assert np.allclose(target, equations.log_softmax(rows["bed"]), atol=1e-5)
    clf.close()
    # a restarted service (new backend object, same model) scores only the new object
    second = RevisionedBackend(*tiny_gpt2)
    clf2 = _classifier(second, tmp_path)
    again = clf2.label_scores("room", [("bed", "lamp"), ("bed", "sofa")], rooms)
    assert second.prompts_scored == len(rooms)
    assert np.allclose(again[0], scores[0], atol=1e-9)
    clf2.close()
    # a table read whole from disk learns the token counts from the content-free prompts
    third = RevisionedBackend(*tiny_gpt2)
    clf3 = _classifier(third, tmp_path)
    assert np.allclose(clf3.label_scores("room", [("bed", "lamp")], rooms)[0], scores[0])
    assert third.prompts_scored == len(rooms)  # the 7 content-free prompts, once
    clf3.close()


def test_in_memory_model_keeps_its_table_in_memory(tiny_gpt2: Any, tmp_path: Path) -> None:
    clf = _classifier(CountingBackend(*tiny_gpt2), tmp_path)
    clf.label_scores("object", [("bed",)], ["chair", "sofa"])
    clf.close()
    assert list(tmp_path.iterdir()) == []


def test_service_default_answers_with_object_nb(tiny_gpt2: Any, tmp_path: Path) -> None:
    backend = CountingBackend(*tiny_gpt2)
    with InProcessReasoner(Settings(backend="hf", cache_dir=tmp_path), backend=backend) as r:
        assert r.info()["scoring"] == "object_nb"
        body = {"frontiers": [{"objects": ["bed", "lamp"]}, {"objects": []}]}
        out = r.room_distribution(body)
        assert out["scoring"] == "object_nb"
        assert math.isclose(sum(out["distributions"][0]), 1.0, abs_tol=1e-9)
        assert out["distributions"][1] == [1 / len(DEFAULT_ROOMS)] * len(DEFAULT_ROOMS)
        calls = backend.calls
        # a repeated decision over known objects costs no LM call
        r.affinity({"target": "bed", "frontiers": [{"objects": ["lamp", "bed"]}]})
        assert backend.calls == calls
