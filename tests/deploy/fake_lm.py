"""A tiny deterministic scoring backend for the Ray Serve tests (no model weights)."""

from __future__ import annotations

import time
import zlib
from collections.abc import Sequence

from room_reasoner.domain.prompts import Prompt, PromptScore
from room_reasoner.runtime.backends.base import ScoringBackend

# Seconds one scoring call takes (a small model's forward pass on a CPU is of this order).
SCORE_DELAY_S = 0.05


class FakeBackend(ScoringBackend):
    """A tiny deterministic LM: scores depend only on the prompt's text (crc32, not hash(),
    so every replica process gives the same numbers). Each call takes SCORE_DELAY_S, like a
    forward pass, so that concurrent requests queue up and the micro-batcher can merge them."""

    name = "fake"

    def __init__(self, fail_load: bool = False) -> None:
        self.fail_load = fail_load
        self.loaded = False

    @property
    def model_id(self) -> str:
        return "fake-lm"

    def load(self) -> None:
        if self.fail_load:
            raise RuntimeError("fake load failure")
        self.loaded = True

    def score(self, prompts: Sequence[Prompt]) -> list[PromptScore]:
        time.sleep(SCORE_DELAY_S)
        out = []
        for p in prompts:
            words = p.text.split()
            cont = p.continuation.split()
            total = -sum(1.0 + zlib.crc32(w.encode()) % 97 / 10.0 for w in words)
            cont_lp = -sum(1.0 + zlib.crc32((p.prefix + w).encode()) % 89 / 10.0 for w in cont)
            out.append(PromptScore(total, len(words), cont_lp, max(1, len(cont))))
        return out


def fake_backend() -> ScoringBackend:
    return FakeBackend()


def failing_backend() -> ScoringBackend:
    return FakeBackend(fail_load=True)
