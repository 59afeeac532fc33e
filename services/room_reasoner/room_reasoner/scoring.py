"""Batched log-likelihood scoring of prompts with a causal LM, and the scoring modes.

`score_prompts` runs right-padded batches with an attention mask and computes each sentence's
token log-probabilities by hand in fp32 (logit of the next token minus logsumexp over the
vocabulary), so the batched sentence-mean score equals minus the unbatched Hugging Face loss.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from room_reasoner.config import ScoringMode
from room_reasoner.prompts import Prompt


@dataclass(frozen=True)
class PromptScore:
    """Sums of next-token log-probabilities (natural log) of one prompt.

    total_*: every predicted token of the sentence (all but the first, as in the HF loss).
    cont_*: only the continuation tokens (those that overlap the continuation's characters).
    """

    total_logprob: float
    total_tokens: int
    cont_logprob: float
    cont_tokens: int


def continuation_mask(offsets: Sequence[tuple[int, int]], prefix_chars: int) -> list[bool]:
    """True for tokens whose character span ends after the prefix (special tokens: (0, 0))."""
    return [end > prefix_chars for (_start, end) in offsets]


def _chunks(order: list[int], size: int) -> list[list[int]]:
    return [order[i : i + size] for i in range(0, len(order), size)]


def score_prompts(
    model: Any,
    tokenizer: Any,
    prompts: Sequence[Prompt],
    max_batch: int,
    device: str = "cpu",
) -> list[PromptScore]:
    """Score prompts in right-padded batches of at most `max_batch` sentences."""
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
    pad_id = tokenizer.pad_token_id
    if pad_id is None:
        pad_id = tokenizer.eos_token_id if tokenizer.eos_token_id is not None else 0
    # Sort by length so each batch pads little; results go back in the original order.
    order = sorted(range(len(prompts)), key=lambda i: len(ids_list[i]))
    results: list[PromptScore | None] = [None] * len(prompts)
    with torch.inference_mode():
        for chunk in _chunks(order, max_batch):
            width = max(len(ids_list[i]) for i in chunk)
            ids = torch.full((len(chunk), width), pad_id, dtype=torch.long)
            attn = torch.zeros((len(chunk), width), dtype=torch.long)
            cont = torch.zeros((len(chunk), width), dtype=torch.bool)
            for row, i in enumerate(chunk):
                n = len(ids_list[i])
                ids[row, :n] = torch.tensor(ids_list[i], dtype=torch.long)
                attn[row, :n] = 1
                cont[row, :n] = torch.tensor(cont_list[i], dtype=torch.bool)
            ids, attn, cont = ids.to(device), attn.to(device), cont.to(device)
            logits = model(input_ids=ids, attention_mask=attn).logits[:, :-1].float()
            targets = ids[:, 1:]
            target_logit = logits.gather(-1, targets.unsqueeze(-1)).squeeze(-1)
            token_lp = target_logit - torch.logsumexp(logits, dim=-1)
            valid = attn[:, 1:].bool()
            cont_valid = valid & cont[:, 1:]
            zero = torch.zeros_like(token_lp)
            total = torch.where(valid, token_lp, zero).sum(-1).double().cpu()
            total_n = valid.sum(-1).cpu()
            cont_sum = torch.where(cont_valid, token_lp, zero).sum(-1).double().cpu()
            cont_n = cont_valid.sum(-1).cpu()
            for row, i in enumerate(chunk):
                results[i] = PromptScore(
                    total_logprob=float(total[row]),
                    total_tokens=int(total_n[row]),
                    cont_logprob=float(cont_sum[row]),
                    cont_tokens=int(cont_n[row]),
                )
    return [r for r in results if r is not None]


# Longest packed row (prefix + its continuations) in tokens; longer groups are split.
MAX_PACKED_ROW_TOKENS = 512


@dataclass
class _Row:
    prefix_ids: list[int]
    members: list[tuple[int, list[int]]]  # (prompt index, continuation ids)

    @property
    def length(self) -> int:
        return len(self.prefix_ids) + sum(len(c) for _, c in self.members)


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
        if not group or group[-1].length + len(cont) > MAX_PACKED_ROW_TOKENS:
            group.append(_Row(pre, []))
        group[-1].members.append((i, cont))
    return [r for group in rows.values() for r in group], unpacked


def score_prompts_packed(
    model: Any,
    tokenizer: Any,
    prompts: Sequence[Prompt],
    max_batch: int,
    device: str = "cpu",
) -> list[PromptScore]:
    """Like score_prompts, but each shared prefix is run once: a row holds the prefix followed
    by all its continuations, a 4-D attention mask lets each continuation see only the prefix
    and itself, and position ids restart after the prefix. Equal to score_prompts up to float
    rounding; `max_batch` bounds the sentences per forward pass."""
    if not prompts:
        return []
    rows, unpacked = _pack(prompts, tokenizer)
    results: list[PromptScore | None] = [None] * len(prompts)
    if unpacked:
        fallback = score_prompts(
            model, tokenizer, [prompts[i] for i in unpacked], max_batch, device
        )
        for i, sc in zip(unpacked, fallback, strict=True):
            results[i] = sc
    pad_id = tokenizer.pad_token_id if tokenizer.pad_token_id is not None else 0
    chunks: list[list[_Row]] = [[]]
    for row in sorted(rows, key=lambda r: r.length):  # similar lengths share a batch
        if chunks[-1] and sum(len(r.members) for r in chunks[-1]) + len(row.members) > max_batch:
            chunks.append([])
        chunks[-1].append(row)
    with torch.inference_mode():
        for chunk in chunks:
            if not chunk:
                continue
            width = max(r.length for r in chunk)
            ids = torch.full((len(chunk), width), pad_id, dtype=torch.long)
            pos = torch.zeros((len(chunk), width), dtype=torch.long)
            allow = torch.eye(width, dtype=torch.bool).repeat(len(chunk), 1, 1)
            # (row, source position, target token, prompt index, is continuation)
            picks: list[tuple[int, int, int, int, bool]] = []
            prefix_picks: list[tuple[int, int, int, int]] = []  # (row, src, token, row id)
            for b, row in enumerate(chunk):
                k = len(row.prefix_ids)
                ids[b, :k] = torch.tensor(row.prefix_ids)
                pos[b, :k] = torch.arange(k)
                allow[b, :k, :k] = torch.tril(torch.ones(k, k, dtype=torch.bool))
                prefix_picks += [(b, t - 1, row.prefix_ids[t], b) for t in range(1, k)]
                start = k
                for i, cont in row.members:
                    n = len(cont)
                    end = start + n
                    ids[b, start:end] = torch.tensor(cont)
                    pos[b, start:end] = torch.arange(k, k + n)
                    allow[b, start:end, :k] = True
                    allow[b, start:end, start:end] = torch.tril(torch.ones(n, n, dtype=torch.bool))
                    sources = [k - 1, *range(start, end - 1)]
                    picks += [
                        (b, src, tok, i, True) for src, tok in zip(sources, cont, strict=True)
                    ]
                    start = end
            logits = model(
                input_ids=ids.to(device),
                attention_mask=allow[:, None].to(device),
                position_ids=pos.to(device),
            ).logits
            every = [(b, src, tok) for b, src, tok, _, _ in picks] + [
                (b, src, tok) for b, src, tok, _ in prefix_picks
            ]
            bi = torch.tensor([e[0] for e in every], device=device)
            si = torch.tensor([e[1] for e in every], device=device)
            ti = torch.tensor([e[2] for e in every], device=device)
            chosen = logits[bi, si].float()
            lp = chosen.gather(-1, ti[:, None]).squeeze(-1) - torch.logsumexp(chosen, -1)
            lp = lp.double().cpu().tolist()
            prefix_sum = [0.0] * len(chunk)
            for (b, _, _, _), v in zip(prefix_picks, lp[len(picks) :], strict=True):
                prefix_sum[b] += v
            cont_sum: dict[int, float] = {}
            for (_, _, _, i, _), v in zip(picks, lp[: len(picks)], strict=True):
                cont_sum[i] = cont_sum.get(i, 0.0) + v
            for b, row in enumerate(chunk):
                k = len(row.prefix_ids)
                for i, cont in row.members:
                    results[i] = PromptScore(
                        total_logprob=prefix_sum[b] + cont_sum[i],
                        total_tokens=k - 1 + len(cont),
                        cont_logprob=cont_sum[i],
                        cont_tokens=len(cont),
                    )
    return [r for r in results if r is not None]


def mode_value(score: PromptScore, mode: ScoringMode) -> float:
    """The per-label score of a prompt under a mode (calibration is applied by the caller)."""
    if mode == "sentence_mean":
        return score.total_logprob / max(score.total_tokens, 1)
    if mode == "room_mean":
        return score.cont_logprob / max(score.cont_tokens, 1)
    # room_loglik and calibrated both start from the continuation log-likelihood.
    return score.cont_logprob


def needs_content_free(mode: ScoringMode) -> bool:
    return mode == "calibrated"


def softmax(values: Sequence[float]) -> list[float]:
    """Numerically stable softmax in float64; the result sums to 1."""
    arr = np.asarray(values, dtype=np.float64)
    if not np.all(np.isfinite(arr)):
        raise ValueError("non-finite score")
    arr = np.exp(arr - arr.max())
    out = arr / arr.sum()
    return [float(x) for x in out]


def uniform(n: int) -> list[float]:
    return [1.0 / n] * n


def is_probability_vector(p: Sequence[float], tol: float = 1e-6) -> bool:
    return all(x >= 0 for x in p) and math.isclose(sum(p), 1.0, abs_tol=tol)
