"""LM forward-path variants of one cache-cold 4-frontier request, side by side in one run.

Variants (every combination, interleaved round by round so load from other processes hits
them alike; a fresh object set per request, so nothing is cached):
- path: `packed` (each prefix once, then all 7 continuations in the same row: the old path)
  or `prefix_cache` (one pass over the prefixes, one step on their KV cache: the new path);
- precision: `fp32`, or `int8` (torch.ao.quantization.quantize_dynamic of every nn.Linear,
  weights int8, activations quantised per call);
- torch threads: 1 or 2.

Prints p50 / p95 per variant, the tokens each path feeds, and with --profile the share of the
new path's time in matrix products (torch.profiler), which decides whether ONNX Runtime is
worth trying.

`object_nb_decisions` (run_all's object_nb rows; `--object-nb` here): the default mode's
cache-cold 4-frontier decision through the service (InProcessReasoner, every object new to
a fresh score table), object_nb (full continuation, packed rows) vs object_nb_prefix (one
pass over each object's prefix), the same body for both in each round, their order
alternating, with the tokens each fed and the 1-thread matmul rate sampled after each round.
Usage: python bench/bench_lm_paths.py [--rounds 15] [--profile] [--object-nb]
"""

from __future__ import annotations

import argparse
import copy
import statistics
import time
import warnings
from collections.abc import Callable, Sequence
from typing import Any

import torch

from room_reasoner.domain.prompts import Prompt
from room_reasoner.runtime.lm_prefix_cache import score_prompts_prefix_cache
from room_reasoner.runtime.lm_scoring import _pack, score_prompts_packed

ROUNDS = 15
# packed_old: each prefix, then every continuation token (the path before); packed: the same
# without each continuation's last token (never a context); prefix_cache: lm_prefix_cache.
PATHS = ("packed_old", "packed", "prefix_cache")
THREADS = (1, 2)
# Sentences per forward pass (the service's default HRO_MAX_BATCH_SENTENCES).
MAX_BATCH = 256
# Profiler ops counted as matrix products.
MATMUL_OPS = ("aten::addmm", "aten::mm", "aten::bmm", "aten::matmul", "aten::linear")


def int8_copy(model: Any, per_channel: bool = False) -> Any:
    """A copy of `model` with every nn.Linear dynamically quantised to int8 (one weight scale
    per tensor, or per output channel)."""
    from torch.ao.quantization import (
        default_dynamic_qconfig,
        per_channel_dynamic_qconfig,
        quantize_dynamic,
    )

    qconfig = per_channel_dynamic_qconfig if per_channel else default_dynamic_qconfig
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # torch's deprecation notice of quantised tensors
        return quantize_dynamic(copy.deepcopy(model), {torch.nn.Linear: qconfig}, dtype=torch.qint8)


def path_fn(path: str, model: Any, tok: Any) -> Callable[[Sequence[Prompt]], Any]:
    if path == "packed_old":
        return lambda p: score_prompts_packed(
            model, tok, p, MAX_BATCH, totals=False, feed_last=True
        )
    if path == "packed":
        return lambda p: score_prompts_packed(model, tok, p, MAX_BATCH, totals=False)
    return lambda p: score_prompts_prefix_cache(model, tok, p, MAX_BATCH)


def token_counts(prompts: Sequence[Prompt], tok: Any) -> dict[str, int]:
    """Tokens each path feeds for `prompts`: the distinct prefixes once (`prefix`), plus all
    continuation tokens (`packed_old`), plus all but each continuation's last (`packed`, and
    `prefix_cache` in two passes)."""
    rows, _ = _pack(prompts, tok)
    prefix = sum(len(r.prefix_ids) for r in rows)
    cont = [c for r in rows for _, c in r.members]
    return {
        "prefix": prefix,
        "packed_old": prefix + sum(len(c) for c in cont),
        "packed": prefix + sum(len(c) - 1 for c in cont),
        "prefix_cache": prefix + sum(len(c) - 1 for c in cont),
    }


def percentile(values: Sequence[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(q * (len(ordered) - 1)))]


def measure(
    models: dict[str, Any],
    tok: Any,
    new_prompts: Callable[[], list[Prompt]],
    rounds: int = ROUNDS,
    threads: Sequence[int] = THREADS,
) -> dict[str, list[float]]:
    """Seconds per request of every (threads, precision, path) variant, `rounds` each."""
    fns = {(prec, path): path_fn(path, m, tok) for prec, m in models.items() for path in PATHS}
    times: dict[str, list[float]] = {}
    before = torch.get_num_threads()
    try:
        for r in range(rounds + 1):  # round 0 warms every variant up, untimed
            for n in threads:
                torch.set_num_threads(n)
                for (prec, path), fn in fns.items():
                    prompts = new_prompts()
                    start = time.perf_counter()
                    fn(prompts)
                    if r:
                        times.setdefault(f"{path} {prec} {n}t", []).append(
                            time.perf_counter() - start
                        )
    finally:
        torch.set_num_threads(before)
    return times


# The object_nb paths of `object_nb_decisions`: scoring mode per path name.
NB_PATHS = {"nb_full": "object_nb", "nb_prefix": "object_nb_prefix"}


def object_nb_decisions(
    backend: Any,
    new_body: Callable[[], dict[str, Any]],
    rounds: int,
    rate_sample: Callable[[], float],
) -> dict[str, Any]:
    """Seconds per cache-cold decision of each NB_PATHS mode through an InProcessReasoner on
    the loaded torch `backend` (threads as set), the mean tokens each fed (token_counts of
    the prompts it scored: "packed" for the full path, "prefix" for the prefix-only path),
    and the best `rate_sample()` (GFLOP/s) taken after each round. The backend's scoring
    flags are restored afterwards."""
    from room_reasoner.config import Settings
    from room_reasoner.runtime.backends import hf

    settings = Settings(backend="hf", cache_size=1, score_tables=False)
    flags = (backend.need_totals, backend.first_token_only)
    names = ("score_prompts_packed", "score_prompts_first_token")
    real = {name: getattr(hf, name) for name in names}
    seen: list[Any] = []

    def recorder(fn: Any) -> Any:
        def scored(model: Any, tok: Any, prompts: Any, *args: Any, **kwargs: Any) -> Any:
            seen.extend(prompts)
            return fn(model, tok, prompts, *args, **kwargs)

        return scored

    times: dict[str, list[float]] = {name: [] for name in NB_PATHS}
    tokens: dict[str, list[int]] = {name: [] for name in NB_PATHS}
    rates: list[float] = []
    try:
        for name, fn in real.items():
            setattr(hf, name, recorder(fn))
        for r in range(rounds + 1):  # round 0 warms both paths up, untimed
            body = new_body()
            order = list(NB_PATHS) if r % 2 else list(NB_PATHS)[::-1]
            for name in order:
                elapsed = _cold_decision(backend, settings, NB_PATHS[name], body, seen)
                if r:
                    times[name].append(elapsed)
                    counts = token_counts(seen, backend.tokenizer)
                    tokens[name].append(counts["prefix" if name == "nb_prefix" else "packed"])
            if r:
                rates.append(rate_sample())
    finally:
        for name, fn in real.items():
            setattr(hf, name, fn)
        backend.need_totals, backend.first_token_only = flags
    return {
        "times": times,
        "tokens": {k: statistics.fmean(v) for k, v in tokens.items()},
        "gflops": max(rates),
    }


def _cold_decision(
    backend: Any, settings: Any, mode: str, body: dict[str, Any], seen: list[Any]
) -> float:
    """Seconds of one decision on `body` in scoring `mode`, every object new to the score
    tables; `seen` (the recorder's prompts) is emptied after the service's start-up."""
    from room_reasoner.inprocess import InProcessReasoner
    from room_reasoner.runtime.score_table import ScoreTable

    with InProcessReasoner(settings.with_overrides(scoring=mode), backend=backend) as svc:
        clf = svc.service.reasoner.classifier  # type: ignore[union-attr]
        # every object new: fresh in-memory tables (start-up scored "bed")
        clf.tables = {k: ScoreTable(t.identity) for k, t in clf.tables.items()}
        seen.clear()
        start = time.perf_counter()
        svc.room_distribution(body)
        elapsed = time.perf_counter() - start
    return elapsed


def matmul_share(model: Any, tok: Any, prompts: Sequence[Prompt], reps: int = 3) -> float:
    """Fraction of the prefix-cache path's CPU time spent in matrix-product ops."""
    from torch.profiler import ProfilerActivity, profile

    fn = path_fn("prefix_cache", model, tok)
    fn(prompts)
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        for _ in range(reps):
            fn(prompts)
    events = prof.key_averages()
    total = sum(e.self_cpu_time_total for e in events)
    mm = sum(e.self_cpu_time_total for e in events if e.key in MATMUL_OPS)
    return mm / total if total else 0.0


def main() -> int:
    import bench_reasoner

    from room_reasoner.config import default_cache_dir
    from room_reasoner.runtime.backends.packaged import PackagedBackend

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=ROUNDS)
    parser.add_argument("--profile", action="store_true")
    parser.add_argument("--no-int8", action="store_true")
    parser.add_argument("--per-channel", action="store_true", help="int8 scales per channel")
    parser.add_argument("--threads", type=int, nargs="+", default=list(THREADS))
    parser.add_argument("--object-nb", action="store_true", help="object_nb full vs prefix")
    args = parser.parse_args()
    backend = PackagedBackend(default_cache_dir(), torch_threads=1)
    backend.load()
    model, tok = backend.model, backend.tokenizer
    models = {"fp32": model}
    if not args.no_int8:
        models["int8"] = int8_copy(model, args.per_channel)
    reqs = bench_reasoner.Requests()

    def new_prompts() -> list[Prompt]:
        return bench_reasoner.prompts_of(reqs.body())

    if args.object_nb:
        from bench_machine import matmul_gflops

        torch.set_num_threads(1)
        nb = object_nb_decisions(backend, reqs.body, args.rounds, lambda: matmul_gflops(reps=3))
        params = sum(p.numel() for p in model.parameters())
        for name, v in nb["times"].items():
            bound = 2 * params * nb["tokens"][name] / (nb["gflops"] * 1e9)
            print(
                f"{name}: p50 {statistics.median(v) * 1000:.1f} ms, p95 "
                f"{percentile(v, 0.95) * 1000:.1f} ms, {nb['tokens'][name]:.0f} tokens, "
                f"{statistics.median(v) / bound:.2f}x the bound at {nb['gflops']:.0f} GFLOP/s"
            )
        return 0
    counts = token_counts(new_prompts(), tok)
    print(f"tokens fed per request (one sample): {counts}")
    times = measure(models, tok, new_prompts, args.rounds, args.threads)
    print("\n| variant | p50 | p95 | vs packed_old fp32 (p50) |\n|---|---|---|---|")
    ref = statistics.median(times[f"packed_old fp32 {args.threads[0]}t"])
    for name, v in times.items():
        p50 = statistics.median(v)
        print(
            f"| {name} | {p50 * 1000:.1f} ms | {percentile(v, 0.95) * 1000:.1f} ms "
            f"| {ref / p50:.2f}x |"
        )
    if args.profile:
        torch.set_num_threads(1)
        share = matmul_share(model, tok, new_prompts())
        print(f"\nprefix_cache fp32 1 thread: {share:.0%} of CPU time in matrix products")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
