"""The embedding classifier's fitted label weights: added to the room query only, for the
labels that have them, switchable by setting, environment variable and flag; end to end with
the packaged all-mpnet-base-v2."""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from typing import Any

import numpy as np
import pytest

from room_reasoner.config import DEFAULT_ROOMS, Settings
from room_reasoner.domain import calibration
from room_reasoner.errors import BackendConfigError
from room_reasoner.launch.cli import build_parser, settings_from_args
from room_reasoner.runtime.embedding_classifier import EmbeddingClassifier

MODEL = "all-mpnet-base-v2"


class HashedVectors:
    """A stand-in EmbeddingBackend: a fixed unit vector per text (seeded by its hash)."""

    name = "embedding"
    model_id = MODEL

    def encode(self, texts: Sequence[str]) -> np.ndarray:
        out = []
        for t in texts:
            seed = int.from_bytes(hashlib.sha256(t.encode()).digest()[:4], "little")
            v = np.random.default_rng(seed).normal(size=16)
            out.append(v / np.linalg.norm(v))
        return np.stack(out)


def _scores(label_weights: bool, query: Any, subjects: list[list[str]]) -> np.ndarray:
    clf = EmbeddingClassifier(HashedVectors(), label_weights=label_weights)  # type: ignore[arg-type]
    return np.asarray(clf.label_scores(query, subjects, list(DEFAULT_ROOMS)))


def test_room_query_adds_the_weights_of_weighted_labels_only() -> None:
    cal = calibration.LABEL_WEIGHTED[MODEL]
    assert "chair" in cal.label_weights and "hoverboard" not in cal.label_weights
    subjects = [["chair", "book"], ["hoverboard"]]
    got = _scores(True, "room", subjects)
    clf = EmbeddingClassifier(HashedVectors())  # type: ignore[arg-type]
    rooms = list(DEFAULT_ROOMS)
    for k, objs in enumerate(subjects):
        cos = clf.object_cosines(objs, rooms)
        want = cal.scale * cos.sum(0) + np.asarray(cal.offsets_for(rooms))
        want += sum(
            (
                np.asarray([cal.label_weights[o][r] for r in rooms])
                for o in objs
                if o in cal.label_weights
            ),
            np.zeros(len(rooms)),
        )
        assert np.allclose(got[k], want, atol=1e-9)
    zero_shot = calibration.EMBEDDING[MODEL]
    off = _scores(False, "room", subjects)
    cos = clf.object_cosines(["hoverboard"], rooms)
    assert np.allclose(off[1], zero_shot.scale * cos[0] + zero_shot.offsets_for(rooms))


def test_other_queries_use_the_scale_alone() -> None:
    for on in (True, False):
        cal = (calibration.LABEL_WEIGHTED if on else calibration.EMBEDDING)[MODEL]
        clf = EmbeddingClassifier(HashedVectors(), label_weights=on)  # type: ignore[arg-type]
        cos = clf.object_cosines(["chair"], list(DEFAULT_ROOMS))
        got = clf.label_scores("target", [["chair"]], list(DEFAULT_ROOMS))
        assert np.allclose(got[0], cal.scale * cos[0])


def test_the_switch_from_env_and_cli(monkeypatch: pytest.MonkeyPatch) -> None:
    assert Settings().label_weights is True
    assert Settings.from_env({"HRO_LABEL_WEIGHTS": "off"}).label_weights is False
    monkeypatch.delenv("HRO_LABEL_WEIGHTS", raising=False)
    off = build_parser().parse_args(["serve", "--no-label-weights"])
    assert settings_from_args(off).label_weights is False
    assert settings_from_args(build_parser().parse_args(["serve"])).label_weights is True


@pytest.mark.slow
def test_packaged_mpnet_end_to_end_with_and_without_label_weights() -> None:
    from room_reasoner.inprocess import InProcessReasoner
    from room_reasoner.runtime.backends import packaged_embeddings

    try:
        packaged_embeddings.mpnet_part_paths()
    except BackendConfigError as exc:
        pytest.skip(f"all-mpnet-base-v2 wheels not installed: {exc}")
    body = {"frontiers": [{"objects": ["chair", "book", "keyboard"]}, {"objects": ["couch"]}]}
    out = {}
    for on in (True, False):
        settings = Settings(backend="embedding", label_weights=on, rate_limit_rps=0)
        with InProcessReasoner(settings) as reasoner:
            assert reasoner.info()["label_weights"] is on
            out[on] = reasoner.room_distribution(body)["distributions"]
    rooms = list(DEFAULT_ROOMS)
    assert [rooms[int(np.argmax(d))] for d in out[True]] == ["office", "living room"]
    assert not np.allclose(out[True], out[False])
    assert abs(sum(out[True][0]) - 1.0) < 1e-9


def test_a_model_without_a_label_weighted_fit_keeps_its_own_numbers() -> None:
    """MiniLM has no label weights shipped: with the setting on it still gets its own
    zero-shot fit, not the default model's label-weighted one; a local folder gets the
    default model's numbers."""
    assert "all-MiniLM-L6-v2" not in calibration.LABEL_WEIGHTED
    mini = HashedVectors()
    mini.model_id = "all-MiniLM-L6-v2"  # type: ignore[misc]
    clf = EmbeddingClassifier(mini, label_weights=True)  # type: ignore[arg-type]
    assert clf.calibration is calibration.EMBEDDING["all-MiniLM-L6-v2"]
    folder = HashedVectors()
    folder.model_id = "my-model"  # type: ignore[misc]
    for on, fits in ((True, calibration.LABEL_WEIGHTED), (False, calibration.EMBEDDING)):
        got = EmbeddingClassifier(folder, label_weights=on).calibration  # type: ignore[arg-type]
        assert got is fits[MODEL]


def test_info_says_whether_label_weights_are_served() -> None:
    from room_reasoner.runtime.service import ReasonerService

    def served(**kw: Any) -> bool:
        return ReasonerService(Settings(**kw)).label_weights_served()

    assert served() is True
    assert served(label_weights=False) is False
    assert served(backend="embedding", model="all-MiniLM-L6-v2") is False
    assert served(backend="packaged") is False


def test_the_fits_digest_names_the_packaged_fits_and_changes_with_them(tmp_path, monkeypatch):
    shipped = calibration.shipped_fits_digest()
    assert len(shipped) == 16 and int(shipped, 16) >= 0
    folder = tmp_path / "data" / calibration.LABEL_WEIGHTS_DIR
    folder.mkdir(parents=True)
    monkeypatch.setattr(calibration.resources, "files", lambda package: tmp_path)
    (folder / "m.json").write_text('{"scale": 1}')
    first = calibration.shipped_fits_digest()
    (folder / "m.json").write_text('{"scale": 2}')  # a fit shipped again
    second = calibration.shipped_fits_digest()
    (folder / "m.partial-view.json").write_text("{}")  # a fit added
    assert len({shipped, first, second, calibration.shipped_fits_digest()}) == 4
