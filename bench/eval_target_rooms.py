"""How well the LM-derived M(target) matches the knowledge base, and the fallback ratio.

    python bench/eval_target_rooms.py [--out docs/results/2026-12-17-lm-target-rooms]

For every target of the knowledge base (room_reasoner/data/knowledge_base.json), the service
derives M(target) as it does for a target outside the knowledge base: P(r | target) from the
"target" prompt ("A {target} is usually found in the {room}.") under the scoring mode, then
eq. 6's fallback `equations.target_rooms_from_lm`, the rooms with P(r | target) >= ratio *
max_r' P(r' | target). Against the knowledge base's rooms K (within the 7 candidates):
precision |M & K| / |M| and recall |M & K| / |K|, pooled over targets (micro) and averaged
per target (macro), and the share of targets with M = K, for a sweep of the ratio.

Choice of KB_FALLBACK_RATIO (on this check, not on navigation): the ratio
with the best micro F1 for the default mode on the even-numbered targets (alphabetical
order, split "choose"); the odd-numbered ones (split "report") were not used for it. Ties go
to the larger ratio (fewer rooms, less search).

LM scores go through the study's on-disk prompt cache as in bench/eval_service_scoring.py
(SmolLM2-135M, packaged); the embedding backend is shown beside the LM modes.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from datetime import date
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

import lm_room_scores as lms
from eval_service_scoring import MemoBackend

from room_reasoner.config import DEFAULT_ROOMS, DEFAULT_SCORING, Settings, default_cache_dir
from room_reasoner.domain import equations
from room_reasoner.domain.knowledge_base import load_default_kb
from room_reasoner.runtime.assemble import build_reasoner
from room_reasoner.runtime.backends.base import ScoringBackend
from room_reasoner.runtime.backends.embedding import EmbeddingBackend
from room_reasoner.runtime.backends.factory import build_backend

REPO = Path(__file__).resolve().parents[1]
DEFAULT_OUT = REPO / "docs" / "results" / "2026-12-17-lm-target-rooms"
RATIOS = (0.02, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
# Configurations compared: (name, settings overrides); the first is the default.
CONFIGS: tuple[tuple[str, dict[str, str]], ...] = (
    (f"packaged/{DEFAULT_SCORING} (default)", {"scoring": DEFAULT_SCORING}),
    ("packaged/calibrated (old default)", {"scoring": "calibrated"}),
    ("packaged/room_loglik", {"scoring": "room_loglik"}),
    ("embedding/object_nb", {"backend": "embedding"}),
)
WORST_SHOWN = 15


def posteriors(
    settings: Settings, backend: ScoringBackend, targets: Sequence[str]
) -> list[list[float]]:
    """P(r | target) over the 7 rooms for each target, by the service's reasoner."""
    reasoner = build_reasoner(settings, backend)
    try:
        return reasoner.posteriors("target", [(t,) for t in targets], DEFAULT_ROOMS)
    finally:
        reasoner.close()


def scores(found: list[tuple[str, ...]], truth: list[tuple[str, ...]]) -> dict[str, float]:
    hit = sum(len(set(m) & set(k)) for m, k in zip(found, truth, strict=True))
    n_m, n_k = sum(len(m) for m in found), sum(len(k) for k in truth)
    prec, rec = hit / n_m, hit / n_k
    per = [(len(set(m) & set(k)), len(m), len(k)) for m, k in zip(found, truth, strict=True)]
    return {
        "precision": prec,
        "recall": rec,
        "f1": 2 * prec * rec / (prec + rec) if prec + rec else 0.0,
        "macro_precision": sum(h / m for h, m, _ in per) / len(per),
        "macro_recall": sum(h / k for h, _, k in per) / len(per),
        "exact": sum(set(m) == set(k) for m, k in zip(found, truth, strict=True)) / len(per),
        "rooms_per_target": n_m / len(found),
    }


def sweep(
    post: list[list[float]], truth: list[tuple[str, ...]], idx: Sequence[int]
) -> dict[float, dict[str, float]]:
    out = {}
    for ratio in RATIOS:
        found = [equations.target_rooms_from_lm(post[i], DEFAULT_ROOMS, ratio) for i in idx]
        out[ratio] = scores(found, [truth[i] for i in idx])
    return out


def choose(table: dict[float, dict[str, float]]) -> float:
    return max(RATIOS, key=lambda r: (round(table[r]["f1"], 9), r))


def markdown(res: dict[str, Any]) -> str:
    chosen = res["chosen_ratio"]
    lines = [
        "# LM-derived M(target) vs the knowledge base",
        "",
        f"Produced by `bench/eval_target_rooms.py` ({res['date']}); {res['n_targets']} knowledge-"
        f"base targets (choose split n={res['n_choose']}, report split n={res['n_report']}); "
        "KB rooms per target "
        f"{res['kb_rooms_per_target']:.2f}. Cells: micro precision / recall / F1, share exact.",
        "",
        f"Chosen KB_FALLBACK_RATIO = {chosen} (best micro F1 of the default mode on the choose "
        "split; ties to the larger ratio).",
        "",
    ]
    for name, per in res["configs"].items():
        lines += [f"## {name}", "", "| ratio | choose split | report split | all | rooms/target |"]
        lines.append("|---|---|---|---|---|")
        for ratio in RATIOS:
            key = str(ratio)
            cells = []
            for split in ("choose", "report", "all"):
                s = per[split][key]
                cells.append(
                    f"{s['precision']:.2f} / {s['recall']:.2f} / {s['f1']:.2f}, {s['exact']:.2f}"
                )
            mark = " **(chosen)**" if ratio == chosen else ""
            lines.append(
                f"| {ratio}{mark} | "
                + " | ".join(cells)
                + f" | {per['all'][key]['rooms_per_target']:.2f} |"
            )
        lines.append("")
    lines += [f"## Worst mismatches of the default mode at ratio {chosen}", ""]
    lines += ["| target | LM's rooms | knowledge base's rooms | Jaccard |", "|---|---|---|---|"]
    for w in res["worst"]:
        lines.append(
            f"| {w['target']} | {', '.join(w['lm'])} | {', '.join(w['kb'])} | {w['jaccard']:.2f} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args(argv)
    kb = load_default_kb()
    targets = sorted(t for t, rooms in kb.targets.items() if set(rooms) & set(DEFAULT_ROOMS))
    truth = [tuple(r for r in DEFAULT_ROOMS if r in kb.targets[t]) for t in targets]
    splits = {
        "choose": list(range(0, len(targets), 2)),
        "report": list(range(1, len(targets), 2)),
        "all": list(range(len(targets))),
    }
    cache_dir = default_cache_dir()
    inner = build_backend(Settings(backend="packaged", torch_threads=2, cache_dir=cache_dir))
    inner.load()
    path = cache_dir / "bench" / "room_classifiers" / f"scores-{inner.model_id}.json"
    cache = lms.ScoreCache(path, inner.model_id)
    lm = MemoBackend(inner, cache)
    emb = EmbeddingBackend(torch_threads=2)
    emb.load()
    base = Settings(backend="packaged", score_tables=False)
    configs: dict[str, Any] = {}
    post_default: list[list[float]] = []
    for name, over in CONFIGS:
        backend: ScoringBackend = emb if over.get("backend") == "embedding" else lm
        post = posteriors(base.with_overrides(**over), backend, targets)
        post_default = post_default or post
        configs[name] = {
            split: {str(r): s for r, s in sweep(post, truth, idx).items()}
            for split, idx in splits.items()
        }
        print(f"{name}: done", flush=True)
    chosen = choose(sweep(post_default, truth, splits["choose"]))
    worst = []
    for t, k, p in zip(targets, truth, post_default, strict=True):
        m = equations.target_rooms_from_lm(p, DEFAULT_ROOMS, chosen)
        jac = len(set(m) & set(k)) / len(set(m) | set(k))
        probs = {r: round(x, 3) for r, x in zip(DEFAULT_ROOMS, p, strict=True)}
        worst.append({"target": t, "lm": list(m), "kb": list(k), "jaccard": jac, "p": probs})
    worst.sort(key=lambda w: (w["jaccard"], w["target"]))
    res = {
        "date": str(date.today()),
        "lm": "SmolLM2-135M-Instruct",
        "n_targets": len(targets),
        "n_choose": len(splits["choose"]),
        "n_report": len(splits["report"]),
        "kb_rooms_per_target": sum(len(k) for k in truth) / len(truth),
        "ratios": list(RATIOS),
        "chosen_ratio": chosen,
        "configs": configs,
        "worst": worst[:WORST_SHOWN],
        "all_targets": worst,
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.json").write_text(json.dumps(res, indent=1) + "\n")
    (args.out / "results.md").write_text(markdown(res))
    print(markdown(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
