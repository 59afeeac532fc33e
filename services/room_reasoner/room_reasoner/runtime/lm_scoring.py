"""Batched log-likelihood scoring of prompts with a causal LM (the torch part of the LM runtime).

`score_prompts` runs right-padded batches with an attention mask and computes each sentence's
token log-probabilities by hand in fp32 (logit of the next token minus logsumexp over the
vocabulary), so the batched sentence-mean score equals minus the unbatched Hugging Face loss.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import torch

from room_reasoner.domain.prompts import Prompt, PromptScore


def continuation_mask(offsets: Sequence[tuple[int, int]], prefix_chars: int) -> list[bool]:
    """True for tokens whose character span ends after the prefix (special tokens: (0, 0))."""
    return [end > prefix_chars for (_start, end) in offsets]


def _chunks(order: list[int], size: int) -> list[list[int]]:
    return [order[i : i + size] for i in range(0, len(order), size)]


# Logit post-processing that makes a model's logits differ from lm_head(last hidden state);
# models configured with any of these are scored through their full forward pass instead.
LOGIT_POSTPROCESSING_FIELDS = ("final_logit_softcapping", "logit_scale", "output_multiplier")


# Positions whose vocabulary logits are materialised at once (bounds peak memory: 256 x a
# 49k vocabulary in fp32 is 50 MB, independent of the batch size).
HEAD_CHUNK_POSITIONS = 256


@dataclass(frozen=True)
class LMParts:
    """A causal LM split at its output layer: `body` gives the last hidden states (after the
    final norm), `head` maps hidden states to vocabulary logits."""

    body: Any
    head: Any


def split_lm(model: Any) -> LMParts | None:
    """Body and LM head of a Hugging Face causal LM, or None when its logits are not simply
    head(last hidden state) (logit soft-capping or scaling) or the split is unknown."""
    config = getattr(model, "config", None)
    if any(getattr(config, name, None) is not None for name in LOGIT_POSTPROCESSING_FIELDS):
        return None
    get_head = getattr(model, "get_output_embeddings", None)
    head = get_head() if callable(get_head) else None
    body = getattr(model, "base_model", None)
    if head is None or body is None or body is model:
        return None
    return LMParts(body, head)


def _pick_logprobs(
    model: Any,
    inputs: dict[str, torch.Tensor],
    picks: Sequence[tuple[int, int, int]],
    gather_head: bool,
) -> list[float]:
    """log P(token | context up to (row, position)) for each (row, position, token) pick.

    With `gather_head` (and a model that splits, see split_lm) only the hidden states of the
    distinct picked positions go through the LM head: the head (vocabulary x hidden) is the
    largest matrix of a small LM, and most positions of a packed batch are never scored."""
    if not picks:
        return []
    parts = split_lm(model) if gather_head else None
    states, _ = forward_states(model, parts, inputs, use_cache=False)
    return gather_logprobs(states, parts, picks)


def forward_states(
    model: Any, parts: LMParts | None, inputs: dict[str, Any], *, use_cache: bool
) -> tuple[torch.Tensor, Any]:
    """(last hidden states, or full logits when `parts` is None; the KV cache or None). The
    cache is the output field `cache` (transformers 5.x; an input of the same name)."""
    if parts is None:
        out = model(**inputs, use_cache=use_cache)
        return out.logits, out.cache if use_cache else None
    out = parts.body(**inputs, use_cache=use_cache)
    return out.last_hidden_state, out.cache if use_cache else None


def gather_logprobs(
    states: torch.Tensor, parts: LMParts | None, picks: Sequence[tuple[int, int, int]]
) -> list[float]:
    """log P(token | (row, position)) for each pick from `states` of forward_states: the head
    (when `parts` is given) runs on the distinct picked positions only, in chunks of
    HEAD_CHUNK_POSITIONS; logits in fp32, log-softmax by hand (logit minus logsumexp)."""
    if not picks:
        return []
    device = states.device
    rows = torch.tensor([p[0] for p in picks], device=device)
    cols = torch.tensor([p[1] for p in picks], device=device)
    tokens = torch.tensor([p[2] for p in picks], device=device)
    width = states.shape[1]
    unique, inverse = torch.unique(rows * width + cols, return_inverse=True)
    flat = states.reshape(-1, states.shape[-1])
    lp = torch.empty(len(picks), dtype=torch.float32, device=device)
    # The vocabulary logits of at most HEAD_CHUNK_POSITIONS positions exist at a time.
    for lo in range(0, len(unique), HEAD_CHUNK_POSITIONS):
        chosen = flat[unique[lo : lo + HEAD_CHUNK_POSITIONS]]
        logits = (chosen if parts is None else parts.head(chosen)).float()
        lse = torch.logsumexp(logits, dim=-1)
        sel = ((inverse >= lo) & (inverse < lo + HEAD_CHUNK_POSITIONS)).nonzero().squeeze(-1)
        local = inverse[sel] - lo
        lp[sel] = logits[local, tokens[sel]] - lse[local]
    values: list[float] = lp.double().cpu().tolist()
    return values


def _pad_id(tokenizer: Any) -> int:
    pad_id = tokenizer.pad_token_id
    if pad_id is None:
        pad_id = tokenizer.eos_token_id if tokenizer.eos_token_id is not None else 0
    return int(pad_id)


def score_prompts(
    model: Any,
    tokenizer: Any,
    prompts: Sequence[Prompt],
    max_batch: int,
    device: str = "cpu",
    *,
    totals: bool = True,
    gather_head: bool = True,
) -> list[PromptScore]:
    """Score prompts in right-padded batches of at most `max_batch` sentences.

    `totals=False` scores only the continuation tokens (total_logprob is then NaN): the
    conditional modes need nothing else. `gather_head` see _pick_logprobs."""
    if not prompts:
        return []
    enc = tokenizer([p.text for p in prompts], return_offsets_mapping=True)
    ids_list: list[list[int]] = enc["input_ids"]
    cont_list = [
        continuation_mask(offs, len(p.prefix))
        for offs, p in zip(enc["offset_mapping"], prompts, strict=True)
    ]
    if any(len(ids) < 2 for ids in ids_list):
        raise ValueError("a prompt tokenised to fewer than 2 tokens; is the tokenizer empty?")
    pad_id = _pad_id(tokenizer)
    # Sort by length so each batch pads little; results go back in the original order.
    order = sorted(range(len(prompts)), key=lambda i: len(ids_list[i]))
    results: list[PromptScore | None] = [None] * len(prompts)
    with torch.inference_mode():
        for chunk in _chunks(order, max_batch):
            width = max(len(ids_list[i]) for i in chunk)
            ids = torch.full((len(chunk), width), pad_id, dtype=torch.long)
            attn = torch.zeros((len(chunk), width), dtype=torch.long)
            # (row, source position, target token, prompt index, is continuation)
            picks: list[tuple[int, int, int, int, bool]] = []
            for row, i in enumerate(chunk):
                seq, cont = ids_list[i], cont_list[i]
                ids[row, : len(seq)] = torch.tensor(seq, dtype=torch.long)
                attn[row, : len(seq)] = 1
                picks += [
                    (row, t - 1, seq[t], i, cont[t])
                    for t in range(1, len(seq))
                    if totals or cont[t]
                ]
            inputs = {"input_ids": ids.to(device), "attention_mask": attn.to(device)}
            lp = _pick_logprobs(model, inputs, [p[:3] for p in picks], gather_head)
            total = dict.fromkeys(chunk, 0.0)
            cont_sum = dict.fromkeys(chunk, 0.0)
            for (_, _, _, i, is_cont), value in zip(picks, lp, strict=True):
                total[i] += value
                if is_cont:
                    cont_sum[i] += value
            for i in chunk:
                results[i] = PromptScore(
                    total_logprob=total[i] if totals else math.nan,
                    total_tokens=len(ids_list[i]) - 1,
                    cont_logprob=cont_sum[i],
                    cont_tokens=sum(cont_list[i][1:]),
                )
    return [r for r in results if r is not None]


# Longest packed row (prefix + its continuations) in tokens; longer groups are split.
MAX_PACKED_ROW_TOKENS = 512


@dataclass
class _Row:
    prefix_ids: list[int]
    members: list[tuple[int, list[int]]]  # (prompt index, continuation ids)

    def length(self, feed_last: bool = False) -> int:
        """Tokens the row feeds: the prefix and each continuation but its last token (only
        predicted, never a context), or every continuation token with `feed_last`."""
        cut = 0 if feed_last else 1
        return len(self.prefix_ids) + sum(len(c) - cut for _, c in self.members)


def pack_or_score(
    model: Any,
    tokenizer: Any,
    prompts: Sequence[Prompt],
    max_batch: int,
    device: str,
    *,
    totals: bool,
    gather_head: bool,
) -> tuple[list[_Row], list[PromptScore | None]]:
    """The packed rows of `prompts`, and a result slot per prompt: filled (by score_prompts)
    for the prompts that cannot pack, None for those the rows will score."""
    rows, unpacked = _pack(prompts, tokenizer)
    results: list[PromptScore | None] = [None] * len(prompts)
    if unpacked:
        fallback = score_prompts(
            model,
            tokenizer,
            [prompts[i] for i in unpacked],
            max_batch,
            device,
            totals=totals,
            gather_head=gather_head,
        )
        for i, sc in zip(unpacked, fallback, strict=True):
            results[i] = sc
    return rows, results


def _pack(prompts: Sequence[Prompt], tokenizer: Any) -> tuple[list[_Row], list[int]]:
    """Group prompts sharing a prefix into rows; return rows and prompts that cannot pack
    (their tokenisation does not split cleanly at the prefix)."""
    prefixes = list(dict.fromkeys(p.prefix for p in prompts))
    prefix_ids = dict(zip(prefixes, tokenizer(prefixes)["input_ids"], strict=True))
    enc = tokenizer([p.text for p in prompts], return_offsets_mapping=True)
    rows: dict[str, list[_Row]] = {}
    unpacked: list[int] = []
    for i, p in enumerate(prompts):
        pre = prefix_ids[p.prefix]
        ids, offs = enc["input_ids"][i], enc["offset_mapping"][i]
        k = len(pre)
        cont = ids[k:]
        aligned = (
            k >= 1
            and bool(cont)
            and ids[:k] == pre
            and continuation_mask(offs, len(p.prefix)) == [False] * k + [True] * len(cont)
        )
        if not aligned:
            unpacked.append(i)
            continue
        group = rows.setdefault(p.prefix, [])
        if not group or group[-1].length(True) + len(cont) > MAX_PACKED_ROW_TOKENS:
            group.append(_Row(pre, []))
        group[-1].members.append((i, cont))
    return [r for group in rows.values() for r in group], unpacked


def _packed_batches(rows: list[_Row], max_batch: int) -> list[list[_Row]]:
    """Rows sorted by length (similar lengths share a batch), at most `max_batch` sentences
    per batch."""
    chunks: list[list[_Row]] = [[]]
    for row in sorted(rows, key=lambda r: r.length()):
        if chunks[-1] and sum(len(r.members) for r in chunks[-1]) + len(row.members) > max_batch:
            chunks.append([])
        chunks[-1].append(row)
    return [chunk for chunk in chunks if chunk]


# A pick of a packed batch: (row, source position, target token, prompt index or -1 for the
# row's own prefix).
_PackedPick = tuple[int, int, int, int]


def _packed_inputs(
    chunk: list[_Row], pad_id: int, totals: bool, feed_last: bool = False
) -> tuple[dict[str, torch.Tensor], list[_PackedPick]]:
    """Token ids, 4-D attention mask and position ids of one packed batch, and its picks.
    Each continuation's last token is not fed (no scored token is predicted from it) unless
    `feed_last` (the path before, kept for the benchmark)."""
    width = max(r.length(feed_last) for r in chunk)
    ids = torch.full((len(chunk), width), pad_id, dtype=torch.long)
    pos = torch.zeros((len(chunk), width), dtype=torch.long)
    allow = torch.eye(width, dtype=torch.bool).repeat(len(chunk), 1, 1)
    picks: list[_PackedPick] = []
    for b, row in enumerate(chunk):
        k = len(row.prefix_ids)
        ids[b, :k] = torch.tensor(row.prefix_ids)
        pos[b, :k] = torch.arange(k)
        allow[b, :k, :k] = torch.tril(torch.ones(k, k, dtype=torch.bool))
        if totals:
            picks += [(b, t - 1, row.prefix_ids[t], -1) for t in range(1, k)]
        start = k
        for i, cont in row.members:
            fed = cont if feed_last else cont[:-1]
            n = len(fed)
            end = start + n
            if n:
                ids[b, start:end] = torch.tensor(fed)
                pos[b, start:end] = torch.arange(k, k + n)
                allow[b, start:end, :k] = True
                allow[b, start:end, start:end] = torch.tril(torch.ones(n, n, dtype=torch.bool))
            sources = [k - 1, *range(start, start + len(cont) - 1)]
            picks += [(b, src, tok, i) for src, tok in zip(sources, cont, strict=True)]
            start = end
    inputs = {"input_ids": ids, "attention_mask": allow[:, None], "position_ids": pos}
    return inputs, picks


def _packed_scores(
    chunk: list[_Row], picks: list[_PackedPick], lp: list[float], totals: bool
) -> dict[int, PromptScore]:
    """PromptScore of every prompt of one packed batch, by prompt index."""
    prefix_sum = [0.0] * len(chunk)
    cont_sum: dict[int, float] = {}
    for (b, _, _, i), v in zip(picks, lp, strict=True):
        if i < 0:
            prefix_sum[b] += v
        else:
            cont_sum[i] = cont_sum.get(i, 0.0) + v
    out: dict[int, PromptScore] = {}
    for b, row in enumerate(chunk):
        k = len(row.prefix_ids)
        for i, cont in row.members:
            out[i] = PromptScore(
                total_logprob=prefix_sum[b] + cont_sum[i] if totals else math.nan,
                total_tokens=k - 1 + len(cont),
                cont_logprob=cont_sum[i],
                cont_tokens=len(cont),
            )
    return out


def score_prompts_packed(
    model: Any,
    tokenizer: Any,
    prompts: Sequence[Prompt],
    max_batch: int,
    device: str = "cpu",
    *,
    totals: bool = True,
    gather_head: bool = True,
    feed_last: bool = False,
) -> list[PromptScore]:
    """Like score_prompts, but each shared prefix is run once: a row holds the prefix followed
    by all its continuations, a 4-D attention mask lets each continuation see only the prefix
    and itself, and position ids restart after the prefix. Equal to score_prompts up to float
    rounding; `max_batch` bounds the sentences per forward pass. `totals` and `gather_head`
    as in score_prompts (without totals the prefix's own tokens are not scored at all).
    `feed_last`: also feed each continuation's last token (the old path; see _packed_inputs)."""
    if not prompts:
        return []
    rows, results = pack_or_score(
        model, tokenizer, prompts, max_batch, device, totals=totals, gather_head=gather_head
    )
    pad_id = tokenizer.pad_token_id if tokenizer.pad_token_id is not None else 0
    with torch.inference_mode():
        for chunk in _packed_batches(rows, max_batch):
            inputs, picks = _packed_inputs(chunk, pad_id, totals, feed_last)
            inputs = {name: tensor.to(device) for name, tensor in inputs.items()}
            lp = _pick_logprobs(model, inputs, [p[:3] for p in picks], gather_head)
            for i, score in _packed_scores(chunk, picks, lp, totals).items():
                results[i] = score
    return [r for r in results if r is not None]
