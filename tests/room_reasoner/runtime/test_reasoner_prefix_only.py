"""Scoring mode object_nb_prefix: each room's first token read from the next-token
distribution after one pass over "A {o} is usually found in the". The scores against a
reference computed by hand from the full-vocabulary logits (tiny GPT-2 in every batching
shape, the packaged SmolLM2), the settings that refuse it, the first-token check, the score
tables kept apart from the full path's, and the service end to end."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
from fastapi.testclient import TestClient
from fp32_tolerance import model_tolerance
from reasoner_fakes import CountingBackend
from reasoner_paths import RECORDS

from room_reasoner.config import DEFAULT_GOALS, DEFAULT_ROOMS, Settings, SettingsError
from room_reasoner.domain import equations
from room_reasoner.domain.prompts import Prompt, object_prompt, target_room_prompt
from room_reasoner.errors import BackendConfigError, ReasonerError
from room_reasoner.http import create_app
from room_reasoner.inprocess import InProcessReasoner
from room_reasoner.runtime import lm_prefix_cache
from room_reasoner.runtime.assemble import build_classifier
from room_reasoner.runtime.backends.base import ScoringBackend
from room_reasoner.runtime.backends.hf import HFBackend
from room_reasoner.runtime.batcher import MicroBatcher
from room_reasoner.runtime.lm_prefix_cache import PrefixSplitError, score_prompts_first_token
from room_reasoner.runtime.lm_scoring import LMParts
from room_reasoner.runtime.metrics import Metrics
from room_reasoner.runtime.object_nb import (
    ObjectNBClassifier,
    SharedFirstTokenError,
    check_distinct_first_tokens,
    table_identity,
)
from room_reasoner.runtime.score_table import table_key

RESULTS = RECORDS / "2026-12-22-prefix-only-scoring" / "results.json"
OBJECTS = ("bed", "potted plant", "toilet", "coffee machine")
# The tiny GPT-2's scores are exact up to float rounding of other matrix shapes (~1e-6).
TINY_TOLERANCE = 1e-5


def prompts() -> list[Prompt]:
    out = [target_room_prompt(o, r) for o in OBJECTS for r in DEFAULT_ROOMS]
    return out + [object_prompt(("bed", "lamp"), g) for g in DEFAULT_GOALS]


def by_hand(model: Any, tokenizer: Any, prompt: Prompt) -> tuple[float, int]:
    """(log P(first continuation token | prefix), prefix tokens) from the model's full
    logits over the prefix alone: logit minus logsumexp over the whole vocabulary."""
    prefix_ids = tokenizer(prompt.prefix)["input_ids"]
    full_ids = tokenizer(prompt.text)["input_ids"]
    assert full_ids[: len(prefix_ids)] == prefix_ids  # the prompt splits at its prefix
    first = full_ids[len(prefix_ids)]
    with torch.inference_mode():
        logits = model(input_ids=torch.tensor([prefix_ids]), use_cache=False).logits[0, -1]
    logits = logits.double()
    return float(logits[first] - torch.logsumexp(logits, dim=0)), len(prefix_ids)


@pytest.mark.parametrize("max_batch", [64, 7, 1])
@pytest.mark.parametrize("lane_tokens", [128, 9, 1])
@pytest.mark.parametrize("gather_head", [True, False])
def test_first_token_scores_equal_the_full_logits(
    tiny_gpt2: Any, monkeypatch: Any, max_batch: int, lane_tokens: int, gather_head: bool
) -> None:
    model, tok = tiny_gpt2
    # lane_tokens 1: one prefix per batch row (padding); 9: one or two prefixes per row.
    monkeypatch.setattr(lm_prefix_cache, "MAX_LANE_TOKENS", lane_tokens)
    got = score_prompts_first_token(model, tok, prompts(), max_batch, gather_head=gather_head)
    assert len(got) == len(prompts())
    for prompt, score in zip(prompts(), got, strict=True):
        want, k = by_hand(model, tok, prompt)
        assert score.cont_logprob == pytest.approx(want, abs=TINY_TOLERANCE)
        assert (score.cont_tokens, score.total_tokens) == (1, k)
        assert math.isnan(score.total_logprob)
    assert score_prompts_first_token(model, tok, [], 4) == []


def test_backend_path_and_one_head_position_per_prefix(tiny_gpt2: Any, monkeypatch: Any) -> None:
    model, tok = tiny_gpt2
    backend = HFBackend("tiny", model=model, tokenizer=tok, torch_threads=1)
    backend.load()
    backend.need_totals = False
    backend.first_token_only = True
    heads: list[int] = []
    real_head = lm_prefix_cache.split_lm(model)
    assert real_head is not None and backend.gather_head

    class CountingHead(torch.nn.Module):
        def forward(self, states: torch.Tensor) -> torch.Tensor:
            heads.append(states.shape[0])
            return real_head.head(states)

    parts = LMParts(real_head.body, CountingHead())
    monkeypatch.setattr(lm_prefix_cache, "split_lm", lambda m: parts)
    batch = [target_room_prompt(o, r) for o in OBJECTS for r in DEFAULT_ROOMS]
    scores = backend.score(batch)
    # the LM head ran on the last position of each distinct prefix only
    assert sum(heads) == len(OBJECTS)
    for prompt, score in zip(batch, scores, strict=True):
        assert score.cont_logprob == pytest.approx(by_hand(model, tok, prompt)[0], abs=1e-5)


def test_prompt_that_does_not_split_at_its_prefix_is_an_error(tiny_gpt2: Any) -> None:
    model, tok = tiny_gpt2
    with pytest.raises(PrefixSplitError, match="do not split"):
        score_prompts_first_token(model, tok, [Prompt("A ro", "om.")], 4)
    with pytest.raises(PrefixSplitError):
        lm_prefix_cache.first_token_ids(tok, [Prompt("A ro", "om.")])


def test_default_labels_have_distinct_first_tokens_on_gpt2(tiny_gpt2: Any) -> None:
    _, tok = tiny_gpt2
    rooms = lm_prefix_cache.first_token_ids(
        tok, [target_room_prompt("bed", r) for r in DEFAULT_ROOMS]
    )
    assert len(set(rooms)) == len(DEFAULT_ROOMS)
    assert [tok.decode([t]) for t in rooms][:2] == [" living", " bedroom"]
    goals = lm_prefix_cache.first_token_ids(
        tok, [object_prompt(("bed",), g) for g in DEFAULT_GOALS]
    )
    assert len(set(goals)) == len(DEFAULT_GOALS)


def test_shared_first_token_check() -> None:
    check_distinct_first_tokens(["a", "b", "a"], [1, 2, 1], str)  # a repeated label is fine
    with pytest.raises(SharedFirstTokenError, match="'living room' and 'living area'"):
        check_distinct_first_tokens(["living room", "living area"], [7, 7], lambda t: " living")


class OneFirstTokenBackend(CountingBackend):
    """A tokenizer stand-in under which every label starts with one token."""

    def first_token_ids(self, prompts: Any) -> list[int]:
        return [42] * len(prompts)


def _batcher(backend: ScoringBackend) -> MicroBatcher:
    return MicroBatcher(
        backend.score, max_sentences=64, window_ms=0.0, max_queue=8, retry_after_s=1
    )


def test_default_rooms_sharing_a_first_token_fail_at_start_up(tiny_gpt2: Any) -> None:
    backend = OneFirstTokenBackend(*tiny_gpt2)
    backend.load()
    batcher = _batcher(backend)
    try:
        with pytest.raises(BackendConfigError, match=r"default room labels .* same token"):
            ObjectNBClassifier(backend, batcher=batcher, table_dir=None, prefix_only=True)
    finally:
        batcher.stop()
    with pytest.raises(BackendConfigError, match="same token"):
        InProcessReasoner(Settings(backend="hf", scoring="object_nb_prefix"), backend=backend)
    # the full path reads every token: no such limit
    full = InProcessReasoner(Settings(backend="hf", scoring="object_nb"), backend=backend)
    full.close()


def test_rooms_override_sharing_a_first_token_is_a_422(tiny_gpt2: Any, tmp_path: Path) -> None:
    settings = Settings(backend="hf", scoring="object_nb_prefix", cache_dir=tmp_path)
    app = create_app(settings, backend=CountingBackend(*tiny_gpt2), load_in_background=False)
    with TestClient(app) as client:
        body = {"frontiers": [{"objects": ["sofa"]}], "rooms": ["living room", "living area"]}
        resp = client.post("/room-distribution", json=body)
        assert resp.status_code == 422
        assert "same token" in resp.json()["error"]["message"]
        ok = {"frontiers": [{"objects": ["sofa"]}], "rooms": ["living room", "garage"]}
        assert client.post("/room-distribution", json=ok).status_code == 200


@pytest.mark.parametrize("backend", ["openai", "embedding"])
def test_settings_refuse_prefix_only_on_remote_and_embedding_backends(backend: str) -> None:
    with pytest.raises(SettingsError, match="object_nb_prefix"):
        Settings(backend=backend, scoring="object_nb_prefix", model="served")  # type: ignore[arg-type]
    env = {"HRO_BACKEND": backend, "HRO_SCORING": "object_nb_prefix", "HRO_MODEL": "m"}
    with pytest.raises(SettingsError):
        Settings.from_env(env)
    assert Settings.from_env({"HRO_SCORING": "object_nb_prefix"}).scoring == "object_nb_prefix"


def test_a_backend_without_first_token_scoring_is_refused(tiny_gpt2: Any) -> None:
    class Plain(ScoringBackend):
        name = "plain"
        model_id = "plain"  # type: ignore[assignment]

        def load(self) -> None:
            pass

        def score(self, prompts: Any) -> Any:
            raise AssertionError("never scored")

    with pytest.raises(BackendConfigError, match="first-token scoring"):
        build_classifier(Settings(backend="hf", scoring="object_nb_prefix"), Plain(), Metrics())


class RevisionedBackend(CountingBackend):
    def info(self) -> dict[str, Any]:
        return {**super().info(), "revision": "test-rev"}


def test_full_and_prefix_tables_never_mix(tiny_gpt2: Any, tmp_path: Path) -> None:
    backend = RevisionedBackend(*tiny_gpt2)
    backend.load()
    template = "A {target} is usually found in the {room}."
    full_id, _ = table_identity(backend, template, "object_nb")
    prefix_id, persist = table_identity(backend, template, "object_nb_prefix")
    assert persist and full_id != prefix_id and table_key(full_id) != table_key(prefix_id)
    rooms = list(DEFAULT_ROOMS)
    rows = {}
    for mode, prefix_only in (("object_nb", False), ("object_nb_prefix", True)):
        before = backend.prompts_scored
        clf = ObjectNBClassifier(
            backend, batcher=_batcher(backend), table_dir=tmp_path, prefix_only=prefix_only
        )
        rows[mode] = clf.object_rows("target", ["bed"], rooms)[0]
        clf.close()
        # the second mode scores "bed" again: the first mode's table is not its own
        assert backend.prompts_scored - before == len(rooms)
    assert len(list(tmp_path.glob("*.json"))) == 2
    assert not np.allclose(rows["object_nb"], rows["object_nb_prefix"])
    # each table reloads as its own
    for mode, prefix_only in (("object_nb", False), ("object_nb_prefix", True)):
        clf = ObjectNBClassifier(
            backend, batcher=_batcher(backend), table_dir=tmp_path, prefix_only=prefix_only
        )
        before = backend.prompts_scored
        assert clf.object_rows("target", ["bed"], rooms)[0] == rows[mode]
        assert backend.prompts_scored == before
        clf.close()


def test_prefix_scale_is_the_fitted_one() -> None:
    fitted = json.loads(RESULTS.read_text())["meta"]["fitted_scales"]["prefix"]
    assert abs(fitted - equations.OBJECT_NB_PREFIX_SCALE) < 1e-4
    rows = [[-1.0, -2.0, -4.0], [-3.0, -1.0, -2.0]]
    assert equations.object_nb_prefix_score(rows) == pytest.approx(
        equations.object_nb_score(rows, scale=equations.OBJECT_NB_PREFIX_SCALE)
    )


def test_service_end_to_end_with_the_setting(
    tiny_gpt2: Any, tmp_path: Path, monkeypatch: Any
) -> None:
    model, tok = tiny_gpt2
    monkeypatch.setenv("HRO_SCORING", "object_nb_prefix")
    monkeypatch.setenv("HRO_BACKEND", "hf")
    monkeypatch.setenv("HRO_CACHE_DIR", str(tmp_path))
    settings = Settings.from_env()
    backend = CountingBackend(model, tok)
    app = create_app(settings, backend=backend, load_in_background=False)
    with TestClient(app) as client:
        assert client.get("/info").json()["scoring"] == "object_nb_prefix"
        frontiers = [{"objects": ["bed", "lamp"]}, {"objects": ["toilet"]}, {"objects": []}]
        out = client.post("/room-distribution", json={"frontiers": frontiers}).json()
        assert out["scoring"] == "object_nb_prefix"
        rooms = out["rooms"]
        hand = {
            o: [by_hand(model, tok, target_room_prompt(o, r))[0] for r in rooms]
            for o in ("bed", "lamp", "toilet")
        }
        for objs, dist in zip([("bed", "lamp"), ("toilet",)], out["distributions"], strict=False):
            scores = equations.object_nb_prefix_score([hand[o] for o in objs])
            assert dist == pytest.approx(equations.label_posterior(scores), abs=1e-6)
        assert out["distributions"][2] == [1 / len(rooms)] * len(rooms)
        calls = backend.calls
        aff = client.post(
            "/affinity", json={"target": "bed", "frontiers": [{"objects": ["lamp", "bed"]}]}
        )
        assert aff.status_code == 200 and backend.calls == calls  # known objects: no LM call
        # an unknown target's M(target) comes from its own first-token row
        lm = client.post(
            "/affinity", json={"target": "grand piano stool", "frontiers": frontiers[:1]}
        ).json()
        assert lm["target_rooms_source"] == "language_model"
    # the other modes on the same backend read every token again
    with InProcessReasoner(Settings(backend="hf", scoring="room_loglik"), backend=backend) as r:
        assert not backend.first_token_only
        r.room_distribution({"frontiers": frontiers[:1]})


def test_in_process_error_for_a_shared_first_token_override(tiny_gpt2: Any) -> None:
    settings = Settings(backend="hf", scoring="object_nb_prefix", score_tables=False)
    with InProcessReasoner(settings, backend=CountingBackend(*tiny_gpt2)) as r:
        with pytest.raises(ReasonerError) as err:
            r.room_distribution(
                {"frontiers": [{"objects": ["sofa"]}], "rooms": ["dining room", "dining area"]}
            )
        assert err.value.status == 422


@pytest.mark.slow
def test_first_token_scores_equal_the_full_logits_on_smollm2(packaged_backend: HFBackend) -> None:
    model, tok = packaged_backend.model, packaged_backend.tokenizer
    batch = prompts()
    got = score_prompts_first_token(
        model, tok, batch, 256, gather_head=packaged_backend.gather_head
    )
    ids = lm_prefix_cache.first_token_ids(
        tok, [target_room_prompt("bed", r) for r in DEFAULT_ROOMS]
    )
    assert len(set(ids)) == len(DEFAULT_ROOMS)  # SmolLM2's room names start differently
    for prompt, score in zip(batch, got, strict=True):
        want, k = by_hand(model, tok, prompt)
        tol = model_tolerance(model, want, seq_len=k)
        assert score.cont_logprob == pytest.approx(want, abs=tol)


class UnsplittableLabelBackend(CountingBackend):
    """A tokenizer stand-in under which the label "odd" does not split from the prefix."""

    def first_token_ids(self, prompts: Any) -> list[int]:
        if any(p.continuation.strip(" .") == "odd" for p in prompts):
            raise PrefixSplitError("prefix-only scoring: the tokens of 'odd' do not split")
        return super().first_token_ids(prompts)


def test_rooms_override_that_does_not_split_at_the_prefix_is_a_422(tiny_gpt2: Any) -> None:
    settings = Settings(backend="hf", scoring="object_nb_prefix", score_tables=False)
    with InProcessReasoner(settings, backend=UnsplittableLabelBackend(*tiny_gpt2)) as r:
        with pytest.raises(ReasonerError) as err:
            r.room_distribution({"frontiers": [{"objects": ["sofa"]}], "rooms": ["odd", "garage"]})
        assert err.value.status == 422 and "do not split" in err.value.message


def test_a_backend_switched_by_another_classifier_is_refused(tiny_gpt2: Any) -> None:
    """The scoring path is the backend's (one flag): a second classifier built on the same
    backend switches it, and the first must then refuse to fill its table with the other
    path's numbers (they would be kept, and persisted, under its identity)."""
    backend = CountingBackend(*tiny_gpt2)
    backend.load()
    prefix = ObjectNBClassifier(
        backend, batcher=_batcher(backend), table_dir=None, prefix_only=True
    )
    full = ObjectNBClassifier(backend, batcher=_batcher(backend), table_dir=None)
    try:
        with pytest.raises(RuntimeError, match="switched"):
            prefix.object_rows("target", ["lamp"], list(DEFAULT_ROOMS))
        assert prefix.tables["target"].missing(["lamp"], list(DEFAULT_ROOMS))  # nothing kept
        full.object_rows("target", ["lamp"], list(DEFAULT_ROOMS))  # the last built serves
    finally:
        prefix.close()
        full.close()
