"""All benchmarks in one run, printed as one table of side-by-side ratios (`make bench`).

    .venv/bin/python bench/run_all.py [--rounds 5] [--agent-steps 150] [--e2e-steps 150]

Rows (each measured in this run, on this machine):
- the decision (bench_lm_paths and this file's `decision_latency`): one cache-cold 4-frontier
  request through the service, p50 / p95, the old LM path (packed rows: each prefix, then every
  continuation token) vs the new (the same rows without each continuation's last token) and vs
  lm_prefix_cache (one pass over the prefixes, one step on their KV cache), interleaved; the
  new path against the bound of reading the prompts' prefixes once and against the bound of
  the tokens it feeds (2 x parameters x tokens at the 1-thread fp32 matmul rate
  measured here); the embedding backend's request when the service has one;
- the default mode's decision (bench_lm_paths.object_nb_decisions): a cache-cold 4-frontier
  request (every object new to a fresh score table) with object_nb (full continuations,
  packed rows) vs object_nb_prefix (one pass over each object's prefix), p50 / p95, the same
  bodies interleaved, each against its own bound (2 x parameters x the tokens it feeds; for
  the prefix-only path that is the bound of reading the prefixes once) at the best 1-thread
  fp32 matmul rate sampled after each round;
- reasoner (bench_reasoner.measure, packaged SmolLM2 in-process through ReasonerService):
  the service's packed request vs the same sentences batched unpacked and one at a time,
  cache hit vs cold, 8 concurrent clients (micro-batched) vs 1;
- scoring before/after the speed-ups: LM head on every position and whole-sentence scores
  (the code before the LM-head speed-up) vs head on the scored positions and
  continuation-only scores;
- the LM scoring time vs its arithmetic lower bound 2 x parameters x tokens FLOPs at the
  matrix-multiply rate measured here with torch.matmul (same thread count as the service);
- agent time per step by component (bench_agent.run, policy nearest, no LM), and split by
  component with the grid morphology on scipy (before) vs OpenCV (after)
  (bench_agent.morphology_comparison);
- simulator frames per second (bench_sim.fps);
- end to end: agent + simulator + in-process reasoner (policy hro) steps per second, vs the
  nearest policy (no LM).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

# sibling benchmark scripts, reused (bench/ is not a package)
import bench_agent
import bench_lm_paths
import bench_reasoner
import bench_sim
from bench_machine import machine_line, matmul_gflops
from bench_table import (
    Table,
    agent_rows,
    decision_rows,
    end_to_end_rows,
    morphology_rows,
    object_nb_rows,
    reasoner_rows,
    scoring_rows,
)

from nav_agent.agent import HROAgent
from nav_agent.config import AgentConfig
from nav_agent.reasoner_client import InProcessReasonerClient
from room_reasoner.config import Settings
from room_reasoner.runtime.lm_scoring import _pack, score_prompts_packed

# Rounds of the before/after scoring comparison (interleaved, medians).
SCORING_ROUNDS = 7
# Scoring mode of the reasoner rows (see --scoring).
LM_SCORING = "calibrated"
# Cache-cold requests per path in the decision-latency rows (interleaved old / new).
DECISION_ROUNDS = 20
# Matmuls per rate sample taken between decision rounds (best of them).
RATE_SAMPLE_REPS = 3
# Steps of each agent run in the scipy / OpenCV morphology comparison (2 rounds each).
MORPHOLOGY_STEPS = 100
# Queue-wait deadline of the benchmark's service (ms): the throughput rows time 8 concurrent
# clients, whose jobs admission would shed (429) on a loaded machine where a batch takes
# seconds; the benchmark measures throughput, not shedding (docs/SERVICE.md, "Limits").
BENCH_QUEUE_WAIT_MS = 600_000.0
# Simulator frames timed (160 x 120).
SIM_FRAMES = 200
SIM_RESOLUTION = (160, 120)


def decision_latency(svc: Any, reqs: Any, rounds: int = DECISION_ROUNDS) -> dict[str, Any]:
    """Seconds per cache-cold 4-frontier request through the service with the old LM path
    (HFBackend.prefix_cache off: packed rows) and the new (on), interleaved; and the mean
    tokens of the prompts the service scored per request (bench_lm_paths.token_counts); and
    the best 1-thread matmul rate sampled after every round (GFLOP/s: on a shared machine the
    load changes within seconds, one sample at the start can miss the rate the rounds had)."""
    from room_reasoner.runtime.backends import hf

    backend = bench_reasoner.lm_backend(svc)
    seen: list[Any] = []
    real = {
        name: getattr(hf, name) for name in ("score_prompts_prefix_cache", "score_prompts_packed")
    }

    def recorder(fn: Any) -> Any:
        def scored(model: Any, tok: Any, prompts: Any, *args: Any, **kwargs: Any) -> Any:
            seen.append(list(prompts))
            return fn(model, tok, prompts, *args, **kwargs)

        return scored

    times: dict[str, list[float]] = {"old": [], "new": [], "kv": []}
    counts: list[dict[str, int]] = []
    rates: list[float] = []
    try:
        for name, fn in real.items():
            setattr(hf, name, recorder(fn))
        svc.room_distribution(reqs.body())  # content-free scores cached, as in a running agent
        for _ in range(rounds):
            # old: packed rows feeding every token; new: without each continuation's last
            # token (the default); kv: lm_prefix_cache (prefix pass + a step on its KV cache)
            for name, kv, last in (
                ("old", False, True),
                ("new", False, False),
                ("kv", True, False),
            ):
                backend.prefix_cache = kv
                backend.feed_last = last
                body = reqs.body()
                seen.clear()
                times[name].append(bench_reasoner.timed(lambda b=body: svc.room_distribution(b)))
                prompts = [p for call in seen for p in call]
                counts.append(bench_lm_paths.token_counts(prompts, backend.tokenizer))
            rates.append(matmul_gflops(reps=RATE_SAMPLE_REPS, threads=1))
    finally:
        for name, fn in real.items():
            setattr(hf, name, fn)
        backend.prefix_cache = False
        backend.feed_last = False
    tokens = {k: statistics.fmean(c[k] for c in counts) for k in counts[0]}
    return {
        "times": times,
        "tokens": tokens,
        "mode_uses_cache": not backend.need_totals,
        "gflops": max(rates),
    }


def embedding_latency(settings: Settings, reqs: Any, rounds: int) -> dict[str, float] | None:
    """p50 / p95 (s) of a cache-cold request on the embedding backend, None when the service
    has none (this branch predates it)."""
    from room_reasoner import config

    if "embedding" not in config.BACKENDS:
        return None
    # the embedding backend serves only the modes it has scores for (object_nb)
    modes = getattr(config, "EMBEDDING_SCORING_MODES", (settings.scoring,))
    embedding = settings.with_overrides(backend="embedding", scoring=modes[0])
    svc, _ = bench_reasoner.start_service(embedding)
    try:
        svc.room_distribution(reqs.body())
        v = [
            bench_reasoner.timed(lambda: svc.room_distribution(reqs.body())) for _ in range(rounds)
        ]
    finally:
        svc.close()
    return {"p50": statistics.median(v), "p95": bench_lm_paths.percentile(v, 0.95)}


def scoring_before_after(svc: Any, reqs: Any, rounds: int) -> dict[str, float]:
    """Medians (s) of one 4-frontier request's sentences scored the old way and the new."""
    backend = bench_reasoner.lm_backend(svc)
    model, tok = backend.model, backend.tokenizer
    variants = {  # name: (totals, gather_head)
        "before": (True, False),
        "gather": (True, backend.gather_head),
        "after": (backend.need_totals, backend.gather_head),
    }
    times: dict[str, list[float]] = {name: [] for name in variants}
    for _ in range(rounds):  # interleaved, so load from other processes hits all alike
        for name, (totals, gather) in variants.items():
            prompts = bench_reasoner.prompts_of(reqs.body())  # new objects: nothing cached
            times[name].append(
                bench_reasoner.timed(
                    lambda p=prompts, t=totals, g=gather: score_prompts_packed(
                        model, tok, p, 256, totals=t, gather_head=g, feed_last=True
                    )
                )
            )
    rows, unpacked = _pack(bench_reasoner.prompts_of(reqs.body()), tok)
    tokens = sum(r.length(True) for r in rows)
    return {
        **{f"{name}_s": statistics.median(v) for name, v in times.items()},
        "tokens": float(tokens),
        "unpacked": float(len(unpacked)),
        "params": float(sum(p.numel() for p in model.parameters())),
    }


def end_to_end(policy: str, reasoner: Any, steps: int) -> dict[str, float]:
    """Steps per second of the whole loop (simulator + agent + reasoner) on bench_agent's
    house and goal, with the time split by component."""
    env = bench_agent.sim_env(*SIM_RESOLUTION)
    agent = HROAgent(AgentConfig().with_policy(policy), reasoner, env.sensor_spec)
    obs = env.reset()
    agent.reset(int(obs["objectgoal"][0]))
    parts = dict.fromkeys(("mapping", "frontiers", "reasoner", "planning", "simulator"), 0.0)
    n = 0
    start = time.perf_counter()
    for _ in range(steps):
        action = agent.act(obs)
        for key, value in agent.timings.items():
            parts[key] = parts.get(key, 0.0) + value
        n += 1
        if action == 0:
            break
        t0 = time.perf_counter()
        obs, done, _ = env.step(action)
        parts["simulator"] += time.perf_counter() - t0
        if done:
            break
    wall = time.perf_counter() - start
    return {"steps": n, "steps_per_s": n / wall, **{k: 1000 * v / n for k, v in parts.items()}}


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=bench_reasoner.ROUNDS)
    parser.add_argument("--agent-steps", type=int, default=150)
    parser.add_argument("--e2e-steps", type=int, default=150)
    parser.add_argument("--backend", default="packaged")
    parser.add_argument("--decision-rounds", type=int, default=DECISION_ROUNDS)
    # A mode that runs the LM on every cache-cold request (a per-object score table, as in
    # object_nb, would answer known objects without it and time no LM path).
    parser.add_argument("--scoring", default=LM_SCORING)
    return parser.parse_args()


def measure_all(args: argparse.Namespace) -> dict[str, Any]:
    """Every measurement of the table, in this order (the service's first, then the agent's,
    the simulator's, end to end, the embedding backend's and the morphology comparison)."""
    settings = Settings.from_env().with_overrides(
        backend=args.backend, scoring=args.scoring, max_queue_wait_ms=BENCH_QUEUE_WAIT_MS
    )
    threads = settings.resolved_torch_threads()
    svc, load_s = bench_reasoner.start_service(settings)
    backend = bench_reasoner.lm_backend(svc)
    print(
        f"reasoner: backend={backend.name} model={backend.model_id} scoring={settings.scoring} "
        f"torch threads={threads} load+warm-up {load_s:.1f} s"
    )
    r: dict[str, Any] = {"gflops": matmul_gflops(threads=1)}
    reqs = bench_reasoner.Requests()
    r["dec"] = decision_latency(svc, reqs, args.decision_rounds)
    r["nb"] = bench_lm_paths.object_nb_decisions(
        backend,
        reqs.body,
        args.decision_rounds,
        lambda: matmul_gflops(reps=RATE_SAMPLE_REPS, threads=1),
    )
    r["m"] = bench_reasoner.measure(svc, reqs, args.rounds)
    r["sc"] = scoring_before_after(svc, reqs, SCORING_ROUNDS)
    r["agent"] = bench_agent.run(
        bench_agent.sim_env(*SIM_RESOLUTION),
        AgentConfig().with_policy("nearest"),
        args.agent_steps,
    )
    scene = bench_sim.load_houses(str(bench_sim.example_houses_path()))[0]
    episode = bench_sim.generate_episodes([scene], per_goal=1, seed=0)[0]
    r["fps"] = bench_sim.fps(scene, episode, *SIM_RESOLUTION, SIM_FRAMES)
    r["lm"] = end_to_end("hro", InProcessReasonerClient(reasoner=svc), args.e2e_steps)
    r["no_lm"] = end_to_end("nearest", None, args.e2e_steps)
    r["params"] = sum(p.numel() for p in backend.model.parameters())
    svc.close()
    r["emb"] = embedding_latency(settings, reqs, args.decision_rounds)
    r["morph"] = bench_agent.morphology_comparison(MORPHOLOGY_STEPS)
    return r


def results_table(r: dict[str, Any]) -> Table:
    """The rows of `make bench`'s table from `measure_all`'s measurements."""
    gflops, params = r["gflops"], r["params"]
    t = Table()
    decision_rows(t, r["dec"], params, max(gflops, r["dec"]["gflops"]), r["emb"])
    object_nb_rows(t, r["nb"], params, max(gflops, r["nb"]["gflops"]))
    reasoner_rows(t, r["m"])
    scoring_rows(t, r["sc"], gflops)
    morphology_rows(t, r["morph"])
    agent_rows(t, r["agent"], r["fps"], SIM_RESOLUTION)
    end_to_end_rows(t, r["lm"], r["no_lm"])
    return t


def main() -> int:
    t = results_table(measure_all(parse_args()))
    print(machine_line())
    t.print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
