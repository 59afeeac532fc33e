"""Room tables with int8 dynamic quantisation vs fp32: does quantising the Linear layers of
the packaged SmolLM2 (bench_lm_paths.int8_copy) lose room-classification accuracy?

Same rooms for both (eval_scoring_modes' dev_rooms and ProcTHOR agent-category views, the
first --max-procthor of the latter), scored on the prefix-cache path; per mode (room_loglik,
calibrated) top-1 of fp32 and int8 and the paired difference int8 - fp32 with its 95 %
percentile-bootstrap interval over rooms (nav_agent.eval.paired.bootstrap_mean_interval).

Usage: python bench/eval_int8.py [--max-procthor 150]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path
from typing import Any

import eval_scoring_modes
import numpy as np
from bench_lm_paths import int8_copy
from eval_scoring_modes import dev_data_paths, dev_rooms, procthor_rooms

from nav_agent.eval.paired import bootstrap_mean_interval
from room_reasoner.config import DEFAULT_ROOMS, default_cache_dir
from room_reasoner.domain import equations
from room_reasoner.domain.labels import canonical_objects
from room_reasoner.domain.prompts import room_prompt, room_prompt_content_free
from room_reasoner.runtime.backends.packaged import PackagedBackend
from room_reasoner.runtime.lm_prefix_cache import score_prompts_prefix_cache

MAX_PROCTHOR = 150
# The shared data: HRO_SHARED_DATA, else eval_scoring_modes' ../shared/data.
SHARED = Path(os.environ.get("HRO_SHARED_DATA") or eval_scoring_modes.SHARED)
# Sentences per forward pass (the service's default HRO_MAX_BATCH_SENTENCES).
MAX_BATCH = 112


def loglik(model: Any, tok: Any, rooms: list[tuple[set[str], list[str]]]) -> np.ndarray:
    """(len(rooms) + 1, 7) room_loglik scores; the last row is the content-free prompt's."""
    prompts = [
        room_prompt(canonical_objects(objs[:64]).kept, r)
        for _, objs in rooms
        for r in DEFAULT_ROOMS
    ]
    prompts += [room_prompt_content_free(r) for r in DEFAULT_ROOMS]
    scores = score_prompts_prefix_cache(model, tok, prompts, MAX_BATCH)
    return np.array([s.cont_logprob for s in scores]).reshape(-1, len(DEFAULT_ROOMS))


def correct(scores: np.ndarray, rooms: list[tuple[set[str], list[str]]]) -> np.ndarray:
    top = scores.argmax(axis=1)
    return np.array([DEFAULT_ROOMS[t] in truth for t, (truth, _) in zip(top, rooms, strict=True)])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--max-procthor", type=int, default=MAX_PROCTHOR)
    parser.add_argument("--per-channel", action="store_true", help="int8 scales per channel")
    args = parser.parse_args()
    paths = dev_data_paths(SHARED)
    if paths is None:
        return 1
    dev, houses, assets = paths
    rooms = dev_rooms(dev) + procthor_rooms(houses, assets, agent_view=True)[: args.max_procthor]
    backend = PackagedBackend(default_cache_dir(), torch_threads=1)
    backend.load()
    models = {"fp32": backend.model, "int8": int8_copy(backend.model, args.per_channel)}
    table: dict[str, dict[str, np.ndarray]] = {}
    for name, model in models.items():
        start = time.perf_counter()
        raw = loglik(model, backend.tokenizer, rooms)
        table[name] = {"room_loglik": raw[:-1], "calibrated": raw[:-1] - raw[-1]}
        print(f"{name}: {len(rooms)} rooms scored in {time.perf_counter() - start:.0f} s")
    print("\n| mode | fp32 top-1 | int8 top-1 | int8 - fp32 [95 % interval] | same top room |")
    print("|---|---|---|---|---|")
    for mode in ("room_loglik", "calibrated"):
        a, b = table["fp32"][mode], table["int8"][mode]
        ca, cb = correct(a, rooms), correct(b, rooms)
        lo, hi = bootstrap_mean_interval(cb.astype(float) - ca.astype(float))
        same = float(np.mean(a.argmax(axis=1) == b.argmax(axis=1)))
        print(
            f"| {mode} | {ca.mean():.3f} | {cb.mean():.3f} | {cb.mean() - ca.mean():+.3f} "
            f"[{lo:+.3f}, {hi:+.3f}] | {same:.3f} |"
        )
    p = {k: np.array([equations.softmax(row) for row in v["calibrated"]]) for k, v in table.items()}
    print(f"\nlargest |P_int8 - P_fp32| (calibrated): {np.abs(p['int8'] - p['fp32']).max():.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
