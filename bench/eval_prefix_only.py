"""object_nb_prefix vs object_nb on the room tables: the prefix-only scale, fitted on the
tuning rooms, then top-1 and mean P(true room) on the same held-out rooms with paired
differences.

    python bench/eval_prefix_only.py [--data ../shared/data]
        [--out docs/results/2026-12-22-prefix-only-scoring]

1. Rows: for every object o of every room set (the service's canonical objects) and room r,
   the full path's log P(" {r}." | "A {o} is usually found in the") and the prefix-only
   log P(first token of " {r}" | the same prefix), each through the packaged SmolLM2 backend's
   own scoring path (packed rows; first-token pass); kept on disk so a rerun scores nothing.
2. Fit (tuning rooms only, the room-classifier study's protocol, bench/eval_room_classifiers:
   the rooms of procthor-large train and procthor-dev train in both object views pooled, one
   inverse temperature by the NLL of the true room, room_classifiers.fit_scales): the prefix
   rows' scale (OBJECT_NB_PREFIX_SCALE must equal it; the script stops and says so otherwise)
   and, as a check of the protocol, the full rows' (reported beside the served
   OBJECT_NB_SCALE, which stays as the study fitted it).
3. Evaluation through the service (InProcessReasoner, /room-distribution bodies, a fresh
   in-memory score table per mode that the service fills itself): top-1 and P(true) of both
   modes on every set, and on the held-out sets (never used for a choice) the paired
   difference prefix - full per room with its 95 % percentile-bootstrap interval
   (nav_agent.eval.paired). Rule fixed before the run: the prefix mode becomes the default only
   when no held-out interval of top-1 or P(true) lies wholly below 0.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from datetime import date
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import room_classifiers as rc
from classifier_features import prepare
from eval_service_scoring import evaluate
from room_sets import RoomSet, load_room_sets_or_report

from nav_agent.eval.paired import paired_difference
from room_reasoner.config import DEFAULT_ROOMS, Settings, default_cache_dir
from room_reasoner.domain import equations
from room_reasoner.domain.prompts import target_room_prompt
from room_reasoner.inprocess import InProcessReasoner
from room_reasoner.runtime.backends.hf import HFBackend
from room_reasoner.runtime.backends.packaged import PackagedBackend

REPO = Path(__file__).resolve().parents[1]
DEFAULT_OUT = REPO / "docs" / "results" / "2026-12-22-prefix-only-scoring"
ROOMS = tuple(DEFAULT_ROOMS)
# Objects scored per backend call in step 1 (and per save of the row cache).
CHUNK_OBJECTS = 64
# A fitted scale agrees with its named constant when within this (the constants keep 3
# significant digits; the study's rerun reproduced its scale to 1e-7).
SCALE_MATCH = 1e-4
PATHS = ("full", "prefix")
MODES = {"full": "object_nb", "prefix": "object_nb_prefix"}
CONSTANTS = {"full": equations.OBJECT_NB_SCALE, "prefix": equations.OBJECT_NB_PREFIX_SCALE}
CONSTANT_NAMES = {"full": "OBJECT_NB_SCALE", "prefix": "OBJECT_NB_PREFIX_SCALE"}


def object_rows(
    backend: HFBackend, objects: Sequence[str], cache_path: Path
) -> dict[str, dict[str, list[float]]]:
    """{path: {object: row over ROOMS}}, scoring only objects not in the cache file."""
    rows: dict[str, dict[str, list[float]]] = {p: {} for p in PATHS}
    key = f"{backend.model_id}|{backend.revision}"
    if cache_path.is_file():
        raw = json.loads(cache_path.read_text())
        if raw.get("key") == key:
            rows = raw["rows"]
    todo = [o for o in objects if any(o not in rows[p] for p in PATHS)]
    backend.need_totals = False
    for lo in range(0, len(todo), CHUNK_OBJECTS):
        chunk = todo[lo : lo + CHUNK_OBJECTS]
        prompts = [target_room_prompt(o, r) for o in chunk for r in ROOMS]
        for path in PATHS:
            backend.first_token_only = path == "prefix"
            values = [s.cont_logprob for s in backend.score(prompts)]
            for k, o in enumerate(chunk):
                rows[path][o] = values[k * len(ROOMS) : (k + 1) * len(ROOMS)]
        backend.first_token_only = False
        cache_path.parent.mkdir(parents=True, exist_ok=True)
        cache_path.write_text(json.dumps({"key": key, "rows": rows}))
        print(f"  rows: {min(lo + CHUNK_OBJECTS, len(todo))}/{len(todo)} objects", flush=True)
    return rows


def fit(rows: dict[str, list[float]], subjects: list[tuple[str, ...]], data: list[Any]) -> float:
    """The inverse temperature of the naive Bayes over `rows`, fitted on the tuning rooms."""
    per_object = {o: rc.log_softmax(np.asarray(v)) for o, v in rows.items()}
    nb = rc.naive_bayes_scores(subjects, per_object)
    tuning = [d for d in data if d.room_set.split == "tuning"]
    index = np.concatenate([d.index for d in tuning])
    truth = np.concatenate([d.truth for d in tuning])
    return rc.fit_scales([nb[index]], truth)[0]


def through_service(backend: HFBackend, sets: list[RoomSet]) -> dict[str, dict[str, Any]]:
    """{path: {set: evaluate(...) plus per-room P(true)}} through an InProcessReasoner."""
    base = Settings(backend="packaged", cache_size=1 << 16, score_tables=False)
    out: dict[str, dict[str, Any]] = {}
    for path in PATHS:
        start = time.perf_counter()
        with InProcessReasoner(base.with_overrides(scoring=MODES[path]), backend=backend) as r:
            out[path] = {s.name: evaluate(r, s, with_p_true=True) for s in sets}
        print(f"{MODES[path]} through the service: {time.perf_counter() - start:.0f} s")
    return out


def paired(acc: dict[str, Any], sets: list[RoomSet]) -> dict[str, dict[str, Any]]:
    """{set: {metric: prefix - full}} on the same rooms."""
    out: dict[str, dict[str, Any]] = {}
    for s in sets:
        out[s.name] = {}
        for metric, field in (("top1", "hits"), ("p_true", "p_trues")):
            a = dict(enumerate(acc["prefix"][s.name][field]))
            b = dict(enumerate(acc["full"][s.name][field]))
            d = paired_difference(metric, a, b, MODES["prefix"], MODES["full"])
            out[s.name][metric] = d.to_json()
    return out


def markdown(sets: list[RoomSet], acc: dict[str, Any], diffs: dict[str, Any], meta: Any) -> str:
    tag = {"tuning": "T", "held-out": "H"}
    lines = [
        "# object_nb_prefix vs object_nb: top-1 / mean P(true room)",
        "",
        f"Produced by `bench/eval_prefix_only.py` ({meta['date']}; packaged SmolLM2-135M, "
        "through the service). Scales fitted on the tuning rooms (T) only: "
        + ", ".join(f"{k} a = {v:.6f}" for k, v in meta["fitted_scales"].items())
        + "; served: "
        + ", ".join(f"{k} = {v}" for k, v in meta["served_scales"].items())
        + ". (H) = held-out, never used for a choice.",
        "",
        "| set | object_nb (full) | object_nb_prefix | top-1 prefix - full [95 %] "
        "| P(true) prefix - full [95 %] |",
        "|---|---|---|---|---|",
    ]
    for s in sets:
        f, p, d = acc["full"][s.name], acc["prefix"][s.name], diffs[s.name]
        cells = [
            f"{f['top1']:.3f} / {f['p_true']:.3f}",
            f"{p['top1']:.3f} / {p['p_true']:.3f}",
            *(
                f"{d[m]['mean']:+.3f} [{d[m]['lo']:+.3f}, {d[m]['hi']:+.3f}]"
                for m in ("top1", "p_true")
            ),
        ]
        lines.append(f"| {s.name} ({tag[s.split]}, n={len(s.rooms)}) | " + " | ".join(cells) + " |")
    lines += ["", f"Decision rule (fixed before the run): {meta['rule']}", ""]
    lines.append(f"Outcome: {meta['outcome']}")
    return "\n".join(lines) + "\n"


def served_scales_match(fitted: dict[str, float]) -> bool:
    """Prints each path's fitted scale; False (with what to change, on stderr) when the
    prefix-only path's served constant differs from its fit (the full path's is not refitted
    here)."""
    for path in PATHS:
        print(f"fitted {path} scale on the tuning rooms: {fitted[path]:.6f}")
        if abs(fitted[path] - CONSTANTS[path]) > SCALE_MATCH and path == "full":
            print(f"  (served {CONSTANT_NAMES[path]} = {CONSTANTS[path]}: not refitted here)")
        elif abs(fitted[path] - CONSTANTS[path]) > SCALE_MATCH:
            print(
                f"equations.{CONSTANT_NAMES[path]} = {CONSTANTS[path]} differs from the fit "
                f"{fitted[path]:.6f}; set it to {fitted[path]:.4g} and rerun",
                file=sys.stderr,
            )
            return False
    return True


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=None, help="shared data folder")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    parser.add_argument("--threads", type=int, default=1, help="torch threads")
    args = parser.parse_args(argv)
    sets = load_room_sets_or_report(args.data)
    if sets is None:
        return 1
    subjects, data = prepare(sets)
    objects = sorted({o for s in subjects for o in s})
    backend = PackagedBackend(default_cache_dir(), torch_threads=args.threads)
    backend.load()
    cache = default_cache_dir() / "bench" / "prefix_only" / f"rows-{backend.model_id}.json"
    print(f"{len(objects)} objects; row cache {cache}", flush=True)
    rows = object_rows(backend, objects, cache)
    fitted = {path: fit(rows[path], subjects, data) for path in PATHS}
    if not served_scales_match(fitted):
        return 2
    acc = through_service(backend, sets)
    diffs = paired(acc, sets)
    held = [s.name for s in sets if s.split == "held-out"]
    losing = [
        f"{name} {m}" for name in held for m in ("top1", "p_true") if diffs[name][m]["hi"] < 0
    ]
    meta = {
        "date": str(date.today()),
        "lm": backend.model_id,
        "fitted_scales": fitted,
        "served_scales": {CONSTANT_NAMES[p]: CONSTANTS[p] for p in PATHS},
        "rule": "object_nb_prefix becomes the default only if, on every held-out set, the "
        "95 % interval of its paired difference to object_nb (top-1 and P(true)) includes 0 "
        "or lies above it.",
        "outcome": (
            "not worse on every held-out set: may be the default"
            if not losing
            else "worse (interval below 0) on: " + ", ".join(losing) + "; stays an option"
        ),
    }
    args.out.mkdir(parents=True, exist_ok=True)
    slim = {
        path: {
            name: {k: v for k, v in m.items() if k not in ("hits", "p_trues")}
            for name, m in per.items()
        }
        for path, per in acc.items()
    }
    body = {"meta": meta, "accuracy": slim, "paired_prefix_minus_full": diffs}
    (args.out / "results.json").write_text(json.dumps(body, indent=1) + "\n")
    md = markdown(sets, acc, diffs, meta)
    (args.out / "results.md").write_text(md)
    print(md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
