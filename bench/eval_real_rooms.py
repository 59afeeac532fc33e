"""Room classification on real homes and on the ProcTHOR agent views, through the service.

    python bench/eval_real_rooms.py [--data ../shared/data]
        [--out docs/results/2026-12-22-real-room-scoring] [--fit] [--lm-room-modes]

Sets (bench/real_rooms.py, bench/room_sets.py): real-tuning / real-validation (Gibson 3D
Scene Graph rooms of the 7 types, split by building), beyond-7-tuning / -validation (13
annotated room kinds sent as the request's `rooms`), the ProcTHOR agent views (tuning
large/agent, dev-train/agent; held-out dev-valtest/agent, apache/agent) and dev_rooms (a
check). Per configuration and set: top-1, mean P(true), NLL of the true room, expected
calibration error (ECE_BINS equal-width confidence bins), recall per true room; paired top-1
difference against the previous default (the same rooms, 95 % bootstrap interval).

Configurations: the service as configured today (`/room-distribution` bodies to an
InProcessReasoner): packaged SmolLM2 object_nb (per-token rows + fitted room offsets) and the
embedding backend with each packaged model; and the previous defaults, recomputed from the
same classifiers' per-object rows with the previous formulas (uncorrected rows with
OBJECT_NB_SCALE; MiniLM's mean cosine of the object's bare name times 37.18).
`--lm-room-modes` adds the whole-room prompt modes room_loglik and calibrated (slow: every
room is 7 LM prompts). `--fit` refits domain/calibration.py's numbers on real-tuning only
(the label-weighted default's numbers come from bench/fit_label_weights.py).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from real_rooms import BEYOND_SEVEN_LABELS, real_room_sets
from room_sets import MissingData, RoomSet, load_room_sets
from scipy.optimize import minimize
from scipy.special import log_softmax, logsumexp

from nav_agent.eval.paired import paired_difference
from room_reasoner.config import DEFAULT_ROOMS, Settings
from room_reasoner.domain import equations
from room_reasoner.domain.labels import canonical_objects
from room_reasoner.inprocess import InProcessReasoner

REPO = Path(__file__).resolve().parents[1]
DEFAULT_OUT = REPO / "docs" / "results" / "2026-12-22-real-room-scoring"
ECE_BINS = 15
FRONTIERS_PER_REQUEST = 16
AGENT_VIEWS = ("large/agent", "dev-train/agent", "dev-valtest/agent", "apache/agent")
PREVIOUS_DEFAULT = "packaged/object_nb, previous (uncorrected rows)"
PREVIOUS_MINILM_SCALE = 37.18
Classify = Callable[[list[list[str]], list[str]], list[list[float]]]


def subject(objects: Sequence[str]) -> list[str]:
    return list(canonical_objects(list(objects)).kept)


def labels_of(room_set: RoomSet) -> list[str]:
    return (
        list(BEYOND_SEVEN_LABELS) if room_set.name.startswith("beyond-7") else list(DEFAULT_ROOMS)
    )


def service_classify(reasoner: InProcessReasoner) -> Classify:
    def run(subjects: list[list[str]], labels: list[str]) -> list[list[float]]:
        out: list[list[float]] = []
        for lo in range(0, len(subjects), FRONTIERS_PER_REQUEST):
            body: dict[str, Any] = {
                "frontiers": [{"objects": s} for s in subjects[lo : lo + FRONTIERS_PER_REQUEST]],
                "rooms": labels,
            }
            out += reasoner.room_distribution(body)["distributions"]
        return out

    return run


def rows_classify(
    rows_of: Callable[[list[str], list[str]], list[list[float]]], rule: str
) -> Classify:
    """The previous defaults' formulas over a classifier's per-object rows."""

    def run(subjects: list[list[str]], labels: list[str]) -> list[list[float]]:
        out = []
        for objs in subjects:
            rows = rows_of(objs, labels)
            if rule == "lm":
                score = equations.object_nb_score(rows, equations.OBJECT_NB_SCALE)
            else:  # the mean cosine times 37.18 is the sum times 37.18 / |O|
                score = equations.embedding_object_score(rows, PREVIOUS_MINILM_SCALE / len(rows))
            out.append(equations.label_posterior(score))
        return out

    return run


def metrics(dists: list[list[float]], room_set: RoomSet, labels: list[str]) -> dict[str, Any]:
    truth = np.array([[lab in r.truth for lab in labels] for r in room_set.rooms])
    return array_metrics(np.asarray(dists, dtype=np.float64), truth, labels)


def array_metrics(P: np.ndarray, truth: np.ndarray, labels: Sequence[str]) -> dict[str, Any]:
    """Top-1, mean P(true), NLL, ECE (ECE_BINS bins), recall per label and the per-row hits of
    distributions `P` (rows x labels) against the acceptable labels `truth` (same shape)."""
    hits = truth[np.arange(len(P)), P.argmax(1)]
    p_true = (P * truth).sum(1)
    conf = P.max(1)
    bins = np.minimum((conf * ECE_BINS).astype(int), ECE_BINS - 1)
    ece = sum(
        (bins == k).mean() * abs(hits[bins == k].mean() - conf[bins == k].mean())
        for k in range(ECE_BINS)
        if (bins == k).any()
    )
    recall = {
        lab: float(hits[truth[:, j]].mean()) for j, lab in enumerate(labels) if truth[:, j].any()
    }
    return {
        "n": len(P),
        "top1": float(hits.mean()),
        "p_true": float(p_true.mean()),
        "nll": float(-np.log(np.maximum(p_true, 1e-12)).mean()),
        "ece": float(ece),
        "recall": recall,
        "hits": [int(h) for h in hits],
    }


def evaluate(classify: Classify, sets: list[RoomSet]) -> dict[str, dict[str, Any]]:
    out = {}
    for room_set in sets:
        labels = labels_of(room_set)
        dists = classify([subject(r.objects) for r in room_set.rooms], labels)
        out[room_set.name] = metrics(dists, room_set, labels)
        print(f"  {room_set.name}: top-1 {out[room_set.name]['top1']:.3f}", flush=True)
    return out


def fit_calibration(rows: list[np.ndarray], truth: np.ndarray, start: float) -> dict[str, Any]:
    """Scale a and centred offsets b minimising the NLL of score = a * sum rows + b."""
    sums = np.stack([r.sum(0) for r in rows])

    def nll(p: np.ndarray) -> float:
        logp = log_softmax(p[0] * sums + p[1:], axis=1)
        return float(-np.mean(logsumexp(np.where(truth, logp, -np.inf), axis=1)))

    x = minimize(nll, np.r_[start, np.zeros(sums.shape[1])], method="L-BFGS-B").x
    return {
        "scale": float(x[0]),
        "offsets": dict(zip(DEFAULT_ROOMS, (x[1:] - x[1:].mean()).tolist(), strict=True)),
    }


def classifier_rows(
    reasoner: InProcessReasoner,
) -> Callable[[list[str], list[str]], list[list[float]]]:
    """Per-object rows of the service's classifier: LM continuation log-likelihoods
    (object_nb) or cosines (embedding)."""
    clf: Any = reasoner.service.require_reasoner().classifier
    if hasattr(clf, "object_cosines"):
        return lambda objs, labels: clf.object_cosines(objs, labels).tolist()
    return lambda objs, labels: clf.object_rows("room", objs, labels)


def run_config(
    name: str, settings: Settings, sets: list[RoomSet], previous: str | None, fit: bool
) -> dict[str, dict[str, Any]]:
    """Evaluate one served configuration (and, with `previous`, the previous formula over
    the same classifier's rows under the name `previous`)."""
    results: dict[str, dict[str, Any]] = {}
    with InProcessReasoner(settings) as reasoner:
        print(name, flush=True)
        results[name] = evaluate(service_classify(reasoner), sets)
        rows_of = classifier_rows(reasoner)
        if previous:
            print(previous, flush=True)
            rule = "lm" if settings.backend == "packaged" else "embedding"
            results[previous] = evaluate(rows_classify(rows_of, rule), sets)
        label_weighted = settings.backend == "embedding" and settings.label_weights
        if fit and settings.scoring == "object_nb" and not label_weighted:
            tuning = next(s for s in sets if s.name == "real-tuning")
            labels = list(DEFAULT_ROOMS)
            rows = [np.asarray(rows_of(subject(r.objects), labels)) for r in tuning.rooms]
            if settings.backend == "packaged":
                clf: Any = reasoner.service.require_reasoner().classifier
                tokens = np.asarray(clf.label_tokens(labels), dtype=np.float64)
                rows = [log_softmax(r / tokens, axis=1) for r in rows]
            truth = np.array([[lab in r.truth for lab in labels] for r in tuning.rooms])
            results[name]["fitted"] = fit_calibration(rows, truth, 1.0)
            print("  fitted", results[name]["fitted"], flush=True)
    return results


def paired_rows(results: dict[str, dict[str, Any]], base: str) -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {}
    for name, per_set in results.items():
        for set_name, m in per_set.items():
            ref = results[base].get(set_name)
            if name == base or set_name == "fitted" or ref is None:
                continue
            d = paired_difference(
                "top1", dict(enumerate(m["hits"])), dict(enumerate(ref["hits"])), name, base
            )
            out.setdefault(name, {})[set_name] = {"mean": d.mean, "low": d.lo, "high": d.hi}
    return out


def markdown(results: dict[str, dict[str, Any]], paired: dict[str, dict[str, Any]]) -> str:
    lines = []
    for name, per_set in results.items():
        lines += [
            f"### {name}",
            "",
            "| set | n | top-1 | P(true) | NLL | ECE | recall per room "
            "| top-1 minus previous default [95 %] |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for set_name, m in per_set.items():
            if set_name == "fitted":
                continue
            rec = ", ".join(f"{k} {v:.2f}" for k, v in m["recall"].items())
            d = paired.get(name, {}).get(set_name)
            diff = f"{d['mean']:+.3f} [{d['low']:+.3f}, {d['high']:+.3f}]" if d else ""
            lines.append(
                f"| {set_name} | {m['n']} | {m['top1']:.3f} | {m['p_true']:.3f} | {m['nll']:.3f} "
                f"| {m['ece']:.3f} | {rec} | {diff} |"
            )
        lines.append("")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--data", type=Path, default=None, help="shared data folder (HRO_SHARED_DATA)")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    ap.add_argument("--fit", action="store_true", help="refit the calibrations on real-tuning")
    ap.add_argument("--lm-room-modes", action="store_true", help="add room_loglik, calibrated")
    args = ap.parse_args(argv)
    try:
        sets = real_room_sets(args.data)
        sets += [
            s for s in load_room_sets(args.data) if s.name in AGENT_VIEWS or s.name == "dev_rooms"
        ]
    except MissingData as exc:
        print(f"error: {exc}; pass --data or set HRO_SHARED_DATA", file=sys.stderr)
        return 1
    base = Settings(cache_size=1 << 16, score_tables=False, rate_limit_rps=0)
    configs: list[tuple[str, Settings, str | None]] = [
        ("packaged/object_nb", base.with_overrides(backend="packaged"), PREVIOUS_DEFAULT),
        (
            "embedding/all-mpnet-base-v2 + label weights (default)",
            base.with_overrides(backend="embedding", model="all-mpnet-base-v2"),
            None,
        ),
        (
            "embedding/all-mpnet-base-v2, zero-shot (label weights off)",
            base.with_overrides(
                backend="embedding", model="all-mpnet-base-v2", label_weights=False
            ),
            None,
        ),
        (
            "embedding/all-MiniLM-L6-v2",
            base.with_overrides(backend="embedding", model="all-MiniLM-L6-v2", label_weights=False),
            "embedding/all-MiniLM-L6-v2, previous (mean cosine of the bare name)",
        ),
    ]
    if args.lm_room_modes:
        configs += [
            (f"packaged/{m}", base.with_overrides(backend="packaged", scoring=m), None)
            for m in ("room_loglik", "calibrated")
        ]
    results: dict[str, dict[str, Any]] = {}
    for name, settings, previous in configs:
        results |= run_config(name, settings, sets, previous, args.fit)
    paired = paired_rows(results, PREVIOUS_DEFAULT)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.json").write_text(
        json.dumps({"results": results, "paired": paired}, indent=1)
    )
    (args.out / "results.md").write_text(markdown(results, paired))
    print(markdown(results, paired))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
