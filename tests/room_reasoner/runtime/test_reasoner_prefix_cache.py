"""The prefix-cache path (one pass over the prefixes, one step on their KV cache) gives the
packed path's continuation scores: tiny GPT-2 in every batching shape, SmolLM2 (slow), and the
service's distributions in the calibrated mode."""

from __future__ import annotations

import math

import pytest

from room_reasoner.config import DEFAULT_ROOMS, Settings
from room_reasoner.domain.prompts import Prompt, room_prompt, room_prompt_content_free
from room_reasoner.runtime import lm_prefix_cache
from room_reasoner.runtime.backends.hf import HFBackend
from room_reasoner.runtime.lm_prefix_cache import score_prompts_prefix_cache
from room_reasoner.runtime.lm_scoring import score_prompts_packed

OBJECTS = [("bed", "lamp"), ("toilet",), ("chair", "desk", "laptop", "monitor", "printer")]
# Equal up to float rounding: the same sums in other matrix shapes (measured: ~1e-6 on the
# tiny GPT-2, 7.6e-6 on SmolLM2).
TOLERANCE = 1e-4


def prompts() -> list[Prompt]:
    out = [room_prompt(o, r) for o in OBJECTS for r in DEFAULT_ROOMS]
    out += [room_prompt_content_free(r) for r in DEFAULT_ROOMS]
    out.append(Prompt("A room", "containing a sink."))  # cannot pack: the fallback path
    out.append(Prompt("A room containing a", " sink"))  # one continuation token: no step
    return out


def assert_same(fast, ref) -> None:
    assert len(fast) == len(ref)
    for a, b in zip(fast, ref, strict=True):
        assert (a.total_tokens, a.cont_tokens) == (b.total_tokens, b.cont_tokens)
        assert a.cont_logprob == pytest.approx(b.cont_logprob, abs=TOLERANCE)
        assert math.isnan(a.total_logprob)


@pytest.mark.parametrize("max_batch", [64, 5, 1])
@pytest.mark.parametrize("lane_tokens", [128, 10, 1])
@pytest.mark.parametrize("gather_head", [True, False])
def test_prefix_cache_equals_packed(tiny_gpt2, monkeypatch, max_batch, lane_tokens, gather_head):
    model, tok = tiny_gpt2
    ref = score_prompts_packed(model, tok, prompts(), 64, totals=False, gather_head=gather_head)
    # lane_tokens 1: one prefix per lane (padded batch rows); 10: two or three per lane.
    monkeypatch.setattr(lm_prefix_cache, "MAX_LANE_TOKENS", lane_tokens)
    fast = score_prompts_prefix_cache(model, tok, prompts(), max_batch, gather_head=gather_head)
    assert_same(fast, ref)


def test_only_single_token_continuations_skip_the_step(tiny_gpt2) -> None:
    model, tok = tiny_gpt2
    single = [Prompt("A room containing a", " sink"), Prompt("A room containing a bed", " lamp")]
    ref = score_prompts_packed(model, tok, single, 8, totals=False)
    assert_same(score_prompts_prefix_cache(model, tok, single, 8), ref)
    assert score_prompts_prefix_cache(model, tok, [], 8) == []


def test_backend_uses_the_prefix_cache_only_without_totals(tiny_gpt2, monkeypatch) -> None:
    import room_reasoner.runtime.backends.hf as hf

    calls: list[str] = []
    real = hf.score_prompts_prefix_cache
    monkeypatch.setattr(
        hf, "score_prompts_prefix_cache", lambda *a, **k: calls.append("cache") or real(*a, **k)
    )
    backend = HFBackend("tiny", model=tiny_gpt2[0], tokenizer=tiny_gpt2[1], torch_threads=1)
    backend.load()
    backend.need_totals = False
    backend.score([room_prompt(("bed",), "bedroom")])
    assert calls == []  # off by default: the packed path
    backend.prefix_cache = True
    (score,) = backend.score([room_prompt(("bed",), "bedroom")])
    assert calls == ["cache"] and math.isnan(score.total_logprob)
    backend.need_totals = True  # sentence_mean: the packed path, whole-sentence sums
    (score,) = backend.score([room_prompt(("bed",), "bedroom")])
    assert calls == ["cache"] and math.isfinite(score.total_logprob)


def _distributions(tiny_gpt2, prefix_cache: bool, feed_last: bool = False) -> list[list[float]]:
    from room_reasoner.runtime.assemble import build_reasoner

    backend = HFBackend(
        "tiny",
        model=tiny_gpt2[0],
        tokenizer=tiny_gpt2[1],
        torch_threads=1,
        prefix_cache=prefix_cache,
    )
    backend.load()
    backend.feed_last = feed_last
    engine = build_reasoner(Settings(scoring="calibrated"), backend)
    try:
        return [list(d) for d in engine.posteriors("room", OBJECTS, DEFAULT_ROOMS)]
    finally:
        engine.close()


def test_service_distributions_are_unchanged(tiny_gpt2) -> None:
    ref = _distributions(tiny_gpt2, prefix_cache=False, feed_last=True)  # the path before
    for fast in (_distributions(tiny_gpt2, False), _distributions(tiny_gpt2, True)):
        for a, b in zip(fast, ref, strict=True):
            assert a == pytest.approx(b, abs=1e-5)


@pytest.mark.slow
def test_prefix_cache_equals_packed_on_smollm2(packaged_backend) -> None:
    model, tok = packaged_backend.model, packaged_backend.tokenizer
    gather = packaged_backend.gather_head
    ref = score_prompts_packed(model, tok, prompts(), 256, totals=False, gather_head=gather)
    assert_same(score_prompts_prefix_cache(model, tok, prompts(), 256, gather_head=gather), ref)


@pytest.mark.parametrize("totals", [True, False])
def test_packed_rows_without_last_tokens_equal_the_old_rows(tiny_gpt2, totals) -> None:
    model, tok = tiny_gpt2
    old = score_prompts_packed(model, tok, prompts(), 8, totals=totals, feed_last=True)
    new = score_prompts_packed(model, tok, prompts(), 8, totals=totals)
    for a, b in zip(new, old, strict=True):
        assert (a.total_tokens, a.cont_tokens) == (b.total_tokens, b.cont_tokens)
        assert a.cont_logprob == pytest.approx(b.cont_logprob, abs=TOLERANCE)
        if totals:
            assert a.total_logprob == pytest.approx(b.total_logprob, abs=TOLERANCE)
