"""Fit the embedding classifier's label weights on the real tuning rooms, choosing the L2
penalty by 5-fold building cross-validation, and ship the chosen fit.

    python bench/fit_label_weights.py [--data ../shared/data] [--model all-mpnet-base-v2]
        [--out docs/results/2026-12-22-real-room-scoring/label_weights] [--write]

The model (domain.calibration, equations.with_label_weights): score(r | O) = a * sum_o
cos(o, r) + b_r + sum_o w(o, r), over the 7 default rooms, fitted by the mean NLL of the true
room plus LAMBDA * sum w^2 (scipy L-BFGS-B, analytic gradient). Only labels present in at
least MIN_ROOMS tuning rooms get weights. The protocol (PROTOCOL.md of the record, addendum):
the real-tuning column is out-of-fold (FOLDS folds by building: sorted names permuted by
numpy.random.default_rng(SPLIT_SEED), building i in fold i mod FOLDS); the ProcTHOR agent
tuning columns use the fit on all tuning rooms; "none" (no label weights, a and b refitted)
is today's zero-shot default under the same protocol. Rule: every type recalled >= 0.40
out-of-fold, each agent column's paired top-1 difference against "none" not wholly below 0;
then the best mean top-1 over the three columns. `--write` ships the chosen fit as
services/room_reasoner/room_reasoner/data/label_weights/<model>.json. Nothing here reads the
validation buildings or the held-out ProcTHOR views.
"""

from __future__ import annotations

import argparse
import datetime
import json
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from eval_real_rooms import subject
from real_rooms import SPLIT_SEED, real_room_sets
from room_sets import MissingData, RoomSet, load_room_sets
from scipy.optimize import minimize
from scipy.special import log_softmax, logsumexp

from nav_agent.eval.paired import paired_difference
from room_reasoner.config import DEFAULT_ROOMS, Settings
from room_reasoner.domain.calibration import LABEL_WEIGHTS_DIR
from room_reasoner.inprocess import InProcessReasoner

REPO = Path(__file__).resolve().parents[1]
DEFAULT_OUT = REPO / "docs" / "results" / "2026-12-22-real-room-scoring" / "label_weights"
SHIP_DIR = REPO / "services" / "room_reasoner" / "room_reasoner" / "data" / LABEL_WEIGHTS_DIR
FOLDS = 5
MIN_ROOMS = 3  # a label needs this many tuning rooms to get weights
LAMBDAS = (0.003, 0.01, 0.03)  # the L2 penalties tried (PROTOCOL.md addendum)
MIN_RECALL = 0.40
AGENT_TUNING = ("large/agent", "dev-train/agent")
START_SCALE = 15.0


@dataclass
class Features:
    """Per room: E (n, 7) summed cosines, B (n, V) label presence, M (n, 7) true rooms."""

    E: np.ndarray
    B: np.ndarray
    M: np.ndarray


def features(room_set: RoomSet, cos: dict[str, np.ndarray], vocab: list[str]) -> Features:
    index = {o: i for i, o in enumerate(vocab)}
    rooms = list(DEFAULT_ROOMS)
    E = np.zeros((len(room_set.rooms), len(rooms)))
    B = np.zeros((len(room_set.rooms), len(vocab)))
    M = np.zeros((len(room_set.rooms), len(rooms)), dtype=bool)
    for i, room in enumerate(room_set.rooms):
        objs = subject(room.objects)
        E[i] = np.sum([cos[o] for o in objs], axis=0)
        for o in objs:
            if o in index:
                B[i, index[o]] = 1.0
        M[i] = [r in room.truth for r in rooms]
    return Features(E, B, M)


def fit(f: Features, lam: float | None, weights: np.ndarray | None = None) -> dict[str, Any]:
    """a, centred b and W (V, 7) minimising the penalised NLL (a weighted mean over the rows
    when `weights` is given); lam None: no W."""
    n, k = f.M.shape
    v = f.B.shape[1] if lam is not None else 0
    w = np.full(n, 1.0 / n) if weights is None else np.asarray(weights, float) / np.sum(weights)

    def loss(p: np.ndarray) -> tuple[float, np.ndarray]:
        a, b, W = p[0], p[1 : k + 1], p[k + 1 :].reshape(v, k)
        logits = a * f.E + b + (f.B @ W if v else 0.0)
        logp = log_softmax(logits, axis=1)
        true = logsumexp(np.where(f.M, logp, -np.inf), axis=1)
        prob = np.exp(logp)
        q = np.where(f.M, np.exp(logp - true[:, None]), 0.0)
        g = (prob - q) * w[:, None]  # d loss / d logits
        grad = np.r_[np.sum(g * f.E), g.sum(0), (f.B.T @ g).ravel() if v else []]
        value = -float(np.dot(w, true))
        if v:
            value += lam * float(np.sum(W**2))
            grad[k + 1 :] += 2 * lam * W.ravel()
        return float(value), grad

    p0 = np.r_[START_SCALE, np.zeros(k + v * k)]
    x = minimize(loss, p0, jac=True, method="L-BFGS-B").x
    b = x[1 : k + 1]
    return {"scale": float(x[0]), "offsets": b - b.mean(), "W": x[k + 1 :].reshape(v, k)}


def predict(params: dict[str, Any], f: Features) -> np.ndarray:
    W = params["W"]
    logits = params["scale"] * f.E + params["offsets"] + (f.B @ W if W.size else 0.0)
    out: np.ndarray = np.exp(log_softmax(logits, axis=1))
    return out


def hits_and_recall(P: np.ndarray, M: np.ndarray) -> tuple[np.ndarray, dict[str, float]]:
    hits = M[np.arange(len(M)), P.argmax(1)].astype(float)
    recall = {r: float(hits[M[:, j]].mean()) for j, r in enumerate(DEFAULT_ROOMS) if M[:, j].any()}
    return hits, recall


def building_folds(room_set: RoomSet) -> np.ndarray:
    names = sorted({r.where for r in room_set.rooms})
    order = np.random.default_rng(SPLIT_SEED).permutation(len(names))
    fold_of = {names[j]: i % FOLDS for i, j in enumerate(order)}
    return np.array([fold_of[r.where] for r in room_set.rooms])


def out_of_fold(f: Features, folds: np.ndarray, lam: float | None) -> np.ndarray:
    P = np.zeros(f.M.shape)
    for k in range(FOLDS):
        te = folds == k
        train = Features(f.E[~te], f.B[~te], f.M[~te])
        P[te] = predict(fit(train, lam), Features(f.E[te], f.B[te], f.M[te]))
    return P


def summary(P: np.ndarray, M: np.ndarray) -> dict[str, Any]:
    hits, recall = hits_and_recall(P, M)
    return {
        "n": len(M),
        "top1": float(hits.mean()),
        "p_true": float((P * M).sum(1).mean()),
        "recall": recall,
        "hits": hits.tolist(),
    }


def evaluate(sets: dict[str, RoomSet], cos: dict[str, np.ndarray]) -> dict[str, Any]:
    tuning = sets["real-tuning"]
    vocab = labels_with_weights(tuning)
    feats = {name: features(s, cos, vocab) for name, s in sets.items()}
    folds = building_folds(tuning)
    results: dict[str, Any] = {"vocab": vocab, "candidates": {}}
    for lam in (None, *LAMBDAS):
        name = "none" if lam is None else f"lambda {lam}"
        cols = {
            "real-tuning (out-of-fold)": summary(
                out_of_fold(feats["real-tuning"], folds, lam), feats["real-tuning"].M
            )
        }
        params = fit(feats["real-tuning"], lam)
        for col in AGENT_TUNING:
            cols[col] = summary(predict(params, feats[col]), feats[col].M)
        results["candidates"][name] = {"lambda": lam, "columns": cols, "params": params}
        print(name, {c: round(m["top1"], 3) for c, m in cols.items()}, flush=True)
    return results


def labels_with_weights(tuning: RoomSet) -> list[str]:
    counts: dict[str, int] = {}
    for room in tuning.rooms:
        for o in subject(room.objects):
            counts[o] = counts.get(o, 0) + 1
    return sorted(o for o, c in counts.items() if c >= MIN_ROOMS)


def choose(results: dict[str, Any]) -> str:
    """The protocol's rule (module docstring); sets `eligible`, `mean_top1`, `paired`."""
    cands = results["candidates"]
    base = cands["none"]["columns"]
    best, best_mean = "none", -1.0
    for name, c in cands.items():
        cols = c["columns"]
        c["paired"] = {}
        for col in AGENT_TUNING:
            d = paired_difference(
                "top1", dict(enumerate(cols[col]["hits"])), dict(enumerate(base[col]["hits"]))
            )
            c["paired"][col] = {"mean": d.mean, "low": d.lo, "high": d.hi}
        recall_ok = min(cols["real-tuning (out-of-fold)"]["recall"].values()) >= MIN_RECALL
        c["eligible"] = recall_ok and all(p["high"] >= 0 for p in c["paired"].values())
        c["mean_top1"] = float(np.mean([m["top1"] for m in cols.values()]))
        if c["eligible"] and c["mean_top1"] > best_mean:
            best, best_mean = name, c["mean_top1"]
    return best


def markdown(results: dict[str, Any], chosen: str) -> str:
    lines = [
        f"Label weights for {results['model']}: {len(results['vocab'])} labels "
        f"(in >= {MIN_ROOMS} tuning rooms). Chosen: **{chosen}**.",
        "",
        "| candidate | real-tuning top-1 (out-of-fold) | P(true) | recall per room "
        "| large/agent | dev-train/agent | paired vs none (large, dev-train) | eligible | mean |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, c in results["candidates"].items():
        cols = c["columns"]
        real = cols["real-tuning (out-of-fold)"]
        rec = ", ".join(f"{k} {v:.2f}" for k, v in real["recall"].items())
        pair = "; ".join(
            f"{p['mean']:+.3f} [{p['low']:+.3f}, {p['high']:+.3f}]" for p in c["paired"].values()
        )
        lines.append(
            f"| {name} | {real['top1']:.3f} | {real['p_true']:.3f} | {rec} "
            f"| {cols['large/agent']['top1']:.3f} | {cols['dev-train/agent']['top1']:.3f} "
            f"| {pair} | {'yes' if c['eligible'] else 'no'} | {c['mean_top1']:.3f} |"
        )
    return "\n".join(lines) + "\n"


def ship(results: dict[str, Any], chosen: str, path: Path) -> None:
    fit_info = {
        "script": "bench/fit_label_weights.py",
        "data": "Gibson 3D Scene Graph medium, the 60 tuning buildings (seed 20261222)",
        "lambda": results["candidates"][chosen]["lambda"],
        "min_rooms": MIN_ROOMS,
        "date": datetime.date.today().isoformat(),
    }
    write_fit(results, chosen, fit_info, path)


def write_fit(results: dict[str, Any], chosen: str, fit_info: dict[str, Any], path: Path) -> None:
    """The chosen candidate's scale, offsets and label weights as the package's fit file
    (domain.calibration.load_label_weighted reads it), with `fit_info` saying how it was made."""
    p = results["candidates"][chosen]["params"]
    data = {
        "model": results["model"],
        "rooms": list(DEFAULT_ROOMS),
        "scale": round(float(p["scale"]), 6),
        "offsets": [round(float(x), 6) for x in p["offsets"]],
        "label_weights": {
            o: [round(float(x), 6) for x in row]
            for o, row in zip(results["vocab"], p["W"], strict=True)
        },
        "fit": fit_info,
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=1) + "\n")


def fit_parser(doc: str | None, default_out: Path) -> argparse.ArgumentParser:
    """The command line of the label-weight fits (this script and fit_partial_views.py)."""
    ap = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--data", type=Path, default=None, help="shared data folder (HRO_SHARED_DATA)")
    ap.add_argument("--model", default="all-mpnet-base-v2", help="packaged embedding model")
    ap.add_argument("--out", type=Path, default=default_out)
    ap.add_argument("--write", action="store_true", help="ship the chosen fit in the package")
    return ap


def sets_and_cosines(
    data: Path | None, model: str, real_names: Sequence[str]
) -> tuple[dict[str, RoomSet], dict[str, np.ndarray]]:
    """The real room sets named and the agent-view tuning sets, and each object label's cosines
    to the 7 rooms under the packaged `model` (raises MissingData without the shared data)."""
    sets = {s.name: s for s in real_room_sets(data) if s.name in real_names}
    sets |= {s.name: s for s in load_room_sets(data) if s.name in AGENT_TUNING}
    settings = Settings(backend="embedding", model=model, rate_limit_rps=0)
    with InProcessReasoner(settings) as reasoner:
        clf: Any = reasoner.service.require_reasoner().classifier
        labels = sorted({o for s in sets.values() for r in s.rooms for o in subject(r.objects)})
        rows = clf.object_cosines(labels, list(DEFAULT_ROOMS))
    return sets, dict(zip(labels, rows, strict=True))


def main(argv: Sequence[str] | None = None) -> int:
    args = fit_parser(__doc__, DEFAULT_OUT).parse_args(argv)
    try:
        sets, cos = sets_and_cosines(args.data, args.model, ("real-tuning",))
    except MissingData as exc:
        print(f"error: {exc}; pass --data or set HRO_SHARED_DATA", file=sys.stderr)
        return 1
    results = evaluate(sets, cos)
    results["model"] = args.model
    chosen = choose(results)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "cv.md").write_text(markdown(results, chosen))
    for c in results["candidates"].values():
        c["params"] = {k: np.asarray(v).tolist() for k, v in c["params"].items()}
    (args.out / "cv.json").write_text(json.dumps(results | {"chosen": chosen}, indent=1))
    print(markdown(results, chosen))
    if args.write and chosen != "none":
        ship(results, chosen, SHIP_DIR / f"{args.model}.json")
        print(f"wrote {SHIP_DIR / f'{args.model}.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
