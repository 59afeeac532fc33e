"""The table `make bench` prints (bench/run_all.py): its rows, each a measurement beside what it
is compared with and the ratio, built from run_all's measurements."""

from __future__ import annotations

import statistics
from typing import Any

# sibling benchmark scripts (bench/ is not a package: run_all puts the folder on sys.path)
import bench_agent
import bench_lm_paths
import bench_reasoner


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


def speedup_row(t: Table, what: str, value_s: float, versus: str, before_s: float) -> None:
    """A timing beside the one it replaces, and the speed-up (`faster`)."""
    t.add(what, ms(value_s), versus, ms(before_s), faster(before_s, value_s))


def bound_row(t: Table, what: str, value_s: float, versus: str, bound_s: float) -> None:
    """A timing beside its arithmetic bound, and how many times the bound it takes."""
    t.add(what, ms(value_s), versus, ms(bound_s), f"{value_s / bound_s:.2f}x the bound")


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
    speedup_row(
        t,
        f"decision, 4 frontiers, new path (p50, {len(new)} cold requests)",
        p50["new"],
        "old path (packed rows, every token fed), p50",
        p50["old"],
    )
    speedup_row(
        t,
        "decision, new path (p95)",
        p95["new"],
        "old path, p95",
        p95["old"],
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
    bound_row(
        t,
        f"decision, new path (p50) vs reading the prefixes once ({tok['prefix']:.0f} tokens)",
        p50["new"],
        f"2 x {params / 1e6:.1f}M params x tokens at {gflops:.0f} GFLOP/s (1 thread, best)",
        prefix_bound,
    )
    fed_bound = 2 * params * tok["packed"] / rate
    bound_row(
        t,
        f"decision, new path (p50) vs the tokens it feeds ({tok['packed']:.0f})",
        p50["new"],
        f"same rate; old path feeds {tok['packed_old']:.0f} tokens",
        fed_bound,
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
    speedup_row(
        t,
        f"decision, object_nb cold, prefix-only (p50, {n} requests)",
        p50["nb_prefix"],
        "object_nb full path (default), p50",
        p50["nb_full"],
    )
    speedup_row(
        t,
        "decision, object_nb cold, prefix-only (p95)",
        p95["nb_prefix"],
        "object_nb full path, p95",
        p95["nb_full"],
    )
    rate = gflops * 1e9
    prefix_bound = 2 * params * tok["nb_prefix"] / rate
    full_bound = 2 * params * tok["nb_full"] / rate
    bound_row(
        t,
        f"decision, object_nb prefix-only (p50) vs reading the prefixes once "
        f"({tok['nb_prefix']:.0f} tokens)",
        p50["nb_prefix"],
        f"2 x {params / 1e6:.1f}M params x tokens at {gflops:.0f} GFLOP/s (1 thread, best)",
        prefix_bound,
    )
    bound_row(
        t,
        f"decision, object_nb full path (p50) vs the tokens it feeds ({tok['nb_full']:.0f})",
        p50["nb_full"],
        "same rate",
        full_bound,
    )
    bound_row(
        t,
        "decision, object_nb full path (p50) vs reading the prefixes once",
        p50["nb_full"],
        "same rate, prefix tokens",
        prefix_bound,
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


def reasoner_rows(t: Table, m: dict[str, float]) -> None:
    """bench_reasoner.measure: packed vs unpacked and sequential, cache hit, concurrency."""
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


def scoring_rows(t: Table, sc: dict[str, float], gflops: float) -> None:
    """Scoring before / after the LM-head speed-ups, and the scoring time vs its bound."""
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
    bound_row(
        t,
        f"LM scoring ({int(sc['tokens'])} tokens)",
        sc["after_s"],
        f"2 x {sc['params'] / 1e6:.1f}M params x tokens at {gflops:.0f} GFLOP/s",
        bound,
    )


def agent_rows(t: Table, agent: dict[str, float], fps: float, resolution: tuple[int, int]) -> None:
    """The agent's step by component (policy nearest) and the simulator's frame rate."""
    step = agent["step_mean"]
    for part in bench_agent.COMPONENTS:
        t.add(
            f"agent step: {part} (nearest, {agent['steps']} steps)",
            f"{agent[part]:.1f} ms",
            "whole agent step",
            f"{step:.1f} ms",
            f"{agent[part] / step:.2f}",
        )
    w, h = resolution
    t.add(
        f"simulator step+render {w}x{h}",
        f"{fps:.0f} frames/s",
        "agent step (nearest)",
        f"{1000 / step:.0f} steps/s",
        f"{fps * step / 1000:.1f}x",
    )


def end_to_end_rows(t: Table, lm: dict[str, float], no_lm: dict[str, float]) -> None:
    """Whole-loop steps per second, hro with the LM vs nearest, and hro's step by part."""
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
