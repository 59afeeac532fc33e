"""Fixtures of the reliability tests: the tiny random GPT-2 with the real GPT-2 tokenizer."""

from __future__ import annotations

import pytest
import torch
from reliability_support import gpt2_tokenizer

# One torch thread: the CI machine has 2 shared cores (see tests/room_reasoner/conftest.py).
torch.set_num_threads(1)
# Seed of the tiny GPT-2's random weights.
TINY_SEED = 4321


@pytest.fixture(scope="session")
def tiny_gpt2():
    from transformers import GPT2Config, GPT2LMHeadModel

    tokenizer = gpt2_tokenizer()
    torch.manual_seed(TINY_SEED)
    model = GPT2LMHeadModel(GPT2Config(n_layer=2, n_head=2, n_embd=32, n_positions=128)).eval()
    return model, tokenizer
