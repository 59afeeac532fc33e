"""The scoring-modes table's memo (bench/eval_scoring_modes.MemoBackend) on the tiny GPT-2: it
stores whole-sentence scores even after the prefix-only mode, which eval_scoring_modes runs on
the same inner backend right after object_nb, left that backend on first-token scoring."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import eval_scoring_modes as esm

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "room_reasoner"))

from reasoner_fakes import make_tiny_gpt2

from room_reasoner.config import DEFAULT_ROOMS, Settings
from room_reasoner.domain.prompts import room_prompt
from room_reasoner.domain.schemas import RoomDistributionRequest
from room_reasoner.runtime.assemble import build_reasoner
from room_reasoner.runtime.backends.hf import HFBackend

REQUEST = {"frontiers": [{"objects": ["bed", "lamp"]}]}


def test_memo_scores_whole_sentences_after_the_prefix_only_mode() -> None:
    model, tok = make_tiny_gpt2()
    inner = HFBackend("tiny", model=model, tokenizer=tok, torch_threads=1)
    inner.load()
    memo = esm.MemoBackend(inner)
    base = Settings(backend="hf", cache_size=16, score_tables=False)
    prefix = build_reasoner(base.with_overrides(scoring="object_nb_prefix"), inner)
    prefix.room_distribution(RoomDistributionRequest(**REQUEST))
    prefix.close()
    assert inner.first_token_only  # what the prefix-only mode leaves behind
    engine = build_reasoner(base.with_overrides(scoring="sentence_mean"), memo)
    engine.room_distribution(RoomDistributionRequest(**REQUEST))
    engine.close()
    prompt = room_prompt(("bed", "lamp"), DEFAULT_ROOMS[0])
    cached = memo.memo[prompt]
    inner.first_token_only, inner.need_totals = False, True
    direct = inner.score([prompt])[0]
    assert not math.isnan(cached.total_logprob)
    assert cached.cont_tokens == direct.cont_tokens
    assert math.isclose(cached.total_logprob, direct.total_logprob, rel_tol=1e-5)
    assert math.isclose(cached.cont_logprob, direct.cont_logprob, rel_tol=1e-5)
