"""The scoring speed-ups give the same numbers: LM head on the scored positions only
(gather_head) and continuation-only scoring (totals=False), packed and unpacked."""

from __future__ import annotations

import math

import pytest
import torch
from fp32_tolerance import model_tolerance

from room_reasoner.domain.equations import lm_score
from room_reasoner.domain.prompts import Prompt, room_prompt
from room_reasoner.runtime.backends.hf import HFBackend, head_split_matches
from room_reasoner.runtime.lm_scoring import score_prompts, score_prompts_packed, split_lm

ROOMS = ["living room", "bedroom", "bathroom", "kitchen", "dining room", "office", "hallway"]
OBJECTS = [("bed", "lamp"), ("toilet",), ("chair", "desk", "laptop", "monitor", "printer")]


# The fast paths reorder fp32 sums (a head on some positions, another batch layout): the
# tolerances come from the rounding arithmetic (fp32_tolerance), so they hold on any x86 CPU.
SEQ_LEN = 32  # longer than any prompt here


def assert_close(model, a, b) -> None:
    """Total and continuation log-probabilities of two PromptScores agree within rounding."""
    total = model_tolerance(model, b.total_logprob, seq_len=SEQ_LEN, tokens=b.total_tokens)
    assert a.total_logprob == pytest.approx(b.total_logprob, abs=total)
    cont = model_tolerance(model, b.cont_logprob, seq_len=SEQ_LEN, tokens=b.cont_tokens)
    assert a.cont_logprob == pytest.approx(b.cont_logprob, abs=cont)


def prompts() -> list[Prompt]:
    out = [room_prompt(o, r) for o in OBJECTS for r in ROOMS]
    out.append(Prompt("A room", "containing a sink."))  # cannot pack: the fallback path
    return out


@pytest.mark.parametrize("fn", [score_prompts, score_prompts_packed])
def test_gathered_head_equals_full_logits(tiny_gpt2, fn) -> None:
    model, tok = tiny_gpt2
    full = fn(model, tok, prompts(), 8, gather_head=False)
    fast = fn(model, tok, prompts(), 8, gather_head=True)
    for a, b in zip(fast, full, strict=True):
        assert (a.total_tokens, a.cont_tokens) == (b.total_tokens, b.cont_tokens)
        assert_close(model, a, b)


@pytest.mark.parametrize("fn", [score_prompts, score_prompts_packed])
def test_continuation_only_scores_equal_the_full_ones(tiny_gpt2, fn) -> None:
    model, tok = tiny_gpt2
    full = fn(model, tok, prompts(), 64)
    cont = fn(model, tok, prompts(), 64, totals=False)
    for a, b in zip(cont, full, strict=True):
        cont = model_tolerance(model, b.cont_logprob, seq_len=SEQ_LEN, tokens=b.cont_tokens)
        assert a.cont_logprob == pytest.approx(b.cont_logprob, abs=cont)
        assert a.cont_tokens == b.cont_tokens and math.isnan(a.total_logprob)
        with pytest.raises(ValueError, match="sentence_mean needs"):
            lm_score(a, "sentence_mean")


def test_split_is_refused_for_post_processed_logits(tiny_gpt2) -> None:
    model, _ = tiny_gpt2
    assert split_lm(model) is not None and head_split_matches(model)

    class Capped(torch.nn.Module):  # logits soft-capped after the head: no exact split
        def __init__(self) -> None:
            super().__init__()
            self.inner = model
            self.config = type("C", (), {"final_logit_softcapping": 30.0})()

    assert split_lm(Capped()) is None


def test_backend_uses_fast_paths_by_mode(tiny_gpt2) -> None:
    from room_reasoner.config import Settings
    from room_reasoner.runtime.assemble import build_reasoner

    backend = HFBackend("tiny", model=tiny_gpt2[0], tokenizer=tiny_gpt2[1], torch_threads=1)
    backend.load()
    assert backend.gather_head
    engine = build_reasoner(Settings(scoring="room_loglik"), backend)
    assert backend.need_totals is False
    engine.close()
    engine = build_reasoner(Settings(scoring="sentence_mean"), backend)
    assert backend.need_totals is True
    (score,) = backend.score([room_prompt(("bed",), "bedroom")])
    assert math.isfinite(score.total_logprob)
    engine.close()


def test_head_in_small_chunks_gives_the_same_scores(tiny_gpt2, monkeypatch) -> None:
    import room_reasoner.runtime.lm_scoring as scoring

    model, tok = tiny_gpt2
    whole = score_prompts_packed(model, tok, prompts(), 64)
    monkeypatch.setattr(scoring, "HEAD_CHUNK_POSITIONS", 3)  # many chunks, ragged last one
    chunked = score_prompts_packed(model, tok, prompts(), 64)
    for a, b in zip(chunked, whole, strict=True):
        assert_close(model, a, b)
