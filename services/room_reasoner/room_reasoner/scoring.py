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
