"""Fixtures: a tiny randomly initialised GPT-2 with the real GPT-2 tokenizer (fast, for most
tests) and the real packaged SmolLM2 model (loaded at most once per session, slow tests)."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from reasoner_fakes import TEST_TORCH_THREADS, CountingBackend, make_tiny_gpt2
from transformers import GPT2LMHeadModel, GPT2TokenizerFast

from room_reasoner.runtime.backends.hf import HFBackend

REPO = Path(__file__).resolve().parents[2]
SHARED = REPO / ".." / "shared"
torch.set_num_threads(TEST_TORCH_THREADS)


@pytest.fixture(scope="session")
def tiny_gpt2() -> tuple[GPT2LMHeadModel, GPT2TokenizerFast]:
    return make_tiny_gpt2()


@pytest.fixture
def tiny_backend(tiny_gpt2: tuple[GPT2LMHeadModel, GPT2TokenizerFast]) -> CountingBackend:
    return CountingBackend(*tiny_gpt2)


@pytest.fixture(scope="session")
def packaged_backend() -> HFBackend:
    """The real packaged SmolLM2 (converted into the user cache dir once, then reused)."""
    from room_reasoner.config import default_cache_dir
    from room_reasoner.errors import BackendConfigError
    from room_reasoner.runtime.backends.packaged import PackagedBackend, packaged_gguf_path

    try:
        packaged_gguf_path()
    except BackendConfigError as exc:
        pytest.skip(str(exc))
    backend = PackagedBackend(default_cache_dir(), torch_threads=TEST_TORCH_THREADS)
    backend.load()
    return backend
