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

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))

# sibling benchmark scripts, reused (bench/ is not a package)
import bench_agent
import bench_lm_paths
import bench_reasoner
import bench_sim

from nav_agent.agent import HROAgent
from nav_agent.config import AgentConfig
from nav_agent.reasoner_client import InProcessReasonerClient
from room_reasoner.config import Settings
from room_reasoner.runtime.lm_scoring import _pack, score_prompts_packed

# Square matmul used to measure the machine's fp32 rate (n x n @ n x n), best of MATMUL_REPS.
MATMUL_N = 1024
MATMUL_REPS = 10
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


def matmul_gflops(n: int = MATMUL_N, reps: int = MATMUL_REPS, threads: int = 1) -> float:
    """Best fp32 n x n matmul rate (GFLOP/s) on `threads` torch threads."""
    before = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        a = torch.randn(n, n)
        b = torch.randn(n, n)
        torch.matmul(a, b)  # warm-up
        best = min(bench_reasoner.timed(lambda: torch.matmul(a, b)) for _ in range(reps))
    finally:
        torch.set_num_threads(before)
    return 2 * n**3 / best / 1e9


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


class Table:
    def __init__(self) -> None:
        self.rows: list[tuple[str, str, str, str, str]] = []

    def add(
        self, what: str, value: str, versus: str = "", other: str = "", ratio: str = ""
    ) -> None:
        self.rows.append((what, value, versus, other, ratio))

    def print(self) -> None:
        head = ("measurement", "value", "compared with", "value", "ratio")
        widths = [max(len(r[i]) for r in [head, *self.rows]) for i in range(5)]
        line = "| " + " | ".join(h.ljust(w) for h, w in zip(head, widths, strict=True)) + " |"
        print(line)
        print("|" + "|".join("-" * (w + 2) for w in widths) + "|")
        for row in self.rows:
            print("| " + " | ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)) + " |")


def faster(before: float, after: float) -> str:
    """Speed-up of `after` over `before` (a ratio below 1 says slower)."""
    ratio = before / after
    return f"{ratio:.2f}x faster" if ratio >= 1 else f"{ratio:.2f}x (slower)"


def ms(seconds: float) -> str:
    return f"{seconds * 1000:.1f} ms"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=bench_reasoner.ROUNDS)
    parser.add_argument("--agent-steps", type=int, default=150)
    parser.add_argument("--e2e-steps", type=int, default=150)
    parser.add_argument("--backend", default="packaged")
    parser.add_argument("--decision-rounds", type=int, default=DECISION_ROUNDS)
    # A mode that runs the LM on every cache-cold request (a per-object score table, as in
    # object_nb, would answer known objects without it and time no LM path).
    parser.add_argument("--scoring", default=LM_SCORING)
    args = parser.parse_args()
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
    gflops = matmul_gflops(threads=1)
    reqs = bench_reasoner.Requests()
    dec = decision_latency(svc, reqs, args.decision_rounds)
    nb = bench_lm_paths.object_nb_decisions(
        backend,
        reqs.body,
        args.decision_rounds,
        lambda: matmul_gflops(reps=RATE_SAMPLE_REPS, threads=1),
    )
    m = bench_reasoner.measure(svc, reqs, args.rounds)
    sc = scoring_before_after(svc, reqs, SCORING_ROUNDS)
    agent = bench_agent.run(
        bench_agent.sim_env(*SIM_RESOLUTION),
        AgentConfig().with_policy("nearest"),
        args.agent_steps,
    )
    scene = bench_sim.load_houses(str(bench_sim.example_houses_path()))[0]
    episode = bench_sim.generate_episodes([scene], per_goal=1, seed=0)[0]
    fps = bench_sim.fps(scene, episode, *SIM_RESOLUTION, SIM_FRAMES)
    lm = end_to_end("hro", InProcessReasonerClient(reasoner=svc), args.e2e_steps)
    no_lm = end_to_end("nearest", None, args.e2e_steps)
    params = sum(p.numel() for p in backend.model.parameters())
    svc.close()
    emb = embedding_latency(settings, reqs, args.decision_rounds)
    morph = bench_agent.morphology_comparison(MORPHOLOGY_STEPS)

    t = Table()
    decision_rows(t, dec, params, max(gflops, dec["gflops"]), emb)
    object_nb_rows(t, nb, params, max(gflops, nb["gflops"]))
    n = bench_reasoner.CLIENTS
    t.add(
        "4-frontier request, service (packed)",
        ms(m["packed_s"]),
        "one prompt at a time",
        ms(m["sequential_s"]),
        f"{m['sequential_s'] / m['packed_s']:.2f}x faster",
    )
    t.add(
        "4-frontier request, service (packed)",
        ms(m["packed_s"]),
        "batched, not packed",
        ms(m["unpacked_s"]),
        f"{m['unpacked_s'] / m['packed_s']:.2f}x faster",
    )
    t.add(
        "cache hit",
        f"{m['cache_hit_s'] * 1000:.3f} ms",
        "cold request",
        ms(m["packed_s"]),
        f"{m['packed_s'] / m['cache_hit_s']:.0f}x faster",
    )
    t.add(
        f"throughput, {n} concurrent clients",
        f"{m['throughput_n']:.2f} req/s",
        "1 client (serial)",
        f"{m['throughput_1']:.2f} req/s",
        f"{m['throughput_n'] / m['throughput_1']:.2f}x",
    )
    t.add(
        "scoring, head on scored positions, all tokens",
        ms(sc["gather_s"]),
        "head on every position (before)",
        ms(sc["before_s"]),
        f"{sc['before_s'] / sc['gather_s']:.2f}x faster",
    )
    t.add(
        "scoring, + room tokens only (after)",
        ms(sc["after_s"]),
        "head on every position (before)",
        ms(sc["before_s"]),
        f"{sc['before_s'] / sc['after_s']:.2f}x faster",
    )
    bound = 2 * sc["params"] * sc["tokens"] / (gflops * 1e9)
    t.add(
        f"LM scoring ({int(sc['tokens'])} tokens)",
        ms(sc["after_s"]),
        f"2 x {sc['params'] / 1e6:.1f}M params x tokens at {gflops:.0f} GFLOP/s",
        ms(bound),
        f"{sc['after_s'] / bound:.2f}x the bound",
    )
    morphology_rows(t, morph)
    step = agent["step_mean"]
    for part in bench_agent.COMPONENTS:
        t.add(
            f"agent step: {part} (nearest, {agent['steps']} steps)",
            f"{agent[part]:.1f} ms",
            "whole agent step",
            f"{step:.1f} ms",
            f"{agent[part] / step:.2f}",
        )
    w, h = SIM_RESOLUTION
    t.add(
        f"simulator step+render {w}x{h}",
        f"{fps:.0f} frames/s",
        "agent step (nearest)",
        f"{1000 / step:.0f} steps/s",
        f"{fps * step / 1000:.1f}x",
    )
    t.add(
        f"end to end, hro + LM ({lm['steps']} steps)",
        f"{lm['steps_per_s']:.1f} steps/s",
        f"nearest, no LM ({no_lm['steps']} steps)",
        f"{no_lm['steps_per_s']:.1f} steps/s",
        f"{lm['steps_per_s'] / no_lm['steps_per_s']:.2f}x",
    )
    per_step = sum(lm[k] for k in ("mapping", "frontiers", "reasoner", "planning", "simulator"))
    for part in ("simulator", "mapping", "frontiers", "reasoner", "planning"):
        t.add(
            f"end to end (hro) per step: {part}",
            f"{lm[part]:.1f} ms",
            "sum of the parts",
            f"{per_step:.1f} ms",
            f"{lm[part] / per_step:.2f}",
        )
    print(
        f"machine: {_cpu_model()}, {torch.get_num_threads()} torch threads of {_cpus()} CPUs, "
        f"load average {_load()} at the end, no GPU\n"
    )
    t.print()
    return 0


def p50_p95(times: dict[str, list[float]]) -> tuple[dict[str, float], dict[str, float]]:
    """Median and 95th percentile of each path's request times."""
    p50 = {k: statistics.median(v) for k, v in times.items()}
    p95 = {k: bench_lm_paths.percentile(v, 0.95) for k, v in times.items()}
    return p50, p95


def decision_rows(
    t: Table, dec: dict[str, Any], params: int, gflops: float, emb: dict[str, float] | None
) -> None:
    new = dec["times"]["new"]
    p50, p95 = p50_p95(dec["times"])
    tok = dec["tokens"]
    t.add(
        f"decision, 4 frontiers, new path (p50, {len(new)} cold requests)",
        ms(p50["new"]),
        "old path (packed rows, every token fed), p50",
        ms(p50["old"]),
        faster(p50["old"], p50["new"]),
    )
    t.add(
        "decision, new path (p95)",
        ms(p95["new"]),
        "old path, p95",
        ms(p95["old"]),
        faster(p95["old"], p95["new"]),
    )
    t.add(
        "decision, prefix pass + KV-cache step (p50 / p95)",
        f"{ms(p50['kv'])} / {ms(p95['kv'])}",
        "old path, p50",
        ms(p50["old"]),
        faster(p50["old"], p50["kv"]),
    )
    if not dec["mode_uses_cache"]:
        t.add("(the mode needs whole sentences: the KV-cache row ran the packed path)", "")
    rate = gflops * 1e9
    prefix_bound = 2 * params * tok["prefix"] / rate
    t.add(
        f"decision, new path (p50) vs reading the prefixes once ({tok['prefix']:.0f} tokens)",
        ms(p50["new"]),
        f"2 x {params / 1e6:.1f}M params x tokens at {gflops:.0f} GFLOP/s (1 thread, best)",
        ms(prefix_bound),
        f"{p50['new'] / prefix_bound:.2f}x the bound",
    )
    fed_bound = 2 * params * tok["packed"] / rate
    t.add(
        f"decision, new path (p50) vs the tokens it feeds ({tok['packed']:.0f})",
        ms(p50["new"]),
        f"same rate; old path feeds {tok['packed_old']:.0f} tokens",
        ms(fed_bound),
        f"{p50['new'] / fed_bound:.2f}x the bound",
    )
    if emb is None:
        t.add("embedding backend", "not in this build", "", "", "")
    else:
        t.add(
            "decision, embedding backend (p50 / p95)",
            f"{ms(emb['p50'])} / {ms(emb['p95'])}",
            "LM new path, p50",
            ms(p50["new"]),
            f"{p50['new'] / emb['p50']:.1f}x faster",
        )


def object_nb_rows(t: Table, nb: dict[str, Any], params: int, gflops: float) -> None:
    """The default mode's cold decision: full path vs prefix-only, and each vs its bound."""
    p50, p95 = p50_p95(nb["times"])
    tok = nb["tokens"]
    n = len(nb["times"]["nb_prefix"])
    t.add(
        f"decision, object_nb cold, prefix-only (p50, {n} requests)",
        ms(p50["nb_prefix"]),
        "object_nb full path (default), p50",
        ms(p50["nb_full"]),
        faster(p50["nb_full"], p50["nb_prefix"]),
    )
    t.add(
        "decision, object_nb cold, prefix-only (p95)",
        ms(p95["nb_prefix"]),
        "object_nb full path, p95",
        ms(p95["nb_full"]),
        faster(p95["nb_full"], p95["nb_prefix"]),
    )
    rate = gflops * 1e9
    prefix_bound = 2 * params * tok["nb_prefix"] / rate
    full_bound = 2 * params * tok["nb_full"] / rate
    t.add(
        f"decision, object_nb prefix-only (p50) vs reading the prefixes once "
        f"({tok['nb_prefix']:.0f} tokens)",
        ms(p50["nb_prefix"]),
        f"2 x {params / 1e6:.1f}M params x tokens at {gflops:.0f} GFLOP/s (1 thread, best)",
        ms(prefix_bound),
        f"{p50['nb_prefix'] / prefix_bound:.2f}x the bound",
    )
    t.add(
        f"decision, object_nb full path (p50) vs the tokens it feeds ({tok['nb_full']:.0f})",
        ms(p50["nb_full"]),
        "same rate",
        ms(full_bound),
        f"{p50['nb_full'] / full_bound:.2f}x the bound",
    )
    t.add(
        "decision, object_nb full path (p50) vs reading the prefixes once",
        ms(p50["nb_full"]),
        "same rate, prefix tokens",
        ms(prefix_bound),
        f"{p50['nb_full'] / prefix_bound:.2f}x the bound",
    )


def morphology_rows(t: Table, morph: dict[str, dict[str, float]]) -> None:
    old, new = morph["scipy"], morph["opencv"]
    for part in (*bench_agent.COMPONENTS, "step_mean"):
        name = "whole step" if part == "step_mean" else part
        t.add(
            f"agent step {name}, OpenCV morphology ({int(new['steps'])} steps)",
            f"{new[part]:.2f} ms",
            "scipy.ndimage (before)",
            f"{old[part]:.2f} ms",
            faster(old[part], new[part]) if new[part] > 0 else "",
        )


def _cpus() -> int:
    import os

    return os.cpu_count() or 1


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    import platform

    return platform.processor() or "unknown CPU"


def _load() -> str:
    import os

    try:
        return " / ".join(f"{x:.1f}" for x in os.getloadavg())
    except OSError:
        return "unknown"


if __name__ == "__main__":
    raise SystemExit(main())
