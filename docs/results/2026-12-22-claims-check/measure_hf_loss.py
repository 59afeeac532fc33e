"""How close the service's batched sentence mean is to minus the unbatched HF loss, for the
tiny seeded GPT-2 of the tests and the packaged SmolLM2, beside the tolerance the tests use.

    .venv/bin/python docs/results/2026-12-22-claims-check/measure_hf_loss.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import torch

REPO = Path(__file__).resolve().parents[3]
sys.path[:0] = [str(REPO / "tests" / "room_reasoner"), str(REPO / "tests" / "support")]

from fp32_tolerance import model_tolerance  # noqa: E402
from reasoner_fakes import make_tiny_gpt2  # noqa: E402

from room_reasoner.config import DEFAULT_ROOMS, default_cache_dir  # noqa: E402
from room_reasoner.domain.equations import lm_score  # noqa: E402
from room_reasoner.domain.prompts import room_prompt  # noqa: E402
from room_reasoner.runtime.backends.packaged import PackagedBackend  # noqa: E402
from room_reasoner.runtime.lm_scoring import score_prompts  # noqa: E402

OBJECTS = [("bed", "lamp"), ("toilet", "sink", "bathtub"), ("sofa", "tv", "potted plant")]


def measure(name: str, model, tokenizer) -> None:
    prompts = [room_prompt(o, r) for o in OBJECTS for r in DEFAULT_ROOMS]
    scores = score_prompts(model, tokenizer, prompts, max_batch=16)
    worst = worst_tol = 0.0
    for prompt, score in zip(prompts, scores, strict=True):
        ids = tokenizer(prompt.text, return_tensors="pt").input_ids
        with torch.inference_mode():
            loss = float(model(input_ids=ids, labels=ids).loss)
        diff = abs(lm_score(score, "sentence_mean") + loss)
        worst = max(worst, diff)
        worst_tol = max(worst_tol, model_tolerance(model, -loss, seq_len=ids.shape[1]))
    print(f"{name}: {len(prompts)} prompts, max |batched mean + HF loss| = {worst:.2e}, "
          f"largest test tolerance = {worst_tol:.2e}")  # fmt: skip


if __name__ == "__main__":
    torch.set_num_threads(1)
    measure("tiny GPT-2 (tests)", *make_tiny_gpt2())
    backend = PackagedBackend(default_cache_dir(), torch_threads=1)
    backend.load()
    measure("packaged SmolLM2-135M", backend.model, backend.tokenizer)
