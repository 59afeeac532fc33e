"""The candidate classifiers of the room-classifier study (bench/eval_room_classifiers.py): what
each is made of, the fit of its numbers on the tuning rooms, its metrics on every set, and the
choice of the default among the eligible ones."""

from __future__ import annotations

import statistics
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import room_classifiers as rc
from classifier_features import ROOMS, SetData, member_array

Fit = Literal["none", "scale", "scale+bias"]


@dataclass
class Candidate:
    name: str
    family: str
    members: list[str]  # feature names
    fit: Fit
    cost: list[str]  # timing components a cold request needs
    note: str = ""
    reference: bool = False  # not eligible by design (e.g. fitted per object on tuning labels)
    # fitted numbers outside fit_scales/fit_scales_and_bias (references); -1 = one per object
    extra_params: int = 0
    weights: list[float] = field(default_factory=list)
    bias: list[float] = field(default_factory=list)
    metrics: dict[str, rc.Metrics] = field(default_factory=dict)
    time_ms: float | None = None
    n_params: int = 0  # fitted numbers, set by run_candidate


# Timing components a cold request needs, by the scores it reads (Candidate.cost).
LL_COST, CAL_COST, PREFIX_COST = ["engine:room_loglik"], ["engine:calibrated"], ["lm:prefix"]
NB_COST, EMB_COST = ["lm:objects(warm)"], ["emb"]
NB_NOTE = (
    "sum over objects of log softmax_room(ll('A {o} is usually found in the {room}.') "
    "- ll(content-free 'A thing is ...'))"
)


def candidates(best_single: str, best_emb: str, best_obj: str) -> list[Candidate]:
    """Every candidate. `best_single`, `best_emb`, `best_obj`: the embedding features (a single
    text pair, any sentence feature, a per-object feature) with the best tuning top-1 in the
    text sweep; the ensembles use `best_emb`."""
    every = [
        *lm_candidates(),
        *embedding_candidates(best_single, best_emb, best_obj),
        *ensemble_candidates(best_emb),
        *reference_candidates(),
    ]
    # The best embedding feature may be the best single pair too: keep one row per classifier.
    seen: set[tuple[tuple[str, ...], str]] = set()
    unique = []
    for c in every:
        if (tuple(c.members), c.fit) not in seen:
            seen.add((tuple(c.members), c.fit))
            unique.append(c)
    return unique


def lm_candidates() -> list[Candidate]:
    """The LM's scores as served, prefix-only, with a prior correction, and per object."""
    ll, cal, pre, nb, nb_note = LL_COST, CAL_COST, PREFIX_COST, NB_COST, NB_NOTE
    C = Candidate
    return [
        C(
            "sentence_mean (paper's rule)",
            "LM as served",
            ["lm.sentence_mean"],
            "none",
            ["engine:sentence_mean"],
        ),
        C("room_loglik", "LM as served", ["lm.room_loglik"], "none", ll),
        C("room_mean", "LM as served", ["lm.room_mean"], "none", ["engine:room_mean"]),
        C("calibrated (today's default)", "LM as served", ["lm.calibrated"], "none", cal),
        C("prefix-only", "LM prefix", ["lm.prefix"], "none", pre),
        C("prefix-only, content-free calibrated", "LM prefix", ["lm.prefix_cal"], "none", pre),
        C("prefix-only + T + room bias", "LM prefix", ["lm.prefix"], "scale+bias", pre),
        C("room_loglik + T", "prior correction", ["lm.room_loglik"], "scale", ll),
        C("calibrated + T", "prior correction", ["lm.calibrated"], "scale", cal),
        C("room_loglik + T + room bias", "prior correction", ["lm.room_loglik"], "scale+bias", ll),
        C("LM per-object NB (calibrated) + T", "per-object", ["lm.nb"], "scale", nb, nb_note),
        C("LM per-object NB (uncalibrated) + T", "per-object", ["lm.nb_raw"], "scale", nb),
        C(
            "LM per-object NB (calibrated) + T + room bias",
            "per-object",
            ["lm.nb"],
            "scale+bias",
            nb,
        ),
    ]


def embedding_candidates(best_single: str, best_emb: str, best_obj: str) -> list[Candidate]:
    """The embedding model's candidates (per object and sentence features)."""
    E, emb = best_emb, EMB_COST
    C = Candidate
    return [
        C(
            f"embedding per-object ({best_obj}) + T",
            "per-object",
            [best_obj],
            "scale",
            ["emb:objects(warm)"],
        ),
        C(
            "embedding 'A room containing {objects}.' vs 'a {room}' + T (issue's setting)",
            "embedding",
            ["emb.containing.a"],
            "scale",
            emb,
        ),
        C(
            f"embedding best text pair ({best_single}) + T",
            "embedding",
            [best_single],
            "scale",
            emb,
        ),
        C(f"embedding best on tuning ({best_emb}) + T", "embedding", [E], "scale", emb),
        C(
            f"embedding best on tuning ({best_emb}) + T + room bias",
            "embedding",
            [E],
            "scale+bias",
            emb,
        ),
    ]


def ensemble_candidates(best_emb: str) -> list[Candidate]:
    """LM and embedding members together; `best_emb` is the embedding member."""
    ll, cal, pre, nb, emb = LL_COST, CAL_COST, PREFIX_COST, NB_COST, EMB_COST
    E = best_emb  # the embedding member of the ensembles
    C = Candidate
    return [
        C("room_loglik + embedding", "ensemble", ["lm.room_loglik", E], "scale", ll + emb),
        C("calibrated + embedding", "ensemble", ["lm.calibrated", E], "scale", cal + emb),
        C("prefix-only + embedding", "ensemble", ["lm.prefix", E], "scale", pre + emb),
        C("prefix-only cal. + embedding", "ensemble", ["lm.prefix_cal", E], "scale", pre + emb),
        C("LM per-object NB + embedding", "ensemble", ["lm.nb", E], "scale", nb + emb),
        C(
            "room_loglik + LM per-object NB",
            "ensemble",
            ["lm.room_loglik", "lm.nb"],
            "scale",
            ll + nb,
        ),
        C(
            "room_loglik + LM per-object NB + embedding",
            "ensemble",
            ["lm.room_loglik", "lm.nb", E],
            "scale",
            ll + nb + emb,
        ),
        C(
            "room_loglik + embedding + room bias",
            "ensemble",
            ["lm.room_loglik", E],
            "scale+bias",
            ll + emb,
        ),
        C(
            "prefix-only + embedding + room bias",
            "ensemble",
            ["lm.prefix", E],
            "scale+bias",
            pre + emb,
        ),
        C(
            "LM per-object NB + embedding + room bias",
            "ensemble",
            ["lm.nb", E],
            "scale+bias",
            nb + emb,
        ),
    ]


def reference_candidates() -> list[Candidate]:
    """Not eligible by design: room frequencies, and object counts fitted on the tuning rooms."""
    C = Candidate
    return [
        C(
            "room frequencies only (no objects)",
            "reference",
            ["ref.prior"],
            "none",
            [],
            "tuning rooms' room frequencies, add-one",
            True,
            extra_params=6,
        ),
        C(
            "counted naive Bayes (fitted per object on tuning rooms)",
            "reference",
            ["ref.counted_nb"],
            "none",
            [],
            "object-room counts of the tuning rooms; in-sample on tuning columns",
            True,
            extra_params=-1,
        ),
    ]


def run_candidate(cand: Candidate, feats: dict[str, np.ndarray], data: list[SetData]) -> None:
    members = [member_array(feats, m) for m in cand.members]
    tuning = [d for d in data if d.room_set.split == "tuning"]
    rows = np.concatenate([d.index for d in tuning])
    truth = np.concatenate([d.truth for d in tuning])
    bias = np.zeros(len(ROOMS))
    if cand.fit == "none":
        weights = [1.0]
        cand.n_params = cand.extra_params
    elif cand.fit == "scale":
        weights = rc.fit_scales([m[rows] for m in members], truth)
        cand.n_params = len(members)
    else:
        weights, bias = rc.fit_scales_and_bias([m[rows] for m in members], truth)
        # softmax ignores a common shift: present rooms - 1 free biases (absent ones tied)
        cand.n_params = len(members) + int(truth.any(axis=0).sum()) - 1
        cand.bias = [float(b) for b in bias]
    cand.weights = [float(w) for w in weights]
    for d in data:
        if cand.fit == "none":
            logits = members[0][d.index]
        else:
            logits = rc.biased(rc.ensemble_logits([m[d.index] for m in members], weights), bias)
        cand.metrics[d.room_set.name] = rc.evaluate(logits, d.truth)


def tuning_top1(cand: Candidate, data: list[SetData]) -> float:
    return statistics.fmean(
        cand.metrics[d.room_set.name].top1 for d in data if d.room_set.split == "tuning"
    )


def text_sweep(feats: dict[str, np.ndarray], data: list[SetData]) -> list[dict[str, Any]]:
    """Mean tuning top-1 of every embedding feature, raw and content-free calibrated (":cal");
    a temperature does not change top-1, so none is fitted here. Best first."""
    out = []
    for name in sorted(k for k in feats if k.startswith("emb.") and not k.endswith(".cf")):
        variants = [name, name + ":cal"] if name + ".cf" in feats else [name]
        for variant in variants:
            values = member_array(feats, variant)
            per = {
                d.room_set.name: rc.evaluate(values[d.index], d.truth).top1
                for d in data
                if d.room_set.split == "tuning"
            }
            out.append(
                {"feature": variant, "tuning_top1": per, "mean": statistics.fmean(per.values())}
            )
    return sorted(out, key=lambda x: -x["mean"])


def best_embedding_features(sweep: list[dict[str, Any]]) -> tuple[str, str, str]:
    """(best single text pair, best sentence feature, best per-object feature) by tuning top-1."""
    names = [s["feature"] for s in sweep]  # best first
    sentence = [n for n in names if not n.startswith("emb.obj.")]
    single = [n for n in sentence if ".ens" not in n]
    per_object = [n for n in names if n.startswith("emb.obj.")]
    return single[0], sentence[0], per_object[0]


def choose_default(
    cands: list[Candidate],
    data: list[SetData],
    times: dict[str, float] | None,
    max_params: int,
    max_time_ratio: float,
) -> Candidate:
    """The eligible candidate with the best mean tuning top-1: not a reference, at most
    `max_params` fitted numbers, and (when timed) at most `max_time_ratio` x the time of
    today's default."""
    base_time = times["engine:calibrated"] if times else None

    def eligible(c: Candidate) -> bool:
        if c.reference or c.n_params > max_params:
            return False
        return base_time is None or c.time_ms is None or c.time_ms <= max_time_ratio * base_time

    return max((c for c in cands if eligible(c)), key=lambda c: tuning_top1(c, data))
