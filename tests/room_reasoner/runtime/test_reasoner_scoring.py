from __future__ import annotations

import pytest
import torch
from fp32_tolerance import model_tolerance

from room_reasoner.domain.equations import lm_score
from room_reasoner.domain.labels import canonical_objects
from room_reasoner.domain.prompts import Prompt, room_prompt
from room_reasoner.runtime.lm_scoring import continuation_mask, score_prompts, score_prompts_packed

ROOMS = ["living room", "bedroom", "bathroom", "kitchen", "dining room", "office", "hallway"]


# Batched/packed against one-at-a-time: fp32 sums in other orders; tolerances from the
# rounding arithmetic (fp32_tolerance), so that they hold on any x86 CPU.
SEQ_LEN = 32  # longer than any prompt here


def tol(model, value: float, tokens: int = 1) -> float:
    return model_tolerance(model, value, seq_len=SEQ_LEN, tokens=tokens)


def hf_loss(model, tokenizer, text: str) -> float:
    ids = tokenizer(text, return_tensors="pt").input_ids
    with torch.inference_mode():
        return float(model(input_ids=ids, labels=ids).loss)


def sample_prompts() -> list[Prompt]:
    objects = [("bed", "lamp"), ("toilet",), ("chair", "desk", "laptop", "monitor", "printer")]
    return [room_prompt(o, r) for o in objects for r in ROOMS]


def test_batched_sentence_mean_equals_unbatched_hf_loss(tiny_gpt2) -> None:
    model, tokenizer = tiny_gpt2
    prompts = sample_prompts()
    # max_batch=8 mixes lengths in a batch, so padding is exercised.
    scores = score_prompts(model, tokenizer, prompts, max_batch=8)
    for prompt, score in zip(prompts, scores, strict=True):
        expected = -hf_loss(model, tokenizer, prompt.text)
        assert lm_score(score, "sentence_mean") == pytest.approx(expected, abs=tol(model, expected))


@pytest.mark.parametrize("max_batch", [1, 5, 64])
def test_packed_prefixes_equal_hf_loss_and_unpacked(tiny_gpt2, max_batch: int) -> None:
    model, tokenizer = tiny_gpt2
    prompts = sample_prompts()
    prompts.append(Prompt("A room", "containing a sink."))  # no space: cannot pack, falls back
    packed = score_prompts_packed(model, tokenizer, prompts, max_batch=max_batch)
    plain = score_prompts(model, tokenizer, prompts, max_batch=8)
    for prompt, a, b in zip(prompts, packed, plain, strict=True):
        assert (a.total_tokens, a.cont_tokens) == (b.total_tokens, b.cont_tokens)
        assert a.cont_logprob == pytest.approx(
            b.cont_logprob, abs=tol(model, b.cont_logprob, b.cont_tokens)
        )
        expected = -hf_loss(model, tokenizer, prompt.text)
        assert lm_score(a, "sentence_mean") == pytest.approx(expected, abs=tol(model, expected))


def test_batch_size_does_not_change_scores(tiny_gpt2) -> None:
    model, tokenizer = tiny_gpt2
    prompts = sample_prompts()
    one = score_prompts(model, tokenizer, prompts, max_batch=1)
    many = score_prompts(model, tokenizer, prompts, max_batch=64)
    for a, b in zip(one, many, strict=True):
        assert a.total_tokens == b.total_tokens and a.cont_tokens == b.cont_tokens
        assert a.cont_logprob == pytest.approx(
            b.cont_logprob, abs=tol(model, b.cont_logprob, b.cont_tokens)
        )


def test_continuation_tokens_are_the_room_tokens(tiny_gpt2) -> None:
    model, tokenizer = tiny_gpt2
    prompt = room_prompt(("bed",), "dining room")
    (score,) = score_prompts(model, tokenizer, [prompt], max_batch=4)
    cont_ids = tokenizer(prompt.continuation).input_ids  # " dining room." -> 3 tokens
    assert score.cont_tokens == len(cont_ids) == 3
    full = tokenizer(prompt.text).input_ids
    assert score.total_tokens == len(full) - 1


def test_continuation_mask_from_offsets() -> None:
    # special token (0, 0), prefix tokens, then a token starting right at the cut.
    assert continuation_mask([(0, 0), (0, 1), (1, 6), (6, 13)], 6) == [False, False, False, True]
    # a token straddling the cut counts as continuation
    assert continuation_mask([(0, 4), (4, 9)], 6) == [False, True]


def test_empty_tokenizer_is_an_error(tiny_gpt2) -> None:
    model, _ = tiny_gpt2

    class Empty:
        pad_token_id = 0
        eos_token_id = 0

        def __call__(self, texts, **_):
            return {"input_ids": [[] for _ in texts], "offset_mapping": [[] for _ in texts]}

    with pytest.raises(ValueError, match="fewer than 2 tokens"):
        score_prompts(model, Empty(), [room_prompt(canonical_objects(["bed"]).kept, "bedroom")], 4)
