"""The comparison of the live vLLM check (scripts/check_vllm.py): the tolerance of each scoring
mode (derived in check_vllm's docstring), one row per frontier answer, and the printed table."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from check_vllm_cases import EXACT_FIELDS, Case

from room_reasoner.config import PREFIX_ONLY_SCORING_MODES, SCORING_MODES
from room_reasoner.domain.calibration import LM_OBJECT_NB
from room_reasoner.domain.labels import MAX_PROMPT_OBJECTS

# fp32 rounding bound on one token's log-probability (nats); derivation in check_vllm's docstring.
TOKEN_LOGPROB_TOL = 1e-3
# The modes the openai backend serves (the prefix-only ones need a local next-token
# distribution; Settings refuses them for backend openai).
OPENAI_SCORING_MODES = tuple(m for m in SCORING_MODES if m not in PREFIX_ONLY_SCORING_MODES)
# Score-error multiplier per mode, as a function of n = most continuation tokens of a label.
MODE_SCORE_FACTOR = {
    "sentence_mean": lambda n: 1.0,
    "room_mean": lambda n: 1.0,
    "room_loglik": lambda n: float(n),
    "calibrated": lambda n: 2.0 * n,
    # object_nb: the target query's unscaled row moves by <= 2 n tol (the entry and the
    # normaliser); a room row divided by its n tokens moves by <= tol an entry, its
    # log-softmax by <= 2 tol, and the rooms' score sums <= MAX_PROMPT_OBJECTS of them times
    # LM_OBJECT_NB.scale (the fitted offsets are exact): 2 * 12 * 1.4711 = 35.3 tol.
    "object_nb": lambda n: max(2.0 * n, 2.0 * MAX_PROMPT_OBJECTS * LM_OBJECT_NB.scale),
}


@dataclass
class Row:
    mode: str
    case: str
    frontier: int
    objects: int
    top_ref: str
    top_oa: str
    p_ref: float
    p_oa: float
    max_diff: float
    tol: float
    detail: list[tuple[str, float, float]]
    problems: list[str]

    @property
    def ok(self) -> bool:
        return not self.problems


def label_tokens(tokenizer: Any, labels: list[str]) -> int:
    """Most continuation tokens (" <label>.") among the labels."""
    return max(len(tokenizer(f" {lab}.", add_special_tokens=False)["input_ids"]) for lab in labels)


def prob_tolerance(mode: str, n_tokens: int) -> float:
    """Largest allowed |p_packaged - p_openai| for a mode (docstring: E/2)."""
    return MODE_SCORE_FACTOR[mode](n_tokens) * TOKEN_LOGPROB_TOL / 2


def compare(mode: str, case: Case, ref: dict, got: dict, tol: float) -> list[Row]:
    common = [
        f"{k}: {ref.get(k)!r} != {got.get(k)!r}" for k in EXACT_FIELDS if ref.get(k) != got.get(k)
    ]
    if got.get("backend") != "openai":
        common.append(f"served by backend {got.get('backend')!r}, not openai")
    labels = ref.get("labels") or ref["rooms"]
    rows = []
    affinity = case.endpoint == "/affinity"
    top = max(ref["affinities"]) if affinity else 1.0
    for k, (dr, dg) in enumerate(zip(ref["distributions"], got["distributions"], strict=True)):
        problems = list(common) if k == 0 else []
        diffs = [abs(a - b) for a, b in zip(dr, dg, strict=True)]
        if len(dr) != len(dg) or any(not math.isfinite(x) for x in dg):
            problems.append(f"distribution {dg} is not comparable with {dr}")
        worst = max(diffs)
        if worst > tol:
            problems.append(f"max |dp| {worst:.2e} > {tol:.2e}")
        if affinity:
            da = abs(ref["affinities"][k] - got["affinities"][k])
            dn = abs(ref["normalized"][k] - got["normalized"][k])
            worst = max(worst, da)
            if da > tol:
                problems.append(f"affinity differs by {da:.2e} > {tol:.2e}")
            if top > 0 and dn > 2 * tol / top:
                problems.append(f"normalized differs by {dn:.2e} > {2 * tol / top:.2e}")
        i_r = max(range(len(dr)), key=dr.__getitem__)
        i_g = max(range(len(dg)), key=dg.__getitem__)
        rows.append(
            Row(
                mode=mode,
                case=case.name,
                frontier=k,
                objects=len(case.body["frontiers"][k]["objects"]),
                top_ref=labels[i_r],
                top_oa=labels[i_g],
                p_ref=dr[i_r],
                p_oa=dg[i_r],
                max_diff=worst,
                tol=tol,
                detail=list(zip(labels, dr, dg, strict=True)),
                problems=problems,
            )
        )
    return rows


def print_table(rows: list[Row], details: bool) -> None:
    head = (
        f"{'scoring':<13} {'case':<36} {'fr':>2} {'obj':>3}  {'top (packaged)':<16} "
        f"{'top (openai)':<16} {'p packaged':>10} {'p openai':>10} {'max|dp|':>9} {'tol':>8}  ok"
    )
    print(head)
    print("-" * len(head))
    for r in rows:
        print(
            f"{r.mode:<13} {r.case:<36} {r.frontier:>2} {r.objects:>3}  {r.top_ref:<16.16} "
            f"{r.top_oa:<16.16} {r.p_ref:>10.6f} {r.p_oa:>10.6f} {r.max_diff:>9.2e} "
            f"{r.tol:>8.1e}  {'ok' if r.ok else 'FAIL'}"
        )
        if details or not r.ok:
            for lab, a, b in r.detail:
                print(f"{'':>58}{lab:<20.20} {a:>10.6f} {b:>10.6f} {abs(a - b):>9.2e}")
            for p in r.problems:
                print(f"{'':>58}! {p}")
