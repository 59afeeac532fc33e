"""The default's cold and warm 4-frontier decision against the previous default's, side by side.

    python bench/bench_default_decision.py [--rounds 8]

Each round sends one /affinity body of REQUEST_FRONTIERS frontiers (objects from the agent's
category names, a different draw every round) to each configuration in turn (interleaved, so
machine load hits all alike), through an InProcessReasoner with torch threads 1:
- embedding / all-mpnet-base-v2 (the default): cold = the backend's text-vector cache and
  the distribution cache emptied before the request; warm = the same request again with the
  vectors kept (a fresh distribution cache);
- packaged SmolLM2 object_nb (the previous default): cold = a fresh score table (every object
  new), warm = the same request again over the filled table.
Prints p50 / p95 of each and the ratios default / previous.
"""

from __future__ import annotations

import argparse
import json
import random
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from room_reasoner.config import Settings
from room_reasoner.inprocess import InProcessReasoner

REPO = Path(__file__).resolve().parents[1]
CATEGORIES = REPO / "services" / "nav_agent" / "nav_agent" / "data" / "categories.json"
REQUEST_FRONTIERS = 4
OBJECTS_PER_FRONTIER = 6


def bodies(rounds: int, seed: int = 0) -> list[dict[str, Any]]:
    names = sorted(set(json.loads(CATEGORIES.read_text())["procthor_types"].values()))
    rng = random.Random(seed)
    return [
        {
            "target": "bed",
            "frontiers": [
                {"objects": rng.sample(names, OBJECTS_PER_FRONTIER)}
                for _ in range(REQUEST_FRONTIERS)
            ],
        }
        for _ in range(rounds)
    ]


def timed(fn: Callable[[], object]) -> float:
    start = time.perf_counter()
    fn()
    return (time.perf_counter() - start) * 1000.0


def reset(reasoner: InProcessReasoner, cold_vectors: bool) -> None:
    """Empty the distribution caches (and the embedding vectors or the LM score tables)."""
    core = reasoner.service.require_reasoner()
    core.forget_answers()
    if not cold_vectors:
        return
    clf: Any = core.classifier
    backend = getattr(clf, "backend", None)
    if hasattr(backend, "forget_vectors"):
        backend.forget_vectors()
    for table in getattr(clf, "tables", {}).values():
        table.forget()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--rounds", type=int, default=8)
    args = ap.parse_args()
    base = Settings(torch_threads=1, score_tables=False, rate_limit_rps=0)
    configs = {
        "default (embedding, all-mpnet-base-v2)": base,
        "previous (packaged SmolLM2, object_nb)": base.with_overrides(backend="packaged"),
    }
    reasoners = {name: InProcessReasoner(s) for name, s in configs.items()}
    times: dict[str, list[float]] = {f"{n} {k}": [] for n in configs for k in ("cold", "warm")}
    for body in bodies(args.rounds):
        for name, reasoner in reasoners.items():
            reset(reasoner, cold_vectors=True)
            times[f"{name} cold"].append(timed(lambda r=reasoner, b=body: r.affinity(b)))
            reset(reasoner, cold_vectors=False)
            times[f"{name} warm"].append(timed(lambda r=reasoner, b=body: r.affinity(b)))
    for reasoner in reasoners.values():
        reasoner.close()
    q = {
        k: (statistics.median(v), sorted(v)[max(0, round(0.95 * len(v)) - 1)])
        for k, v in times.items()
    }
    for key, (p50, p95) in q.items():
        print(f"{key:50s} p50 {p50:9.1f} ms  p95 {p95:9.1f} ms")
    new, old = list(configs)
    for kind in ("cold", "warm"):
        ratio = q[f"{new} {kind}"][0] / q[f"{old} {kind}"][0]
        print(f"{kind}: default / previous p50 = {ratio:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
