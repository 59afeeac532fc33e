"""Hugging Face causal LM backend: any model id or local folder (gpt2 is the reference)."""

from __future__ import annotations

import logging
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch

from room_reasoner.config import DEFAULT_MAX_BATCH_SENTENCES
from room_reasoner.domain.prompts import Prompt, PromptScore
from room_reasoner.errors import BackendConfigError
from room_reasoner.runtime.backends.base import ScoringBackend
from room_reasoner.runtime.lm_prefix_cache import (
    first_token_ids,
    score_prompts_first_token,
    score_prompts_prefix_cache,
)
from room_reasoner.runtime.lm_scoring import score_prompts, score_prompts_packed, split_lm

log = logging.getLogger(__name__)


def in_local_hf_cache(model_id: str) -> bool:
    """True when the hub model's config is already in the local Hugging Face cache."""
    if Path(model_id).is_dir():
        return True
    try:
        from huggingface_hub import try_to_load_from_cache

        found = try_to_load_from_cache(model_id, "config.json")
    except Exception:  # invalid repo id and the like
        return False
    return isinstance(found, str)


# Largest difference allowed between lm_head(hidden states) and the model's own logits for the
# head-on-scored-positions path to be used (fp32 rounding is ~1e-5 on these logits).
HEAD_SPLIT_TOLERANCE = 1e-3
# Token ids of the split check (any valid ids below every vocabulary size).
HEAD_SPLIT_PROBE_IDS = (10, 20, 30, 40, 50, 60)


def head_split_matches(model: Any, device: str = "cpu") -> bool:
    """True when the model's logits equal its LM head applied to its last hidden states
    (checked once on a short probe), so the head may run on the scored positions only."""
    parts = split_lm(model)
    if parts is None:
        return False
    ids = torch.tensor([HEAD_SPLIT_PROBE_IDS], device=device)
    try:
        with torch.inference_mode():
            full = model(input_ids=ids, use_cache=False).logits.float()
            split = parts.head(parts.body(input_ids=ids, use_cache=False).last_hidden_state)
    except Exception as exc:  # an architecture whose body does not take these inputs
        log.info("LM head split check failed (%s); scoring with full logits", exc)
        return False
    return full.shape == split.shape and bool(
        (full - split.float()).abs().max() <= HEAD_SPLIT_TOLERANCE
    )


def set_torch_threads(threads: int) -> None:
    if torch.get_num_threads() != threads:
        torch.set_num_threads(threads)


class HFBackend(ScoringBackend):
    """Scores prompts with a transformers causal LM in fp32 on CPU (or a given device)."""

    name = "hf"
    supports_first_token = True

    def __init__(
        self,
        model_id: str = "gpt2",
        *,
        model: Any = None,
        tokenizer: Any = None,
        device: str = "cpu",
        max_batch: int = DEFAULT_MAX_BATCH_SENTENCES,
        local_files_only: bool = False,
        torch_threads: int | None = None,
        revision: str | None = None,
        packed: bool = True,
        prefix_cache: bool = False,
    ) -> None:
        self._model_id = model_id
        self.model = model
        self.tokenizer = tokenizer
        self.device = device
        self.max_batch = max_batch
        self.local_files_only = local_files_only
        self.torch_threads = torch_threads
        self.revision = revision
        # packed: shared prefixes run once (lm_scoring.score_prompts_packed); else one row each.
        self.packed = packed
        # prefix_cache: continuation-only scores (need_totals False) from one prefix pass and
        # one step on its KV cache (lm_prefix_cache): the same numbers and tokens as packed, but
        # two thinner passes; measured no faster on the CPU (docs/PERFORMANCE.md), so off.
        self.prefix_cache = prefix_cache
        # feed_last: the packed path also feeds each continuation's last token (the path
        # before; benchmarks only).
        self.feed_last = False
        # gather_head: the LM head runs only on the scored positions (lm_scoring.split_lm); set
        # at load() after a check that it reproduces the model's own logits.
        self.gather_head = False
        self._lock = threading.Lock()

    @property
    def model_id(self) -> str:
        return self._model_id

    def load(self) -> None:
        if self.torch_threads:
            set_torch_threads(self.torch_threads)
        with self._lock:
            if self.model is None or self.tokenizer is None:
                self._load_pretrained()
            self.model.eval()
            if self.revision is None:
                self.revision = getattr(self.model.config, "_commit_hash", None)
            self.gather_head = head_split_matches(self.model, self.device)
            if not self.gather_head:
                log.info("model %s: LM head on every position (no exact split)", self._model_id)

    def _load_pretrained(self) -> None:
        from transformers import AutoModelForCausalLM, AutoTokenizer

        log.info("loading HF model %s (local_files_only=%s)", self._model_id, self.local_files_only)
        try:
            self.tokenizer = AutoTokenizer.from_pretrained(
                self._model_id, local_files_only=self.local_files_only
            )
            self.model = AutoModelForCausalLM.from_pretrained(
                self._model_id, local_files_only=self.local_files_only, dtype=torch.float32
            ).to(self.device)
        except Exception as exc:
            raise BackendConfigError(
                f"cannot load Hugging Face model {self._model_id!r}: {exc}. Give a local folder, "
                "a model id that is in the local cache or downloadable, or use --backend packaged."
            ) from exc
        if not getattr(self.tokenizer, "is_fast", False):
            raise BackendConfigError(
                f"model {self._model_id!r} has no fast tokenizer (needed for token offsets)"
            )

    def score(self, prompts: Sequence[Prompt]) -> list[PromptScore]:
        if self.model is None:
            raise RuntimeError("HFBackend.score called before load()")
        if self.first_token_only or (self.prefix_cache and not self.need_totals):
            # the first-token pass (object_nb_prefix), else the prefix pass + KV-cache step
            path = (
                score_prompts_first_token if self.first_token_only else score_prompts_prefix_cache
            )
            return path(
                self.model,
                self.tokenizer,
                prompts,
                self.max_batch,
                self.device,
                gather_head=self.gather_head,
            )
        fn = score_prompts_packed if self.packed else score_prompts
        return fn(
            self.model,
            self.tokenizer,
            prompts,
            self.max_batch,
            self.device,
            totals=self.need_totals,
            gather_head=self.gather_head,
            **({"feed_last": True} if self.feed_last and self.packed else {}),
        )

    def first_token_ids(self, prompts: Sequence[Prompt]) -> list[int]:
        if self.tokenizer is None:
            raise RuntimeError("HFBackend.first_token_ids called before load()")
        return first_token_ids(self.tokenizer, prompts)

    def info(self) -> dict[str, Any]:
        dtype = str(next(self.model.parameters()).dtype) if self.model is not None else None
        return {
            "revision": self.revision,
            "dtype": dtype.replace("torch.", "") if dtype else None,
            "device": self.device,
        }
