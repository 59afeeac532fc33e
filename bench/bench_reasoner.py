"""Reasoner speed for the agent's request shape (4 frontiers x 7 rooms), side by side:

1. service path: one cache-cold request = all sentences in one packed forward pass (each
   frontier's shared prefix run once);
2. batched without packing: the sentences as right-padded rows of one forward pass;
3. sequential: the sentences scored one prompt at a time (the naive way);
4. cache hit: the same request again (no forward pass);
5. throughput with 1 and with 8 concurrent clients (cache-cold requests; the micro-batcher
   merges concurrent requests into shared forward passes).

1-3 are interleaved (one of each per round) so load from other processes hits them alike.
Runs in-process through InProcessReasoner (the code behind the HTTP endpoints, without the
HTTP layer).
Usage: python bench/bench_reasoner.py [--backend packaged] [--model ...] [--scoring ...]
"""

from __future__ import annotations

import argparse
import random
import statistics
import time
from concurrent.futures import ThreadPoolExecutor

from request_mix import FRONTIERS, VOCAB
from request_mix import MAX_OBJECTS_PER_FRONTIER as OBJECTS_PER_FRONTIER

from room_reasoner.config import DEFAULT_ROOMS, Settings
from room_reasoner.domain.labels import canonical_objects
from room_reasoner.domain.prompts import room_prompt
from room_reasoner.inprocess import InProcessReasoner
from room_reasoner.runtime.backends.hf import HFBackend
from room_reasoner.runtime.lm_scoring import score_prompts

# Repetitions per measurement (kept small: one cold request takes ~1 s on a 2-core CPU).
ROUNDS = 5
CACHE_REPS = 200
THROUGHPUT_REQUESTS = 32
CLIENTS = 8
SEED = 0


class Requests:
    """Cache-cold bodies: every request gets object sets never seen before."""

    def __init__(self) -> None:
        self.rng = random.Random(SEED)
        self.seen: set[tuple[str, ...]] = set()

    def frontier(self) -> dict:
        while True:
            objs = tuple(sorted(self.rng.sample(VOCAB, self.rng.randint(1, OBJECTS_PER_FRONTIER))))
            if objs not in self.seen:
                self.seen.add(objs)
                return {"objects": list(objs)}

    def body(self) -> dict:
        return {"frontiers": [self.frontier() for _ in range(FRONTIERS)]}


def timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def prompts_of(body: dict) -> list:
    """The service's sentences of a /room-distribution body (frontiers x default rooms)."""
    return [
        room_prompt(canonical_objects(f["objects"]).kept, room)
        for f in body["frontiers"]
        for room in DEFAULT_ROOMS
    ]


def start_service(settings: Settings) -> tuple[InProcessReasoner, float]:
    """A loaded and warmed in-process reasoner and its load time (s)."""
    start = time.perf_counter()
    svc = InProcessReasoner(settings)
    return svc, time.perf_counter() - start


def lm_backend(svc: InProcessReasoner) -> HFBackend:
    """The reasoner's torch backend (the benchmarks score with its model directly)."""
    backend = svc.service.backend
    if not isinstance(backend, HFBackend):
        raise SystemExit(f"the benchmark needs a torch backend (hf, packaged), not {backend}")
    return backend


def measure(svc: InProcessReasoner, reqs: Requests, rounds: int = ROUNDS) -> dict[str, float]:
    """Medians (s) of: the service's packed request, the same sentences batched unpacked and
    one at a time, a cache hit; throughputs (req/s) with 1 and CLIENTS clients."""
    backend = lm_backend(svc)

    def unpacked() -> None:
        score_prompts(backend.model, backend.tokenizer, prompts_of(reqs.body()), 256)

    def one_at_a_time() -> None:
        for p in prompts_of(reqs.body()):
            backend.score([p])

    packed: list[float] = []
    plain: list[float] = []
    sequential: list[float] = []
    for _ in range(rounds):
        packed.append(timed(lambda: svc.room_distribution(reqs.body())))
        plain.append(timed(unpacked))
        sequential.append(timed(one_at_a_time))

    hot = reqs.body()
    svc.room_distribution(hot)
    cache_hit = [timed(lambda: svc.room_distribution(hot)) for _ in range(CACHE_REPS)]

    def throughput(clients: int) -> float:
        bodies = [reqs.body() for _ in range(THROUGHPUT_REQUESTS)]
        with ThreadPoolExecutor(clients) as pool:
            wall = timed(lambda: list(pool.map(svc.room_distribution, bodies)))
        return THROUGHPUT_REQUESTS / wall

    return {
        "packed_s": statistics.median(packed),
        "unpacked_s": statistics.median(plain),
        "sequential_s": statistics.median(sequential),
        "cache_hit_s": statistics.median(cache_hit),
        "throughput_1": throughput(1),
        "throughput_n": throughput(CLIENTS),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backend", default="packaged")
    parser.add_argument("--model", default=None)
    parser.add_argument("--scoring", default=None)
    args = parser.parse_args()
    settings = Settings.from_env().with_overrides(
        backend=args.backend, model=args.model, scoring=args.scoring
    )
    svc, load_s = start_service(settings)
    backend = lm_backend(svc)
    print(f"backend={backend.name} model={backend.model_id} scoring={settings.scoring}")
    print(f"threads={settings.resolved_torch_threads()} load+warm-up {load_s:.1f} s")
    m = measure(svc, Requests())
    svc.close()

    b, u, s, c = m["packed_s"], m["unpacked_s"], m["sequential_s"], m["cache_hit_s"]
    tp1, tp8 = m["throughput_1"], m["throughput_n"]
    print(f"\n{FRONTIERS}-frontier request ({FRONTIERS * 7} sentences), medians of {ROUNDS}:")
    print(f"  service (packed, 1 pass)     {b * 1000:9.1f} ms")
    print(f"  batched, not packed          {u * 1000:9.1f} ms   -> packed is {u / b:.2f}x faster")
    print(f"  one prompt at a time         {s * 1000:9.1f} ms   -> packed is {s / b:.2f}x faster")
    print(f"  cache hit                    {c * 1000:9.3f} ms   -> {b / c:.0f}x faster than cold")
    print(f"  throughput, 1 client         {tp1:9.2f} req/s")
    print(
        f"  throughput, {CLIENTS} clients        {tp8:9.2f} req/s   -> {tp8 / tp1:.2f}x of 1 client"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
