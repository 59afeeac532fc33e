"""Continuation scores from one pass over the prefixes plus one small step on their KV cache.

The conditional modes (room_loglik, room_mean, calibrated: everything but the paper's
sentence_mean) need log P(continuation | prefix) only. `score_prompts_prefix_cache` gets it in
two forward passes per batch:

1. the prefix pass: every distinct prefix runs once, several laid end to end in one lane
   (block-diagonal causal mask, position ids restarting at each prefix, so little padding),
   keeping the keys and values. The hidden state at a prefix's last token gives the first
   continuation token of every prompt sharing that prefix (the 7 room names' first tokens).
2. the continuation step: the continuation tokens that predict a further token (all but each
   continuation's last: the second token of "living room", the token before the full stop)
   run as new positions on the cache; a 4-D mask lets each one see its own prefix and the
   earlier tokens of its own continuation, nothing else.

The packed path (lm_scoring.score_prompts_packed) runs each prefix once too, but then feeds
every continuation token, last ones included, through the whole model in the same long rows;
here the last tokens are never fed (they are only predicted) and the prefix pass is short.
The scores equal the packed path's up to float rounding (tests: tiny GPT-2 and SmolLM2).

`score_prompts_first_token` is the prefix pass alone (scoring mode object_nb_prefix): each
prompt's score is log P(first continuation token | prefix), read from the next-token
distribution at the prefix's last position, so a prefix shared by the 7 room prompts is read
once and the LM head runs on one position per prefix. Its continuation is taken as the full
prompt tokenises it (the room name's first token with its leading space).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import torch

from room_reasoner.domain.prompts import Prompt, PromptScore
from room_reasoner.runtime.backends.base import FirstTokenError
from room_reasoner.runtime.lm_scoring import (
    _pack,
    _packed_batches,
    _pad_id,
    _Row,
    continuation_mask,
    forward_states,
    gather_logprobs,
    pack_or_score,
    split_lm,
)

# Most prefix tokens laid end to end in one lane of the prefix pass; more prefixes open
# another lane (a batch row). Bounds the block-diagonal attention, which grows with the
# square of the lane (128 tokens: ~9 SmolLM2 prefixes, attention < 3 % of the pass's FLOPs).
MAX_LANE_TOKENS = 128

# A pick: (lane, position in the pass's input, target token, prompt index).
_Pick = tuple[int, int, int, int]


@dataclass
class _Lane:
    """Prefixes laid end to end in one batch row of the prefix pass."""

    rows: list[_Row] = field(default_factory=list)
    starts: list[int] = field(default_factory=list)
    length: int = 0

    def add(self, row: _Row) -> None:
        self.rows.append(row)
        self.starts.append(self.length)
        self.length += len(row.prefix_ids)


def _lanes(rows: list[_Row]) -> list[_Lane]:
    lanes: list[_Lane] = [_Lane()]
    for row in rows:
        if lanes[-1].rows and lanes[-1].length + len(row.prefix_ids) > MAX_LANE_TOKENS:
            lanes.append(_Lane())
        lanes[-1].add(row)
    return lanes


def _tril(n: int) -> torch.Tensor:
    return torch.tril(torch.ones(n, n, dtype=torch.bool))


def _prefix_pass(lanes: list[_Lane], pad_id: int) -> tuple[dict[str, torch.Tensor], list[_Pick]]:
    """Inputs of the prefix pass and its picks (each prompt's first continuation token)."""
    width = max(lane.length for lane in lanes)
    ids = torch.full((len(lanes), width), pad_id, dtype=torch.long)
    pos = torch.zeros((len(lanes), width), dtype=torch.long)
    # Padding positions see only themselves (no row of the mask is empty); no one sees them.
    allow = torch.eye(width, dtype=torch.bool).repeat(len(lanes), 1, 1)
    picks: list[_Pick] = []
    for b, lane in enumerate(lanes):
        for row, s in zip(lane.rows, lane.starts, strict=True):
            k = len(row.prefix_ids)
            ids[b, s : s + k] = torch.tensor(row.prefix_ids)
            pos[b, s : s + k] = torch.arange(k)
            allow[b, s : s + k, s : s + k] = _tril(k)
            picks += [(b, s + k - 1, cont[0], i) for i, cont in row.members]
    return {"input_ids": ids, "attention_mask": allow[:, None], "position_ids": pos}, picks


def _continuation_step(
    lanes: list[_Lane], pad_id: int, past: int
) -> tuple[dict[str, torch.Tensor] | None, list[_Pick]]:
    """Inputs of the step on the cache (None when no continuation has a second token) and
    its picks. `past` is the prefix pass's width (the cache length)."""
    feeds: list[list[tuple[int, int, list[int], int]]] = []  # per lane: (start, k, cont, i)
    for lane in lanes:
        feeds.append(
            [
                (s, len(row.prefix_ids), cont, i)
                for row, s in zip(lane.rows, lane.starts, strict=True)
                for i, cont in row.members
                if len(cont) > 1
            ]
        )
    width = max((sum(len(c) - 1 for _, _, c, _ in feed) for feed in feeds), default=0)
    if width == 0:
        return None, []
    ids = torch.full((len(lanes), width), pad_id, dtype=torch.long)
    pos = torch.zeros((len(lanes), width), dtype=torch.long)
    allow = torch.zeros((len(lanes), width, past + width), dtype=torch.bool)
    allow[:, :, past:] = torch.eye(width, dtype=torch.bool)
    picks: list[_Pick] = []
    for b, feed in enumerate(feeds):
        q = 0
        for s, k, cont, i in feed:
            n = len(cont) - 1
            ids[b, q : q + n] = torch.tensor(cont[:-1])
            pos[b, q : q + n] = torch.arange(k, k + n)
            allow[b, q : q + n, s : s + k] = True
            allow[b, q : q + n, past + q : past + q + n] = _tril(n)
            picks += [(b, q + j, cont[j + 1], i) for j in range(n)]
            q += n
    return {"input_ids": ids, "attention_mask": allow[:, None], "position_ids": pos}, picks


def _score_chunk(
    model: Any, parts: Any, chunk: list[_Row], pad_id: int, device: str
) -> dict[int, PromptScore]:
    """PromptScore (continuation only) of every prompt of one batch, by prompt index."""
    lanes = _lanes(chunk)
    inputs, picks = _prefix_pass(lanes, pad_id)
    inputs = {name: t.to(device) for name, t in inputs.items()}
    states, cache = forward_states(model, parts, inputs, use_cache=True)
    values = gather_logprobs(states, parts, [p[:3] for p in picks])
    step, step_picks = _continuation_step(lanes, pad_id, inputs["input_ids"].shape[1])
    if step is not None:
        step = {name: t.to(device) for name, t in step.items()}
        states, _ = forward_states(model, parts, {**step, "cache": cache}, use_cache=True)
        values += gather_logprobs(states, parts, [p[:3] for p in step_picks])
    cont_sum: dict[int, float] = {}
    for (_, _, _, i), v in zip(picks + step_picks, values, strict=True):
        cont_sum[i] = cont_sum.get(i, 0.0) + v
    return {
        i: PromptScore(math.nan, len(row.prefix_ids) - 1 + len(cont), cont_sum[i], len(cont))
        for row in chunk
        for i, cont in row.members
    }


class PrefixSplitError(FirstTokenError):
    """A prompt whose tokens do not split at its prefix: it has no first continuation token
    that the prefix alone predicts."""


def first_token_ids(tokenizer: Any, prompts: Sequence[Prompt]) -> list[int]:
    """The id of each prompt's first continuation token, as the full prompt tokenises
    (PrefixSplitError when no token starts at the prefix's end)."""
    if not prompts:
        return []
    enc = tokenizer([p.text for p in prompts], return_offsets_mapping=True)
    out = []
    for p, ids, offs in zip(prompts, enc["input_ids"], enc["offset_mapping"], strict=True):
        mask = continuation_mask(offs, len(p.prefix))
        k = mask.index(True) if True in mask else len(mask)
        if k == 0 or k == len(mask) or offs[k][0] < len(p.prefix):
            raise PrefixSplitError(
                f"prefix-only scoring: the tokens of {p.text!r} do not split after {p.prefix!r}"
            )
        out.append(int(ids[k]))
    return out


def score_prompts_first_token(
    model: Any,
    tokenizer: Any,
    prompts: Sequence[Prompt],
    max_batch: int,
    device: str = "cpu",
    *,
    gather_head: bool = True,
) -> list[PromptScore]:
    """Per prompt, log P(first continuation token | prefix) from one forward pass over the
    distinct prefixes (laid end to end in lanes, as in the prefix pass above); cont_tokens 1,
    total_logprob NaN, total_tokens the prefix's tokens. `max_batch` bounds the sentences per
    batch, `gather_head` as in lm_scoring.score_prompts. PrefixSplitError for a prompt whose
    tokenisation does not split at its prefix."""
    if not prompts:
        return []
    rows, unpacked = _pack(prompts, tokenizer)
    if unpacked:
        bad = prompts[unpacked[0]]
        raise PrefixSplitError(
            f"prefix-only scoring: the tokens of {bad.text!r} do not split after {bad.prefix!r}"
        )
    pad_id = _pad_id(tokenizer)
    parts = split_lm(model) if gather_head else None
    results: list[PromptScore | None] = [None] * len(prompts)
    with torch.inference_mode():
        for chunk in _packed_batches(rows, max_batch):
            inputs, picks = _prefix_pass(_lanes(chunk), pad_id)
            inputs = {name: t.to(device) for name, t in inputs.items()}
            states, _ = forward_states(model, parts, inputs, use_cache=False)
            values = gather_logprobs(states, parts, [p[:3] for p in picks])
            length = {i: len(row.prefix_ids) for row in chunk for i, _ in row.members}
            for (_, _, _, i), v in zip(picks, values, strict=True):
                results[i] = PromptScore(math.nan, length[i], v, 1)
    return [r for r in results if r is not None]


def score_prompts_prefix_cache(
    model: Any,
    tokenizer: Any,
    prompts: Sequence[Prompt],
    max_batch: int,
    device: str = "cpu",
    *,
    gather_head: bool = True,
) -> list[PromptScore]:
    """Continuation-only scores (total_logprob NaN) of `prompts`, equal to
    score_prompts_packed(..., totals=False) up to float rounding; `max_batch` bounds the
    sentences per batch, `gather_head` as in lm_scoring.score_prompts. Prompts whose
    tokenisation does not split at the prefix go through score_prompts."""
    if not prompts:
        return []
    rows, results = pack_or_score(
        model, tokenizer, prompts, max_batch, device, totals=False, gather_head=gather_head
    )
    pad_id = _pad_id(tokenizer)
    parts = split_lm(model) if gather_head else None
    with torch.inference_mode():
        for chunk in _packed_batches(rows, max_batch):
            for i, score in _score_chunk(model, parts, chunk, pad_id, device).items():
                results[i] = score
    return [r for r in results if r is not None]
