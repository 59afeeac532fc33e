"""Fit the embedding classifier for partial views of rooms as well as whole rooms, on the real
tuning rooms, and ship the chosen fit.

    python bench/fit_partial_views.py [--data ../shared/data] [--model all-mpnet-base-v2]
        [--out docs/results/2026-12-25-partial-view-rooms] [--write]

Why: the agent never sends a whole room. A frontier's window or a region of its map holds
the part of a room seen so far, often one to three objects. The default's fit
(bench/fit_label_weights.py) saw whole rooms only, where few objects mostly means a hallway:
its hallway offset (+3.2) outweighs one object's evidence, so a single refrigerator, sofa or
oven reads as a hallway. Out of fold on one-object views of the real tuning rooms it answers
hallway for 55 % of them (7 % are hallways), top-1 0.43; 0.78 on views of 4 or more objects.

The model is the default's (score(r | O) = a * sum_o cos(o, r) + b_r + sum_o w(o, r), the
labels in >= MIN_ROOMS tuning rooms weighted), fitted by the weighted NLL of the true room on
whole rooms and on VIEWS_PER_ROOM views of each room: random sub-lists of its distinct
objects, sizes uniform in 1 .. n - 1 (rooms with n >= 2), seed VIEW_SEED. A candidate is
(lambda, view share s): the whole room weighs 1 - s and its views s together; s = 0 is
today's fit.

The protocol, fixed before the run. Columns, all on tuning data: real-tuning whole rooms and
real-tuning views out-of-fold (FOLDS folds by building as bench/fit_label_weights.py), and
the ProcTHOR agent tuning views (large/agent, dev-train/agent) with the fit on all tuning
rooms. Rule: every type recalled >= MIN_RECALL on the whole rooms out-of-fold, then the best
mean top-1 over the four columns. The real-validation buildings (whole rooms and their views)
are scored once after the choice, for the chosen candidate, today's (lambda 0.003, s = 0)
and the chosen partial-view fit (addendum below), with the paired top-1
difference against today's (95 % bootstrap over the buildings); they choose nothing.

Partial views, an addendum written after the first run (which kept today's fit for whole
rooms: the view fits lose whole-room hallways): the service serves a second fit to requests
whose `view` is "partial" (domain.calibration.PARTIAL_VIEW). Its rule: among the candidates
with views (share > 0, share 1 = views alone), the lowest mean NLL of the true room over the
three views columns (real-tuning views out-of-fold, large/agent, dev-train/agent); NLL, not
top-1, since on a partial view the rare types (a hallway is 7 % of one-object views) should
keep probability rather than win the argmax. When the addendum was written the real-validation
numbers of (0.003, 0.75) had been seen; none of the others.

Second addendum (2026-12-25, after hro's windows became partial views): the first partial rule
shipped a fit that never answers hallway on the real-validation views (recall 0.00, office
0.15), a default blind to a room type on real rooms. The rule now first keeps the candidates
that recall every type >= MIN_RECALL on the real-tuning views out-of-fold, the whole-room
rule's condition on the views column, then takes the lowest views NLL among them. Written
knowing the tuning columns of every candidate (fits.json) and the validation numbers of the
first choice; the validation numbers of the new choice had not been computed.
Exit status 2, nothing written but fits.json, when no candidate meets a rule's recall condition.
`--write` ships the chosen fits as
services/room_reasoner/room_reasoner/data/label_weights/<model>.json (whole rooms) and
<model>.partial-view.json (partial views).
"""

from __future__ import annotations

import datetime
import json
import sys
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from eval_real_rooms import array_metrics, subject
from fit_label_weights import (
    AGENT_TUNING,
    FOLDS,
    MIN_RECALL,
    MIN_ROOMS,
    SHIP_DIR,
    Features,
    building_folds,
    features,
    fit,
    fit_parser,
    labels_with_weights,
    predict,
    sets_and_cosines,
    write_fit,
)
from room_sets import LabelledRoom, MissingData, RoomSet

from nav_agent.eval.paired import cluster_bootstrap_interval
from room_reasoner.config import DEFAULT_ROOMS
from room_reasoner.domain.calibration import PARTIAL_VIEW_SUFFIX

REPO = Path(__file__).resolve().parents[1]
DEFAULT_OUT = REPO / "docs" / "results" / "2026-12-25-partial-view-rooms"
VIEWS_PER_ROOM = 8
VIEW_SEED = 20261225
VIEW_SHARES = (0.0, 0.5, 0.75, 1.0)
LAMBDAS = (0.003, 0.01, 0.03)  # as bench/fit_label_weights.py
BOOTSTRAP = 10000  # resamples of the validation buildings
TODAY = (0.003, 0.0)  # (lambda, view share) of the fit shipped before this script
REAL_TUNING, REAL_VALIDATION = "real-tuning", "real-validation"
FULL_OOF, VIEWS_OOF = "real-tuning whole rooms (out-of-fold)", "real-tuning views (out-of-fold)"


def room_views(room_set: RoomSet, per_room: int, seed: int) -> tuple[RoomSet, np.ndarray]:
    """`per_room` random views of each room with n >= 2 distinct objects (sizes uniform in
    1 .. n - 1, objects without replacement), and the index of each view's room."""
    rng = np.random.default_rng(seed)
    views: list[LabelledRoom] = []
    owner: list[int] = []
    for i, room in enumerate(room_set.rooms):
        objs = list(dict.fromkeys(subject(room.objects)))
        if len(objs) < 2:
            continue
        for _ in range(per_room):
            size = int(rng.integers(1, len(objs)))
            pick = rng.choice(len(objs), size=size, replace=False)
            views.append(replace(room, objects=tuple(objs[j] for j in sorted(pick))))
            owner.append(i)
    about = f"{per_room} random views of each room of {room_set.name} (seed {seed})"
    views_set = RoomSet(f"{room_set.name} views", room_set.split, tuple(views), about)
    return views_set, np.array(owner, dtype=int)


def stack(a: Features, b: Features) -> Features:
    return Features(np.r_[a.E, b.E], np.r_[a.B, b.B], np.r_[a.M, b.M])


def take(f: Features, rows: np.ndarray) -> Features:
    return Features(f.E[rows], f.B[rows], f.M[rows])


def fit_with_views(
    full: Features, views: Features, owner: np.ndarray, lam: float, share: float
) -> dict[str, Any]:
    """The fit on whole rooms (weight 1 - share each) and their views (share / views of the
    room each); share 0: the whole rooms alone."""
    if share == 0.0 or len(owner) == 0:
        return fit(full, lam)
    per_room = np.bincount(owner, minlength=len(full.M))
    w = np.r_[np.full(len(full.M), 1.0 - share), share / per_room[owner]]
    return fit(stack(full, views), lam, w)


def metrics(P: np.ndarray, M: np.ndarray) -> dict[str, Any]:
    """eval_real_rooms.array_metrics over the default rooms."""
    return array_metrics(P, M, DEFAULT_ROOMS)


def by_size(P: np.ndarray, M: np.ndarray, views: RoomSet) -> dict[str, dict[str, float]]:
    """Per view size (1, 2, 3, 4 or more objects): views, top-1, the share answered hallway
    and the share that are hallways."""
    sizes = np.array([len(v.objects) for v in views.rooms])
    hall = list(DEFAULT_ROOMS).index("hallway")
    out = {}
    for label, sel in (("1", sizes == 1), ("2", sizes == 2), ("3", sizes == 3), ("4+", sizes >= 4)):
        if sel.any():
            pred = P[sel].argmax(1)
            out[label] = {
                "n": int(sel.sum()),
                "top1": float(M[sel][np.arange(sel.sum()), pred].mean()),
                "answered_hallway": float((pred == hall).mean()),
                "hallway": float(M[sel][:, hall].mean()),
            }
    return out


def out_of_fold(
    full: Features, views: Features, owner: np.ndarray, folds: np.ndarray, lam: float, share: float
) -> tuple[np.ndarray, np.ndarray]:
    """Out-of-fold predictions of the whole rooms and of their views."""
    P_full, P_views = np.zeros(full.M.shape), np.zeros(views.M.shape)
    for k in range(FOLDS):
        te, vte = folds == k, folds[owner] == k
        keep = np.flatnonzero(~te)
        remap = np.full(len(te), -1)
        remap[keep] = np.arange(keep.size)
        params = fit_with_views(
            take(full, keep), take(views, np.flatnonzero(~vte)), remap[owner[~vte]], lam, share
        )
        P_full[te] = predict(params, take(full, np.flatnonzero(te)))
        P_views[vte] = predict(params, take(views, np.flatnonzero(vte)))
    return P_full, P_views


def candidates(sets: dict[str, RoomSet], cos: dict[str, np.ndarray]) -> dict[str, Any]:
    """Every (lambda, share) scored on the tuning columns, with its fit on all tuning rooms."""
    tuning = sets[REAL_TUNING]
    vocab = labels_with_weights(tuning)
    view_set, owner = room_views(tuning, VIEWS_PER_ROOM, VIEW_SEED)
    full, views = features(tuning, cos, vocab), features(view_set, cos, vocab)
    folds = building_folds(tuning)
    out: dict[str, Any] = {"vocab": vocab, "views": len(owner), "candidates": {}}
    for lam in LAMBDAS:
        for share in VIEW_SHARES:
            P_full, P_views = out_of_fold(full, views, owner, folds, lam, share)
            cols = {FULL_OOF: metrics(P_full, full.M), VIEWS_OOF: metrics(P_views, views.M)}
            params = fit_with_views(full, views, owner, lam, share)
            for col in AGENT_TUNING:
                f = features(sets[col], cos, vocab)
                cols[col] = metrics(predict(params, f), f.M)
            name = f"lambda {lam}, views {share}"
            out["candidates"][name] = {"lambda": lam, "share": share, "columns": cols}
            out["candidates"][name]["by_size"] = by_size(P_views, views.M, view_set)
            out["candidates"][name]["params"] = params
            print(name, {c: round(m["top1"], 3) for c, m in cols.items()}, flush=True)
    return out


class NoEligibleFit(RuntimeError):
    """No candidate meets a rule's recall condition; `main` writes the candidates' table and
    exits 2 rather than ship or describe a choice."""


def choose_partial(results: dict[str, Any]) -> str:
    """The partial-view rule (module docstring, second addendum): among the candidates with
    views (share > 0) that recall every type >= MIN_RECALL on the real-tuning views
    out-of-fold (`views_eligible`), the lowest mean NLL of the true room over the views
    columns."""
    cols = (VIEWS_OOF, *AGENT_TUNING)
    cands = {n: c for n, c in results["candidates"].items() if c["share"] > 0}
    for c in cands.values():
        c["views_nll"] = float(np.mean([c["columns"][col]["nll"] for col in cols]))
        c["views_eligible"] = min(c["columns"][VIEWS_OOF]["recall"].values()) >= MIN_RECALL
    eligible = [n for n, c in cands.items() if c["views_eligible"]]
    if not eligible:
        raise NoEligibleFit("no candidate with views recalls every room type on the tuning views")
    return min(eligible, key=lambda n: cands[n]["views_nll"])


def choose(results: dict[str, Any]) -> str:
    """The protocol's rule (module docstring); sets `eligible` and `mean_top1`."""
    best, best_mean = "", -1.0
    for name, c in results["candidates"].items():
        cols = c["columns"]
        c["eligible"] = min(cols[FULL_OOF]["recall"].values()) >= MIN_RECALL
        c["mean_top1"] = float(np.mean([m["top1"] for m in cols.values()]))
        if c["eligible"] and c["mean_top1"] > best_mean:
            best, best_mean = name, c["mean_top1"]
    if not best:
        raise NoEligibleFit("no candidate recalls every room type on the whole tuning rooms")
    return best


def validation(
    results: dict[str, Any],
    sets: dict[str, RoomSet],
    cos: dict[str, np.ndarray],
    chosen: str,
    partial: str,
) -> dict[str, Any]:
    """The chosen whole-room fit, today's and the chosen partial-view fit on the
    real-validation whole rooms and their views, with the paired top-1 differences against
    today's (whole rooms: chosen; views: partial)."""
    vocab = results["vocab"]
    view_set, _ = room_views(sets[REAL_VALIDATION], VIEWS_PER_ROOM, VIEW_SEED + 1)
    cols = {
        "real-validation whole rooms": features(sets[REAL_VALIDATION], cos, vocab),
        "real-validation views": features(view_set, cos, vocab),
    }
    buildings = {
        "real-validation whole rooms": [r.where for r in sets[REAL_VALIDATION].rooms],
        "real-validation views": [r.where for r in view_set.rooms],
    }
    today = f"lambda {TODAY[0]}, views {TODAY[1]}"
    out: dict[str, Any] = {}
    for name in dict.fromkeys((chosen, today, partial)):
        params = results["candidates"][name]["params"]
        out[name] = {col: metrics(predict(params, f), f.M) for col, f in cols.items()}
    out["paired"] = {}
    for col in cols:
        fit_name = chosen if col.endswith("whole rooms") else partial
        new, old = out[fit_name][col]["hits"], out[today][col]["hits"]
        mean, lo, hi = building_paired(np.asarray(new, float) - old, buildings[col])
        out["paired"][col] = {"fit": fit_name, "mean": mean, "low": lo, "high": hi}
    return out


def building_paired(diff: np.ndarray, buildings: Sequence[str]) -> tuple[float, float, float]:
    """Mean of the per-row differences and its 95 % percentile interval, resampling whole
    buildings (BOOTSTRAP times, seed VIEW_SEED): a building's rooms and views move together."""
    lo, hi = cluster_bootstrap_interval(diff, buildings, BOOTSTRAP, VIEW_SEED)
    return float(diff.mean()), lo, hi


def markdown(results: dict[str, Any], chosen: str, partial: str) -> str:
    cols = [FULL_OOF, VIEWS_OOF, *AGENT_TUNING]
    lines = [
        f"Partial-view fits for {results['model']}: {len(results['vocab'])} weighted labels, "
        f"{results['views']} views of the real tuning rooms. Chosen for whole rooms: "
        f"**{chosen}**; for partial views: **{partial}**.",
        "",
        "| candidate | " + " | ".join(f"{c} top-1" for c in cols) + " | whole-room recall "
        "| eligible | mean |",
        "|---|" + "---|" * (len(cols) + 3),
    ]
    for name, c in results["candidates"].items():
        m = c["columns"]
        rec = ", ".join(f"{k} {v:.2f}" for k, v in m[FULL_OOF]["recall"].items())
        tops = " | ".join(f"{m[col]['top1']:.3f}" for col in cols)
        ok = "yes" if c["eligible"] else "no"
        lines.append(f"| {name} | {tops} | {rec} | {ok} | {c['mean_top1']:.3f} |")
    lines += ["", "The partial-view rule: recall on the real-tuning views out-of-fold (every type"]
    lines += [
        f">= {MIN_RECALL:.2f}: eligible), then the NLL of the true room on the views columns:"
    ]
    lines += ["", "| candidate | views recall | eligible | " + " | ".join(cols[1:]) + " | mean |"]
    lines += ["|---|---|---|---|---|---|---|"]
    for name, c in results["candidates"].items():
        if "views_nll" in c:
            rec = ", ".join(f"{k} {v:.2f}" for k, v in c["columns"][VIEWS_OOF]["recall"].items())
            ok = "yes" if c["views_eligible"] else "no"
            nll = " | ".join(f"{c['columns'][col]['nll']:.3f}" for col in cols[1:])
            lines.append(f"| {name} | {rec} | {ok} | {nll} | {c['views_nll']:.3f} |")
    lines += ["", "Real-tuning views out-of-fold by view size (views, top-1, share answered "]
    lines += ["hallway, share that are hallways):", ""]
    lines += ["| candidate | 1 object | 2 | 3 | 4 or more |", "|---|---|---|---|---|"]
    for name, c in results["candidates"].items():
        cells = [
            f"{m['n']}: {m['top1']:.2f}, {m['answered_hallway']:.2f}, {m['hallway']:.2f}"
            for m in c["by_size"].values()
        ]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += ["", "Real-validation buildings (scored after the choice):", ""]
    lines += ["| fit | set | n | top-1 | P(true) | NLL | ECE | recall per room |"]
    lines += ["|---|---|---|---|---|---|---|---|"]
    val = results["validation"]
    for name, per_col in val.items():
        if name == "paired":
            continue
        for col, m in per_col.items():
            rec = ", ".join(f"{k} {v:.2f}" for k, v in m["recall"].items())
            lines.append(
                f"| {name} | {col} | {m['n']} | {m['top1']:.3f} | {m['p_true']:.3f} "
                f"| {m['nll']:.3f} | {m['ece']:.3f} | {rec} |"
            )
    lines.append("")
    for col, p in val["paired"].items():
        lines.append(
            f"Paired top-1, {p['fit']} - today's, {col}: "
            f"{p['mean']:+.3f} [{p['low']:+.3f}, {p['high']:+.3f}]"
        )
    return "\n".join(lines) + "\n"


def whole_fit_path(model: str) -> Path:
    return SHIP_DIR / f"{model}.json"


def partial_fit_path(model: str) -> Path:
    return SHIP_DIR / f"{model}{PARTIAL_VIEW_SUFFIX}.json"


def ship(results: dict[str, Any], chosen: str, path: Path) -> None:
    c = results["candidates"][chosen]
    fit_info = {
        "script": "bench/fit_partial_views.py",
        "data": "Gibson 3D Scene Graph medium, the 60 tuning buildings (seed 20261222), "
        f"whole rooms and {VIEWS_PER_ROOM} views each (seed {VIEW_SEED})",
        "lambda": c["lambda"],
        "view_share": c["share"],
        "min_rooms": MIN_ROOMS,
        "date": datetime.date.today().isoformat(),
    }
    write_fit(results, chosen, fit_info, path)


def jsonable(results: dict[str, Any]) -> dict[str, Any]:
    """`results` for fits.json, in place: parameters as lists, per-row hits dropped (the paired
    differences are computed already)."""
    for c in results["candidates"].values():
        c["params"] = {k: np.asarray(v).tolist() for k, v in c["params"].items()}
        for m in c["columns"].values():
            m.pop("hits", None)
    for name, per_col in results.get("validation", {}).items():
        for m in per_col.values() if name != "paired" else ():
            m.pop("hits", None)
    return results


def main(argv: Sequence[str] | None = None) -> int:
    args = fit_parser(__doc__, DEFAULT_OUT).parse_args(argv)
    try:
        sets, cos = sets_and_cosines(args.data, args.model, (REAL_TUNING, REAL_VALIDATION))
    except MissingData as exc:
        print(f"error: {exc}; pass --data or set HRO_SHARED_DATA", file=sys.stderr)
        return 1
    results = candidates(sets, cos)
    results["model"] = args.model
    args.out.mkdir(parents=True, exist_ok=True)
    try:
        chosen, partial = choose(results), choose_partial(results)
    except NoEligibleFit as exc:
        (args.out / "fits.json").write_text(json.dumps(jsonable(results), indent=1))
        print(
            f"error: {exc}; nothing chosen or shipped, the candidates' columns are in "
            f"{args.out / 'fits.json'}",
            file=sys.stderr,
        )
        return 2
    results["validation"] = validation(results, sets, cos, chosen, partial)
    (args.out / "fits.md").write_text(markdown(results, chosen, partial))
    picked = {"chosen": chosen, "chosen_partial": partial}
    (args.out / "fits.json").write_text(json.dumps(jsonable(results) | picked, indent=1))
    print(markdown(results, chosen, partial))
    if args.write:
        ships = [(partial, partial_fit_path(args.model))]
        if chosen != f"lambda {TODAY[0]}, views {TODAY[1]}":  # else the shipped file stays
            ships.append((chosen, whole_fit_path(args.model)))
        for name, path in ships:
            ship(results, name, path)
            print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
