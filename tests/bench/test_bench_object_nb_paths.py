"""The benchmark of the default mode's cold decision (bench_lm_paths.object_nb_decisions) on
the tiny GPT-2: both paths timed on the same bodies, the tokens each fed, the backend's
flags restored (no timing assertions: the benchmark is where speed is shown)."""

from __future__ import annotations

import sys
from pathlib import Path

import bench_lm_paths

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "room_reasoner"))

from reasoner_fakes import make_tiny_gpt2

from room_reasoner.config import DEFAULT_ROOMS
from room_reasoner.domain.prompts import target_room_prompt
from room_reasoner.runtime.backends.hf import HFBackend
from room_reasoner.runtime.lm_scoring import _pack

BODY = {"frontiers": [{"objects": ["bed", "lamp"]}, {"objects": ["sink", "lamp"]}]}


def test_object_nb_decisions_times_both_paths_on_cold_tables() -> None:
    model, tok = make_tiny_gpt2()
    backend = HFBackend("tiny", model=model, tokenizer=tok, torch_threads=1)
    backend.load()
    rates = iter([3.0, 5.0, 4.0])
    out = bench_lm_paths.object_nb_decisions(backend, lambda: BODY, 2, lambda: next(rates))
    assert {k: len(v) for k, v in out["times"].items()} == {"nb_full": 2, "nb_prefix": 2}
    assert out["gflops"] == 5.0
    # every object new each time: 3 objects' prompts, packed rows vs their prefixes only
    prompts = [target_room_prompt(o, r) for o in ("bed", "lamp", "sink") for r in DEFAULT_ROOMS]
    rows, _ = _pack(prompts, tok)
    assert out["tokens"]["nb_prefix"] == sum(len(r.prefix_ids) for r in rows)
    assert out["tokens"]["nb_full"] == sum(r.length() for r in rows)
    assert backend.need_totals and not backend.first_token_only
