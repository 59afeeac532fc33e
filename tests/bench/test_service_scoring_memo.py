"""The service-scoring table's memo (bench/eval_service_scoring.MemoBackend) on the tiny GPT-2:
it stores whole-sentence scores even when the prefix-only mode, served by the same inner
backend, has left that backend on first-token scoring."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import eval_service_scoring as ess
import lm_room_scores as lms

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "room_reasoner"))

from reasoner_fakes import make_tiny_gpt2

from room_reasoner.config import DEFAULT_ROOMS, Settings
from room_reasoner.domain.prompts import room_prompt
from room_reasoner.inprocess import InProcessReasoner
from room_reasoner.runtime.backends.hf import HFBackend

BODY = {"frontiers": [{"objects": ["bed", "lamp"]}]}


def test_memo_scores_whole_sentences_after_the_prefix_only_mode(tmp_path: Path) -> None:
    model, tok = make_tiny_gpt2()
    inner = HFBackend("tiny", model=model, tokenizer=tok, torch_threads=1)
    inner.load()
    memo = ess.MemoBackend(inner, lms.ScoreCache(tmp_path / "scores.json", "tiny"))
    base = Settings(backend="packaged", cache_size=16, score_tables=False)
    with InProcessReasoner(base.with_overrides(scoring="object_nb_prefix"), backend=inner) as r:
        r.room_distribution(BODY)
    assert inner.first_token_only  # what the prefix-only mode leaves behind
    with InProcessReasoner(base.with_overrides(scoring="sentence_mean"), backend=memo) as r:
        dist = r.room_distribution(BODY)["distributions"][0]
    assert math.isclose(sum(dist), 1.0)
    prompt = room_prompt(("bed", "lamp"), DEFAULT_ROOMS[0])
    cached = memo.cache.get(prompt)
    inner.first_token_only, inner.need_totals = False, True
    direct = inner.score([prompt])[0]
    assert cached is not None and not math.isnan(cached.total_logprob)
    assert math.isclose(cached.total_logprob, direct.total_logprob, rel_tol=1e-5)
    assert math.isclose(cached.cont_logprob, direct.cont_logprob, rel_tol=1e-5)
