"""The room-classifier study's report (bench/eval_room_classifiers.py): results.md (the
candidates' metrics on every set, the chosen default's recipe, the timings and the embedding
text sweep) and results.json."""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import asdict
from typing import Any

from classifier_candidates import Candidate, tuning_top1
from classifier_features import EMB_CONTENT_FREE, EMB_ROOM_TEXTS, EMB_SUBJECT_TEXTS, ROOMS, SetData

# 95 % Wilson interval for the top-1 accuracy of the chosen classifier on held-out sets.
WILSON_Z = 1.96


def wilson(k: int, n: int, z: float = WILSON_Z) -> tuple[float, float]:
    if n == 0:
        return (math.nan, math.nan)
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (centre - half, centre + half)


LM_FEATURE_TEXT = {
    "lm.sentence_mean": "mean token log-prob of 'A room containing {objects} is likely a {room}.'",
    "lm.room_loglik": "sum log-prob of ' {room}.' after 'A room containing {objects} is likely a'",
    "lm.room_mean": "lm.room_loglik / its token count",
    "lm.calibrated": "lm.room_loglik minus the same with {objects} = 'things'",
    "lm.prefix": "log P(first token of ' {room}' | 'A room containing {objects} is likely a')",
    "lm.prefix_cal": "lm.prefix minus the same with {objects} = 'things'",
    "lm.nb": "sum over distinct objects o of log softmax_room[ll(' {room}.' | 'A {o} is usually "
    "found in the') - ll(' {room}.' | 'A thing is usually found in the')]",
    "lm.nb_raw": "sum over distinct objects o of log softmax_room ll(' {room}.' | 'A {o} is "
    "usually found in the')",
}


def feature_text(name: str) -> str:
    """What a feature name stands for (texts exactly as scored)."""
    if name.endswith(":cal"):
        free = f"{{objects}} = {EMB_CONTENT_FREE!r}"
        return f"{feature_text(name[: -len(':cal')])}, minus the same with {free}"
    if name in LM_FEATURE_TEXT:
        return LM_FEATURE_TEXT[name]
    parts = name.split(".")
    if parts[0] != "emb":
        return name
    rooms = " / ".join(repr(t) for t in EMB_ROOM_TEXTS.values())
    if parts[1] == "obj":
        return (
            f"mean over objects o of the mean over room texts R in {rooms} of "
            f"cos(embed({EMB_SUBJECT_TEXTS[parts[2]]!r} with o), embed(R))"
        )
    if parts[1] == "all":
        subj = "S in " + " / ".join(map(repr, EMB_SUBJECT_TEXTS.values()))
    else:
        subj = f"S = {EMB_SUBJECT_TEXTS[parts[1]]!r}"
    room = f"R in {rooms}" if parts[2] == "ens" else f"R = {EMB_ROOM_TEXTS[parts[2]]!r}"
    return f"mean of cos(embed(S), embed(R)) over {subj}, {room} ({{objects}} comma-separated)"


def describe_params(c: Candidate) -> str:
    if c.fit == "none":
        return "none"
    parts = [f"{m}: a={w:.3g}" for m, w in zip(c.members, c.weights, strict=True)]
    if c.fit == "scale+bias":
        parts.append(
            "bias " + ", ".join(f"{r}={b:+.2f}" for r, b in zip(ROOMS, c.bias, strict=True))
        )
    return "; ".join(parts)


def markdown(
    cands: list[Candidate],
    data: list[SetData],
    chosen: Candidate,
    times: dict[str, float] | None,
    sweep: list[dict[str, Any]],
    meta: dict[str, Any],
) -> str:
    names = [d.room_set.name for d in data]
    tag = {d.room_set.name: "T" if d.room_set.split == "tuning" else "H" for d in data}
    n = {d.room_set.name: len(d.index) for d in data}
    lines = [
        "# Room classifiers: P(room | objects), tuning (T) vs held-out (H) sets",
        "",
        f"Produced by `bench/eval_room_classifiers.py` ({meta['date']}; LM {meta['lm']}, "
        f"embedding {meta['embedding']}). Cells: top-1 / mean P(true). (T) = tuning set: every "
        "fitted number was fitted on these (pooled, by NLL) and the default chosen by their mean "
        "top-1; (H) = held-out, never used for a choice. GPT-2 is not available on this machine, "
        "so the paper's rule (sentence_mean) is shown on SmolLM2-135M.",
        "",
        "| candidate | fitted | tuning top-1 | "
        + " | ".join(f"{s} ({tag[s]}, n={n[s]})" for s in names)
        + " | ms / 4-frontier request |",
        "|---|---|---|" + "---|" * len(names) + "---|",
    ]
    for c in cands:
        mark = " **(chosen)**" if c is chosen else (" (reference)" if c.reference else "")
        cells = [f"{c.metrics[s].top1:.3f} / {c.metrics[s].p_true:.3f}" for s in names]
        t = f"{c.time_ms:.0f}" if c.time_ms is not None else "-"
        lines.append(
            f"| {c.name}{mark} | {c.n_params if c.n_params >= 0 else 'many'} | "
            f"{tuning_top1(c, data):.3f} | " + " | ".join(cells) + f" | {t} |"
        )
    lines += [
        "",
        "Fitted = numbers fitted on the tuning rooms (a scale per member = 1/temperature, "
        "3 free room biases where listed). ms = median time of a cold 4-frontier request from "
        "the components in the timing table below; per-object candidates show 0 because their "
        "per-object rows are precomputed (the agent's category table has 53 names); an object "
        "never seen before costs `lm:objects(cold)` once. Timings come from one run on a shared "
        "2-core machine and are noisy (see the timing table).",
        "",
        "NLL of the true room (mean -ln P(true)):",
        "",
    ]
    lines += ["| candidate | " + " | ".join(f"{s} ({tag[s]})" for s in names) + " |"]
    lines += ["|---|" + "---|" * len(names)]
    for c in cands:
        lines.append(f"| {c.name} | " + " | ".join(f"{c.metrics[s].nll:.3f}" for s in names) + " |")
    lines += chosen_lines(chosen, data)
    if times:
        lines += timing_lines(times)
    lines += ["", "## Embedding text pairs (tuning top-1 only)", ""]
    lines += ["| feature | mean tuning top-1 |", "|---|---|"]
    lines += [f"| {s['feature']} | {s['mean']:.3f} |" for s in sweep]
    lines.append("")
    return "\n".join(lines)


def chosen_lines(chosen: Candidate, data: list[SetData]) -> list[str]:
    """The chosen default: its recipe, its members and its held-out metrics."""
    lines = ["", "## Chosen default", "", f"**{chosen.name}**: {describe_params(chosen)}", ""]
    lines += [
        "Recipe: P(room | objects) = softmax over the 7 rooms of sum_k a_k * member_k(room) "
        "+ bias(room) (no bias unless listed; the objects are the service's canonical list: "
        "normalised, distinct, at most 12, alphabetical), with",
        "",
    ]
    lines += [
        f"- `{m}` (a={w:.4g}): {feature_text(m)}"
        for m, w in zip(chosen.members, chosen.weights, strict=True)
    ]
    lines.append("")
    for d in data:
        if d.room_set.split != "held-out":
            continue
        m = chosen.metrics[d.room_set.name]
        lo, hi = wilson(round(m.top1 * m.n), m.n)
        lines.append(
            f"- {d.room_set.name}: top-1 {m.top1:.3f} (95 % Wilson {lo:.3f}-{hi:.3f}, n={m.n}), "
            f"P(true) {m.p_true:.3f}, NLL {m.nll:.3f}"
        )
    return lines


def timing_lines(times: dict[str, float]) -> list[str]:
    """The timing table: each component's median ms and its ratio to today's default."""
    lines = [
        "",
        f"## Time per 4-frontier request (median ms, torch threads "
        f"{times['threads']:.0f}, cold distribution cache)",
        "",
    ]
    base = times["engine:calibrated"]
    lines += ["| component | ms | ratio to today's default |", "|---|---|---|"]
    for k, v in times.items():
        if k != "threads":
            lines.append(f"| {k} | {v:.1f} | {v / base:.2f} |")
    return lines


def results_json(
    meta: dict[str, Any],
    data: list[SetData],
    cands: list[Candidate],
    chosen: Candidate,
    times: dict[str, float] | None,
    sweep: list[dict[str, Any]],
) -> dict[str, Any]:
    """results.json: the run's settings, the sets, every candidate and the choice."""
    return {
        "meta": meta,
        "sets": [
            {
                "name": d.room_set.name,
                "split": d.room_set.split,
                "n": len(d.index),
                "about": d.room_set.about,
                "rooms": dict(
                    Counter(r for t in d.truth for r, x in zip(ROOMS, t, strict=True) if x)
                ),
            }
            for d in data
        ],
        "candidates": [
            {
                "name": c.name,
                "family": c.family,
                "members": c.members,
                "fit": c.fit,
                "n_params": c.n_params,
                "weights": c.weights,
                "bias": c.bias,
                "note": c.note,
                "reference": c.reference,
                "time_ms": c.time_ms,
                "tuning_top1": tuning_top1(c, data),
                "metrics": {k: asdict(v) for k, v in c.metrics.items()},
            }
            for c in cands
        ],
        "chosen": chosen.name,
        "timing_ms": times,
        "embedding_text_sweep": sweep,
    }
