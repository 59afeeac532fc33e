"""LM scores of room prompts for the room-classifier study, kept in a disk cache.

For each subject (a canonical object tuple) and room, one scoring call of the service's
backend (room_reasoner's packed scorer, so the numbers are the service's) gets:
- the room prompt "A room containing {objects} is likely a {room}." (sentence sum and the
  room-name continuation sum: sentence_mean, room_loglik, room_mean, calibrated all derive
  from it);
- the prefix-only score: log P(first token of " {room}" | "A room containing {objects} is
  likely a"), the next-token distribution after the prefix read at each room name's first
  token. It is scored as a prompt whose continuation is that single token, so it packs into the
  same row as the full prompts (same prefix); served alone it is one forward pass of the prefix
  per frontier (see `prefix_first_token_logprobs`, which the speed measurement uses).
- the same two for the content-free object list "things" (contextual calibration);
- per object o: "A {o} is usually found in the {room}." (the service's M(target) fallback
  template) and its content-free "A thing is usually found in the {room}.".

Scores are cached on disk by (model, prompt) in one JSON file, so a rerun scores only new
prompts (a cold run over all sets takes tens of minutes on 2 CPU cores).
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from room_reasoner.domain.prompts import (
    Prompt,
    PromptScore,
    room_prompt,
    room_prompt_content_free,
    target_room_prompt,
    target_room_prompt_content_free,
)
from room_reasoner.runtime.backends.base import ScoringBackend
from room_reasoner.runtime.lm_scoring import split_lm

# Subjects scored per backend call (and per cache save).
SCORE_CHUNK_SUBJECTS = 24
CACHE_VERSION = 1


def first_token_prompt(full: Prompt, tokenizer: Any) -> Prompt:
    """The prompt whose continuation is only the first token of `full`'s continuation."""
    enc = tokenizer(full.text, return_offsets_mapping=True)
    for (start, end), _tok in zip(enc["offset_mapping"], enc["input_ids"], strict=True):
        if end > len(full.prefix):
            piece = full.text[max(start, len(full.prefix)) : end]
            return Prompt(full.prefix, piece)
    raise ValueError(f"no continuation token in {full.text!r}")


class ScoreCache:
    """prompt -> PromptScore, persisted as JSON (written atomically)."""

    def __init__(self, path: Path, model_id: str) -> None:
        self.path = path
        self.model_id = model_id
        self.data: dict[str, list[float]] = {}
        if path.is_file():
            raw = json.loads(path.read_text())
            if raw.get("version") == CACHE_VERSION and raw.get("model") == model_id:
                self.data = raw["scores"]

    @staticmethod
    def key(p: Prompt) -> str:
        return f"{p.prefix}\x1f{p.continuation}"

    def get(self, p: Prompt) -> PromptScore | None:
        v = self.data.get(self.key(p))
        return None if v is None else PromptScore(v[0], int(v[1]), v[2], int(v[3]))

    def put(self, p: Prompt, s: PromptScore) -> None:
        self.data[self.key(p)] = [s.total_logprob, s.total_tokens, s.cont_logprob, s.cont_tokens]

    def save(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=self.path.parent, prefix=".scores.")
        with os.fdopen(fd, "w") as fh:
            json.dump({"version": CACHE_VERSION, "model": self.model_id, "scores": self.data}, fh)
        os.replace(tmp, self.path)


def score_cached(
    backend: ScoringBackend,
    cache: ScoreCache,
    groups: Sequence[list[Prompt]],
    progress: Callable[[int, int], None] | None = None,
) -> None:
    """Score every prompt not yet cached, SCORE_CHUNK_SUBJECTS groups per call (a group shares
    one prefix, so it packs into one row)."""
    todo = [[p for p in g if cache.get(p) is None] for g in groups]
    todo = [g for g in todo if g]
    backend.need_totals = True
    for lo in range(0, len(todo), SCORE_CHUNK_SUBJECTS):
        prompts = [p for g in todo[lo : lo + SCORE_CHUNK_SUBJECTS] for p in g]
        for p, s in zip(prompts, backend.score(prompts), strict=True):
            cache.put(p, s)
        cache.save()
        if progress is not None:
            progress(min(lo + SCORE_CHUNK_SUBJECTS, len(todo)), len(todo))


def room_prompt_groups(
    subjects: Sequence[tuple[str, ...]], rooms: Sequence[str], tokenizer: Any
) -> list[list[Prompt]]:
    """Per subject: the full room prompts and the first-token prompts; plus content-free."""
    groups = []
    for subject in subjects:
        full = [room_prompt(subject, r) for r in rooms]
        groups.append(full + [first_token_prompt(p, tokenizer) for p in full])
    free = [room_prompt_content_free(r) for r in rooms]
    groups.append(free + [first_token_prompt(p, tokenizer) for p in free])
    return groups


def object_prompt_groups(objects: Sequence[str], rooms: Sequence[str]) -> list[list[Prompt]]:
    groups = [[target_room_prompt(o, r) for r in rooms] for o in objects]
    groups.append([target_room_prompt_content_free(r) for r in rooms])
    return groups


def room_score_arrays(
    cache: ScoreCache,
    subjects: Sequence[tuple[str, ...]],
    rooms: Sequence[str],
    tokenizer: Any,
) -> dict[str, np.ndarray]:
    """(len(subjects), len(rooms)) arrays: sentence_mean, room_loglik, room_mean, prefix;
    and (len(rooms),) content-free arrays cf_loglik, cf_prefix."""

    def get(p: Prompt) -> PromptScore:
        s = cache.get(p)
        if s is None:
            raise KeyError(f"not scored: {p.text!r}")
        return s

    out: dict[str, list[list[float]]] = {"sentence_mean": [], "room_loglik": [], "room_mean": []}
    out["prefix"] = []
    for subject in subjects:
        full = [get(room_prompt(subject, r)) for r in rooms]
        out["sentence_mean"].append([s.total_logprob / s.total_tokens for s in full])
        out["room_loglik"].append([s.cont_logprob for s in full])
        out["room_mean"].append([s.cont_logprob / s.cont_tokens for s in full])
        out["prefix"].append(
            [
                get(first_token_prompt(room_prompt(subject, r), tokenizer)).cont_logprob
                for r in rooms
            ]
        )
    arrays = {k: np.asarray(v, dtype=np.float64) for k, v in out.items()}
    free = [room_prompt_content_free(r) for r in rooms]
    arrays["cf_loglik"] = np.asarray([get(p).cont_logprob for p in free])
    arrays["cf_prefix"] = np.asarray(
        [get(first_token_prompt(p, tokenizer)).cont_logprob for p in free]
    )
    return arrays


def object_score_arrays(
    cache: ScoreCache, objects: Sequence[str], rooms: Sequence[str]
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """object -> (len(rooms),) continuation log-likelihoods; and the content-free row."""
    table = {}
    for o in objects:
        row = [cache.get(target_room_prompt(o, r)) for r in rooms]
        if any(s is None for s in row):
            raise KeyError(f"object {o!r} not scored")
        table[o] = np.asarray([s.cont_logprob for s in row if s is not None])
    free = [cache.get(target_room_prompt_content_free(r)) for r in rooms]
    return table, np.asarray([s.cont_logprob for s in free if s is not None])


def prefix_first_token_logprobs(
    model: Any, tokenizer: Any, prefixes: Sequence[str], token_ids: Sequence[int]
) -> np.ndarray:
    """(len(prefixes), len(token_ids)) log P(token | prefix) from one right-padded forward
    pass over the prefixes: the LM head runs only at each prefix's last position."""
    enc = tokenizer(list(prefixes))
    ids_list: list[list[int]] = enc["input_ids"]
    width = max(len(x) for x in ids_list)
    pad = tokenizer.pad_token_id if tokenizer.pad_token_id is not None else 0
    ids = torch.full((len(ids_list), width), pad, dtype=torch.long)
    attn = torch.zeros((len(ids_list), width), dtype=torch.long)
    for row, seq in enumerate(ids_list):
        ids[row, : len(seq)] = torch.tensor(seq)
        attn[row, : len(seq)] = 1
    last = torch.tensor([len(seq) - 1 for seq in ids_list])
    with torch.inference_mode():
        parts = split_lm(model)
        if parts is None:
            logits = model(input_ids=ids, attention_mask=attn, use_cache=False).logits
            chosen = logits[torch.arange(len(ids_list)), last].float()
        else:
            hidden = parts.body(input_ids=ids, attention_mask=attn, use_cache=False)
            chosen = parts.head(hidden.last_hidden_state[torch.arange(len(ids_list)), last])
            chosen = chosen.float()
        logp = torch.log_softmax(chosen, dim=-1)[:, list(token_ids)]
    return logp.double().numpy()


def first_token_ids(tokenizer: Any, rooms: Sequence[str]) -> list[int]:
    """Token id of each room name's first token after the room template's prefix."""
    ids = []
    for r in rooms:
        p = first_token_prompt(room_prompt(("things",), r), tokenizer)
        full = tokenizer(p.text)["input_ids"]
        ids.append(int(full[-1]))
    return ids
