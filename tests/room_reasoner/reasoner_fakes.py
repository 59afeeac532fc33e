"""Test doubles for the reasoner tests (a module of its own: `conftest` is not importable
by name once several test folders have one)."""

from __future__ import annotations

from collections.abc import Sequence

from transformers import GPT2LMHeadModel, GPT2TokenizerFast

from room_reasoner.backends.hf import HFBackend
from room_reasoner.prompts import Prompt
from room_reasoner.scoring import PromptScore

# One torch thread in tests: on the shared 2-core CI machine more threads oversubscribe the
# CPU and make small forward passes several times slower.
TEST_TORCH_THREADS = 1


class CountingBackend(HFBackend):
    """The tiny GPT-2 backend, counting calls and scored prompts."""

    def __init__(self, model: GPT2LMHeadModel, tokenizer: GPT2TokenizerFast) -> None:
        super().__init__(
            "tiny-gpt2", model=model, tokenizer=tokenizer, torch_threads=TEST_TORCH_THREADS
        )
        self.calls = 0
        self.prompts_scored = 0

    def score(self, prompts: Sequence[Prompt]) -> list[PromptScore]:
        self.calls += 1
        self.prompts_scored += len(prompts)
        return super().score(prompts)
