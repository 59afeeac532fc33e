"""Every scoring mode of the service on every labelled room set, through the service's own
path, and the time of a 4-frontier request of the new default vs the old one, side by side.

    python bench/eval_service_scoring.py [--data ../shared/data]
        [--out docs/results/2026-12-22-room-scoring-modes]
        [--timing-requests 10] [--no-timing]

Each room set (bench/room_sets.py: tuning sets procthor-large train and procthor-dev train,
held-out sets dev_rooms, procthor-dev val+test, procthor-apache; ProcTHOR in two views, all
object types and the agent's categories) is sent as /room-distribution bodies of
REQUEST_FRONTIERS frontiers to an `InProcessReasoner` (the HTTP app's validation, the same
reasoner and caches), one per mode; a frontier's objects are the room's canonical object list
(at most 12 distinct, as the service keeps them). Top-1 = the most probable room is a true
one; P(true) = mean probability given to the true room(s).

LM scores: the packaged SmolLM2-135M, each prompt's log-likelihoods memoised on disk in the
room-classifier study's score cache (bench/lm_room_scores.ScoreCache, the same prompts and the
same backend), so the modes derive from one scoring of each sentence; a prompt not in the
cache is scored by the backend and added. The modes' formulas, the object_nb score table and
eq. 4 all run in the service code. GPT-2 (the paper's model) is not on this machine, so the
paper's rule sentence_mean is shown on SmolLM2.

Timing: REQUEST_FRONTIERS-frontier requests from the held-out rooms, sent in turn to each
configuration (interleaved, so machine load hits all alike) on the real backend (no memo),
torch threads 1, a fresh distribution cache per request: the old default calibrated (its
content-free scores cached, as in a running service), object_nb and object_nb_prefix each with
its per-object table warm (every object seen before: the steady state) and cold (every object
new), and the embedding backend warm and cold.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from datetime import date
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

import lm_room_scores as lms
from room_sets import RoomSet, load_room_sets_or_report

from nav_agent.eval.paired import paired_difference
from room_reasoner.config import (
    DEFAULT_ROOMS,
    PREFIX_ONLY_SCORING_MODES,
    SCORING_MODES,
    Settings,
    default_cache_dir,
)
from room_reasoner.domain.labels import canonical_objects
from room_reasoner.domain.prompts import Prompt, PromptScore
from room_reasoner.inprocess import InProcessReasoner
from room_reasoner.runtime.backends.base import ScoringBackend
from room_reasoner.runtime.backends.embedding import EmbeddingBackend
from room_reasoner.runtime.backends.factory import build_backend

REPO = Path(__file__).resolve().parents[1]
DEFAULT_OUT = REPO / "docs" / "results" / "2026-12-22-room-scoring-modes"
# Frontiers per request in the accuracy runs (more per request: fewer calls, same answers).
EVAL_FRONTIERS = 16
# Frontiers per timed request (the agent's request size) and timed requests per configuration.
REQUEST_FRONTIERS = 4
DEFAULT_TIMING_REQUESTS = 10
OLD_DEFAULT = "calibrated"


class MemoBackend(ScoringBackend):
    """A loaded backend behind the study's on-disk prompt-score cache (whole-sentence scores,
    so every mode can use them)."""

    def __init__(self, inner: ScoringBackend, cache: lms.ScoreCache) -> None:
        self.inner, self.cache, self.name = inner, cache, inner.name
        self.scored = 0

    @property
    def model_id(self) -> str:
        return self.inner.model_id

    def load(self) -> None:
        self.inner.load()

    def info(self) -> dict[str, Any]:
        return self.inner.info()

    def score(self, prompts: Sequence[Prompt]) -> list[PromptScore]:
        todo = [p for p in dict.fromkeys(prompts) if self.cache.get(p) is None]
        if todo:
            # Whole-sentence scores for every mode: the prefix-only mode, served by the same
            # inner backend, leaves it set to first-token scoring.
            self.inner.need_totals = True
            self.inner.first_token_only = False
            for p, s in zip(todo, self.inner.score(todo), strict=True):
                self.cache.put(p, s)
            self.scored += len(todo)
        out = [self.cache.get(p) for p in prompts]
        return [s for s in out if s is not None]


def subject(room_objects: Sequence[str]) -> list[str]:
    return list(canonical_objects(list(room_objects)).kept)


def evaluate(
    reasoner: InProcessReasoner, room_set: RoomSet, *, with_p_true: bool = False
) -> dict[str, Any]:
    """top1, p_true, n and `hits` (1/0 per room, in set order, for paired differences);
    `with_p_true`: also `p_trues`, each room's P(true)."""
    labels = list(DEFAULT_ROOMS)
    correct, p_true = 0, 0.0
    hits: list[int] = []
    p_trues: list[float] = []
    rooms = room_set.rooms
    for lo in range(0, len(rooms), EVAL_FRONTIERS):
        chunk = rooms[lo : lo + EVAL_FRONTIERS]
        body = {"frontiers": [{"objects": subject(r.objects)} for r in chunk]}
        dists = reasoner.room_distribution(body)["distributions"]
        for room, dist in zip(chunk, dists, strict=True):
            top = labels[max(range(len(dist)), key=dist.__getitem__)]
            correct += top in room.truth
            hits.append(int(top in room.truth))
            p_trues.append(sum(p for lab, p in zip(labels, dist, strict=True) if lab in room.truth))
            p_true += p_trues[-1]
    n = len(rooms)
    out = {"top1": correct / n, "p_true": p_true / n, "n": n, "hits": hits}
    return out | {"p_trues": p_trues} if with_p_true else out


def accuracy(
    sets: list[RoomSet], lm: ScoringBackend, emb: EmbeddingBackend
) -> dict[str, dict[str, dict[str, Any]]]:
    """{configuration: {set name: metrics}} for every LM mode and the embedding backend."""
    base = Settings(backend="packaged", cache_size=1 << 16, score_tables=False)
    # The prefix-only mode scores through the real backend's first-token pass (the memo holds
    # whole-sentence scores only); it is cheap.
    inner = lm.inner if isinstance(lm, MemoBackend) else lm
    configs: list[tuple[str, Settings, ScoringBackend]] = [
        (
            f"packaged/{mode}",
            base.with_overrides(scoring=mode),
            inner if mode in PREFIX_ONLY_SCORING_MODES else lm,
        )
        for mode in SCORING_MODES
    ]
    configs.append(("embedding/object_nb", base.with_overrides(backend="embedding"), emb))
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for name, settings, backend in configs:
        start = time.perf_counter()
        with InProcessReasoner(settings, backend=backend) as reasoner:
            out[name] = {s.name: evaluate(reasoner, s) for s in sets}
        print(f"{name}: {time.perf_counter() - start:.0f} s", flush=True)
    return out


# Paired top-1 differences reported: (A, B) = A minus B on the same rooms.
PAIRS = (
    ("packaged/object_nb", "packaged/calibrated"),
    ("embedding/object_nb", "packaged/object_nb"),
    ("packaged/object_nb_prefix", "packaged/object_nb"),
)


def paired(acc: dict[str, Any], sets: list[RoomSet]) -> dict[str, dict[str, dict[str, Any]]]:
    """{"A - B": {set: paired top-1 difference, 95 % bootstrap interval}}."""
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for a, b in PAIRS:
        rows = {}
        for s in sets:
            ha, hb = acc[a][s.name]["hits"], acc[b][s.name]["hits"]
            d = paired_difference("top1", dict(enumerate(ha)), dict(enumerate(hb)), a, b)
            rows[s.name] = d.to_json()
        out[f"{a} - {b}"] = rows
    return out


def timing_requests(sets: list[RoomSet], n: int) -> list[dict[str, Any]]:
    """n bodies of REQUEST_FRONTIERS frontiers, the held-out rooms in a fixed stride order."""
    rooms = [r for s in sets if s.split == "held-out" for r in s.rooms]
    stride = max(1, len(rooms) // (n * REQUEST_FRONTIERS))
    picked = rooms[::stride][: n * REQUEST_FRONTIERS]
    return [
        {"frontiers": [{"objects": subject(r.objects)} for r in picked[k : k + REQUEST_FRONTIERS]]}
        for k in range(0, len(picked), REQUEST_FRONTIERS)
    ]


def _timed(fn: Callable[[], object]) -> float:
    start = time.perf_counter()
    fn()
    return (time.perf_counter() - start) * 1000.0


def measure(sets: list[RoomSet], n: int, cache_dir: Path) -> dict[str, Any]:
    """Median ms per request of each configuration, requests interleaved across them."""
    requests = timing_requests(sets, n)
    lm = build_backend(Settings(backend="packaged", torch_threads=1, cache_dir=cache_dir))
    lm.load()
    emb = EmbeddingBackend(torch_threads=1)
    emb.load()
    one = Settings(backend="packaged", cache_size=1, score_tables=False, torch_threads=1)
    old = InProcessReasoner(one.with_overrides(scoring=OLD_DEFAULT), backend=lm)
    warmup = {"frontiers": [{"objects": ["bed"]}]}
    old.room_distribution(warmup)  # content-free scores cached, as in a running service
    keys = ("calibrated", "nb_cold", "nb_warm", "prefix_cold", "prefix_warm")
    times: dict[str, list[float]] = {k: [] for k in (*keys, "emb_cold", "emb_warm")}
    # The prefix-only mode gets its own backend: a reasoner sets its backend's scoring path
    # (first-token or whole continuation) once, at construction, as one service serves one mode.
    lm_prefix = build_backend(Settings(backend="packaged", torch_threads=1, cache_dir=cache_dir))
    lm_prefix.load()
    prefix = one.with_overrides(scoring=PREFIX_ONLY_SCORING_MODES[0])
    for body in requests:
        times["calibrated"].append(_timed(lambda b=body: old.room_distribution(b)))
        with InProcessReasoner(one, backend=lm) as nb:  # a new, empty score table
            times["nb_cold"].append(_timed(lambda b=body, r=nb: r.room_distribution(b)))
            times["nb_warm"].append(_timed(lambda b=body, r=nb: r.room_distribution(b)))
        with InProcessReasoner(prefix, backend=lm_prefix) as pr:  # its own new, empty table
            times["prefix_cold"].append(_timed(lambda b=body, r=pr: r.room_distribution(b)))
            times["prefix_warm"].append(_timed(lambda b=body, r=pr: r.room_distribution(b)))
        emb._vectors.clear()  # every object and label text new
        with InProcessReasoner(one.with_overrides(backend="embedding"), backend=emb) as er:
            times["emb_cold"].append(_timed(lambda b=body, r=er: r.room_distribution(b)))
            times["emb_warm"].append(_timed(lambda b=body, r=er: r.room_distribution(b)))
    old.close()
    med = {k: statistics.median(v) for k, v in times.items()}
    load = [round(x, 2) for x in os.getloadavg()]  # 1, 5, 15 min, at the end of the timing
    return {
        "median_ms": med,
        "requests": len(requests),
        "frontiers": REQUEST_FRONTIERS,
        "load": load,
    }


def cpu_model() -> str:
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return platform.processor() or "unknown"
    for line in out.splitlines():
        if line.startswith("Model name"):
            return line.split(":", 1)[1].strip()
    return "unknown"


def markdown(sets: list[RoomSet], acc: dict[str, Any], timing: dict[str, Any] | None) -> str:
    tag = {"tuning": "T", "held-out": "H"}
    head = [f"{s.name} ({tag[s.split]}, n={len(s.rooms)})" for s in sets]
    lines = [
        "# Scoring modes through the service: top-1 / mean P(true room)",
        "",
        f"Produced by `bench/eval_service_scoring.py` ({date.today()}); LM SmolLM2-135M-Instruct "
        "(packaged), embedding all-MiniLM-L6-v2. (T) = tuning set of the room-classifier study "
        "(the default and its temperature were chosen there; object_nb_prefix's scale was "
        "fitted on the same rooms by bench/eval_prefix_only.py), (H) = held-out.",
        "",
        "| configuration | " + " | ".join(head) + " |",
        "|---|" + "---|" * len(sets),
    ]
    for name, per_set in acc.items():
        cells = [f"{per_set[s.name]['top1']:.3f} / {per_set[s.name]['p_true']:.3f}" for s in sets]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Paired top-1 differences on the same rooms (mean, 95 % percentile-bootstrap interval, "
        "nav_agent.eval.paired):",
        "",
        "| difference | " + " | ".join(s.name for s in sets) + " |",
        "|---|" + "---|" * len(sets),
    ]
    for name, rows in paired(acc, sets).items():
        cells = [
            f"{rows[s.name]['mean']:+.3f} [{rows[s.name]['lo']:+.3f}, {rows[s.name]['hi']:+.3f}]"
            for s in sets
        ]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    if timing:
        med = timing["median_ms"]
        lines += [
            "",
            f"Median ms per {timing['frontiers']}-frontier request ({timing['requests']} requests "
            f"per configuration, interleaved; torch threads 1; {timing['cpu']}, shared and "
            f"loaded machine, load average {timing.get('load', 'not recorded')} at the end):",
            "",
            "| configuration | ms | ratio to calibrated (old default) |",
            "|---|---|---|",
        ]
        for key, what in (
            ("calibrated", "calibrated (old default)"),
            ("nb_warm", "object_nb, per-object table warm (new default, steady state)"),
            ("nb_cold", "object_nb, every object new (table cold)"),
            ("prefix_warm", "object_nb_prefix, table warm"),
            ("prefix_cold", "object_nb_prefix, every object new (table cold)"),
            ("emb_warm", "embedding, vectors warm"),
            ("emb_cold", "embedding, every text new"),
        ):
            lines.append(f"| {what} | {med[key]:.1f} | {med[key] / med['calibrated']:.4f} |")
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=None, help="shared data folder")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    parser.add_argument("--timing-requests", type=int, default=DEFAULT_TIMING_REQUESTS)
    parser.add_argument("--no-timing", action="store_true")
    parser.add_argument("--no-accuracy", action="store_true")
    args = parser.parse_args(argv)
    sets = load_room_sets_or_report(args.data)
    if sets is None:
        return 1
    cache_dir = default_cache_dir()
    acc: dict[str, Any] = {}
    if not args.no_accuracy:
        inner = build_backend(Settings(backend="packaged", torch_threads=2, cache_dir=cache_dir))
        inner.load()
        path = cache_dir / "bench" / "room_classifiers" / f"scores-{inner.model_id}.json"
        cache = lms.ScoreCache(path, inner.model_id)
        print(f"score cache {path}: {len(cache.data)} prompts", flush=True)
        lm = MemoBackend(inner, cache)
        emb = EmbeddingBackend(torch_threads=2)
        emb.load()
        acc = accuracy(sets, lm, emb)
        print(f"prompts scored outside the cache: {lm.scored}")
        cache.save()
    timing = None
    if not args.no_timing:
        timing = measure(sets, args.timing_requests, cache_dir)
        timing["cpu"] = cpu_model()
    args.out.mkdir(parents=True, exist_ok=True)
    if acc:
        meta = {
            "date": str(date.today()),
            "lm": "SmolLM2-135M-Instruct",
            "frontiers": EVAL_FRONTIERS,
        }
        sets_meta = [{"name": s.name, "split": s.split, "n": len(s.rooms)} for s in sets]
        body = {"meta": meta, "sets": sets_meta, "accuracy": acc, "paired": paired(acc, sets)}
        body["timing"] = timing
        (args.out / "results.json").write_text(json.dumps(body, indent=1) + "\n")
        (args.out / "results.md").write_text(markdown(sets, acc, timing))
    if timing:
        (args.out / "timing.json").write_text(json.dumps(timing, indent=1) + "\n")
    print(markdown(sets, acc, timing) if acc else json.dumps(timing, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
