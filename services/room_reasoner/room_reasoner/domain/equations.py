"""The paper's equations on the service side, one named function each.

Notation (paper, section "LLM-Driven Room Type Inference" and after): O the objects observed
near a frontier, R the candidate room types, r in R, g the target object, Prompt(O, r) the
room prompt (eq. 2, `domain.prompts.room_prompt`), w_1..w_T its tokens, and c(r) the tokens of
its continuation " {r}." (the room name and the full stop).

- eq. 3, per scoring mode: `sentence_mean_score` (the paper's), `room_loglik_score`,
  `room_mean_score`, `calibrated_score`; `lm_score` picks the mode's formula. The default
  mode replaces eq. 3 by per-object scores combined by naive Bayes: `object_nb_score` over
  `per_token_row`s (LM backends) and `embedding_object_score` (the embedding backend), each
  plus fitted per-room offsets (`with_room_offsets`, `domain.calibration`).
- the room-name prior of the per-object rows and its candidate corrections (the real-room
  study): `debiased_row`, `per_token_row`, `phrasing_ensemble_row`, `template_ensemble_row`,
  `with_room_offsets`; the log-linear mix of classifiers `product_of_experts`.
- eq. 4: `label_posterior` (softmax of the scores); `no_evidence_posterior` when O is empty.
- eq. 6: M(target), `target_rooms_from_kb` or, without a knowledge-base entry,
  `target_rooms_from_lm`.
- eq. 7: `room_affinity`; the object baseline's `object_affinity`.
- the affinity term of eq. 8: `normalized_affinities`.
- room adjacency (not in the paper; /room-adjacency): `adjacency_scores`,
  `symmetric_adjacency`, `seen_room_scores`, `adjacency_posterior`, and
  `restricted_distribution` for evaluations over fewer types.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence

import numpy as np

from room_reasoner.config import ScoringMode
from room_reasoner.domain.prompts import PromptScore

# LM fallback of M(target): keep every room whose probability is at least this fraction of
# the best room's (i.e. within ln 5 = 1.61 nats of the best score). Chosen by
# bench/eval_target_rooms.py (docs/results/2026-12-17-lm-target-rooms): the best micro F1
# of the LM's rooms vs the knowledge base's, default mode, on half of the knowledge-base
# targets (0.52 there; the sweep is flat, F1 0.47-0.48 over all targets for 0.2-0.5).
KB_FALLBACK_RATIO = 0.2


# -- eq. 3: score(r | O), one formula per scoring mode ----------------------------------------
def sentence_mean_score(score: PromptScore) -> float:
    """The paper's eq. 3: score(r | O) = -L_LM(Prompt(O, r))
    = (1 / (T - 1)) * sum_{t=2..T} log P(w_t | w_<t), the mean over every predicted token."""
    if math.isnan(score.total_logprob):
        raise ValueError("sentence_mean needs whole-sentence scores (scored with totals=False)")
    return score.total_logprob / max(score.total_tokens, 1)


def room_loglik_score(score: PromptScore) -> float:
    """score(r | O) = log P(c(r) | prefix) = sum_{t in c(r)} log P(w_t | w_<t): the room's
    own tokens given the objects (the shared prefix no longer dilutes the evidence)."""
    return score.cont_logprob


def room_mean_score(score: PromptScore) -> float:
    """score(r | O) = (1 / |c(r)|) * log P(c(r) | prefix): room_loglik per room token, so
    room names of many tokens are not penalised for their length."""
    return score.cont_logprob / max(score.cont_tokens, 1)


def calibrated_score(score: PromptScore, content_free: PromptScore) -> float:
    """score(r | O) = log P(c(r) | prefix(O)) - log P(c(r) | prefix("things")): room_loglik
    minus the same room's score under a content-free object list (contextual calibration),
    which divides the LM's prior over room names out of P(r | O)."""
    return score.cont_logprob - content_free.cont_logprob


def lm_score(score: PromptScore, mode: ScoringMode) -> float:
    """The mode's score before calibration: eq. 3 for sentence_mean, log P(c(r) | prefix)
    for room_loglik and calibrated (whose content-free term `calibrated_score` subtracts),
    the per-token mean for room_mean."""
    if mode == "sentence_mean":
        return sentence_mean_score(score)
    if mode == "room_mean":
        return room_mean_score(score)
    return room_loglik_score(score)


def needs_totals(mode: ScoringMode) -> bool:
    """Only the paper's sentence mean scores the prefix tokens; the others the room's only."""
    return mode == "sentence_mean"


def needs_content_free(mode: ScoringMode) -> bool:
    """Only the calibrated mode needs the content-free score of each label."""
    return mode == "calibrated"


# -- the default mode, object_nb: per-object scores combined by naive Bayes -----------------
# Inverse temperature a of `object_nb_score`, fitted (one number, by the NLL of the true room)
# on the room-classifier study's tuning rooms only (procthor-large train + procthor-dev train,
# SmolLM2-135M; docs/results/2026-12-16-room-classifier-study/results.json, candidate "LM
# per-object NB (uncalibrated) + T", weights[0] = 0.06859791). It sets how peaked P(r | O) is,
# not its top-1.
OBJECT_NB_SCALE = 0.0686
# Inverse temperature a' of `object_nb_prefix_score` (scoring mode object_nb_prefix), fitted
# the same way (one number, NLL of the true room) on the same tuning rooms (procthor-large
# train + procthor-dev train, both views pooled) by bench/eval_prefix_only.py
# (docs/results/2026-12-22-prefix-only-scoring/results.json, "fitted_scales"."prefix").
OBJECT_NB_PREFIX_SCALE = 0.08863


def log_softmax(values: Sequence[float]) -> list[float]:
    """log(softmax(values)) in float64: values minus their log-sum-exp."""
    arr = np.asarray(values, dtype=np.float64)
    if not np.all(np.isfinite(arr)):
        raise ValueError("non-finite score")
    top = arr.max()
    out = arr - top - np.log(np.exp(arr - top).sum())
    return [float(x) for x in out]


def object_nb_score(
    per_object: Sequence[Sequence[float]], scale: float = OBJECT_NB_SCALE
) -> list[float]:
    """The default mode's score(r | O) = a * sum_{o in O} log P_LM(r | o), with
    log P_LM(r | o) = log softmax_r log P(" {r}." | "A {o} is usually found in the") (the
    M(target) prompt of one object, `domain.prompts.target_room_prompt`) and a =
    OBJECT_NB_SCALE. `per_object` holds one row of continuation log-likelihoods per distinct
    object of O, one entry per label. Eq. 4 (softmax) of it is naive Bayes with a flat room
    prior, tempered by a: P(r | O) proportional to prod_o P_LM(r | o)^a."""
    if not per_object:
        raise ValueError("object_nb_score needs at least one object")
    rows = np.asarray([log_softmax(row) for row in per_object], dtype=np.float64)
    return [float(scale * x) for x in rows.sum(axis=0)]


def object_nb_prefix_score(
    per_object: Sequence[Sequence[float]], scale: float = OBJECT_NB_PREFIX_SCALE
) -> list[float]:
    """The prefix-only variant (mode object_nb_prefix): `object_nb_score` with each object's
    row log P(first token of " {r}" | "A {o} is usually found in the") (one pass over the
    prefix gives all rooms; the rest of a multi-token name and the full stop are not read)
    and its own fitted a' = OBJECT_NB_PREFIX_SCALE."""
    return object_nb_score(per_object, scale)


def embedding_object_score(cosines: Sequence[Sequence[float]], scale: float) -> list[float]:
    """The embedding backend's score(r | O) = b * sum_{o in O} cos(o, r), with cos(o, r) the
    cosine between the embeddings of "a {o}" and of the label's texts, averaged over the texts
    (`runtime.embedding_classifier.LABEL_TEXTS`), and b the model's fitted inverse temperature
    (`domain.calibration.EMBEDDING`). `cosines` holds one row per distinct object of O. A sum,
    not a mean: each object is one more piece of evidence, as in naive Bayes (a softmax per
    object of b * cos differs from it only by a normaliser that does not depend on r)."""
    if not cosines:
        raise ValueError("embedding_object_score needs at least one object")
    arr = np.asarray(cosines, dtype=np.float64)
    return [float(scale * x) for x in arr.sum(axis=0)]


# -- the room-name prior of the per-object rows, and its corrections --------------------------
# A per-object row log P(" {r}." | "A {o} is usually found in the") mixes what o says about r
# with how likely the LM finds the room name r after that prefix whatever o is (a prior that
# favours short, frequent names: on real rooms the uncorrected rows never pick living room,
# dining room, office or hallway). Each correction below is one candidate of the real-room
# study (bench/eval_real_rooms.py); the service applies `per_token_row` and
# `with_room_offsets` (LM backends) and `with_room_offsets` plus `with_label_weights`
# (embedding backend).
def debiased_row(row: Sequence[float], content_free: Sequence[float]) -> list[float]:
    """Content-free subtraction: log softmax_r (s(o, r) - s(thing, r)), with s(thing, r) the
    same prompt's number for the content-free object "thing"
    (`prompts.CONTENT_FREE_TARGET`): divides the LM's prior over room names out of the row."""
    arr = np.asarray(row, dtype=np.float64) - np.asarray(content_free, dtype=np.float64)
    return log_softmax(arr.tolist())


def per_token_row(row: Sequence[float], tokens: Sequence[int]) -> list[float]:
    """Per-token normalisation: log softmax_r (s(o, r) / |c(r)|), |c(r)| the number of tokens
    of the continuation " {r}." (so two-token names are not charged for their length)."""
    arr = np.asarray(row, dtype=np.float64) / np.maximum(np.asarray(tokens, dtype=np.float64), 1)
    return log_softmax(arr.tolist())


def phrasing_ensemble_row(
    phrase_rows: Sequence[Sequence[float]], free_rows: Sequence[Sequence[float]]
) -> list[float]:
    """Room-phrasing ensemble: for each room r with phrasings p_1..p_k (one entry each of
    `phrase_rows[r]`), log mean_k exp(s(o, p_k) - s(thing, p_k)): the debiased probability of
    any phrasing of r, then log softmax over the rooms."""
    values = []
    for row, free in zip(phrase_rows, free_rows, strict=True):
        diff = np.asarray(row, dtype=np.float64) - np.asarray(free, dtype=np.float64)
        top = diff.max()
        values.append(float(top + np.log(np.exp(diff - top).mean())))
    return log_softmax(values)


def template_ensemble_row(template_rows: Sequence[Sequence[float]]) -> list[float]:
    """Prompt-template ensemble: the mean over templates of one object's (already corrected)
    log-softmax rows, renormalised."""
    return log_softmax(np.asarray(template_rows, dtype=np.float64).mean(axis=0).tolist())


def with_room_offsets(scores: Sequence[float], offsets: Sequence[float]) -> list[float]:
    """Fitted per-room offsets: score(r | O) + b_r (a learned room prior, one number per
    label; fitted by the NLL of the true room on the real tuning rooms)."""
    return [float(s + b) for s, b in zip(scores, offsets, strict=True)]


def with_label_weights(
    scores: Sequence[float], weight_rows: Sequence[Sequence[float]]
) -> list[float]:
    """Fitted label evidence: score(r | O) + sum over o in O of w(o, r), one row of weights
    per object (a row of zeros for a label without fitted weights; fitted with the scale and
    the offsets on the real tuning rooms, domain.calibration)."""
    total = np.zeros(len(scores), dtype=np.float64)
    for row in weight_rows:
        if len(row) != len(scores):
            raise ValueError(f"weight row of {len(row)} for {len(scores)} labels")
        total += np.asarray(row, dtype=np.float64)
    return [float(s + w) for s, w in zip(scores, total, strict=True)]


def product_of_experts(
    expert_scores: Sequence[Sequence[float]], weights: Sequence[float]
) -> list[float]:
    """Log-linear mix of classifiers: score(r | O) = sum_k w_k * score_k(r | O), so eq. 4
    gives P(r | O) proportional to prod_k P_k(r | O)^(w_k) (each expert's scores in log space,
    any offset per expert; the weights fitted on the real tuning rooms)."""
    arr = np.asarray(expert_scores, dtype=np.float64)
    w = np.asarray(weights, dtype=np.float64)
    if arr.shape[0] != w.shape[0]:
        raise ValueError(f"{arr.shape[0]} experts but {w.shape[0]} weights")
    return [float(x) for x in (w[:, None] * arr).sum(axis=0)]


# -- eq. 4: P(r | O) -----------------------------------------------------------------------
def softmax(values: Sequence[float]) -> list[float]:
    """Numerically stable softmax in float64; the result sums to 1."""
    arr = np.asarray(values, dtype=np.float64)
    if not np.all(np.isfinite(arr)):
        raise ValueError("non-finite score")
    arr = np.exp(arr - arr.max())
    out = arr / arr.sum()
    return [float(x) for x in out]


def label_posterior(scores: Sequence[float]) -> list[float]:
    """Eq. 4: P(r_i | O) = exp(score(r_i | O)) / sum_{j=1..|R|} exp(score(r_j | O)), for the
    scores of any classifier (LM modes above, or another `RoomClassifier`)."""
    return softmax(scores)


def no_evidence_posterior(n_labels: int) -> list[float]:
    """P(r | O) = 1 / |R| when O is empty: no objects, no evidence for any room (the paper
    does not define this case)."""
    return [1.0 / n_labels] * n_labels


# -- eq. 6: M(target) ---------------------------------------------------------------------
def target_rooms_from_kb(kb_rooms: Collection[str], rooms: Sequence[str]) -> tuple[str, ...]:
    """Eq. 6 from the knowledge base: M(g) = the candidate rooms the knowledge base lists for
    g, in candidate order (empty when none of them is a candidate)."""
    return tuple(r for r in rooms if r in kb_rooms)


def target_rooms_from_lm(
    posterior: Sequence[float], rooms: Sequence[str], ratio: float = KB_FALLBACK_RATIO
) -> tuple[str, ...]:
    """Eq. 6 without a knowledge-base entry: M(g) = {r : P(r | g) >= ratio * max_r' P(r' | g)}
    with P(r | g) from the "target" prompt ("A {g} is usually found in the {r}.")."""
    best = max(posterior)
    return tuple(r for r, p in zip(rooms, posterior, strict=True) if p >= ratio * best)


# -- eq. 7 and the normalisation of eq. 8 --------------------------------------------------
def room_affinity(
    posterior: Sequence[float], rooms: Sequence[str], target_rooms: Sequence[str]
) -> float:
    """Eq. 7: S_Affinity(g, O) = max_{r in M(g)} P(r | O)."""
    return max(posterior[rooms.index(r)] for r in target_rooms)


def object_affinity(posterior: Sequence[float], goals: Sequence[str], goal: str) -> float:
    """The object baseline (L3MVN-style, no rooms): S(g, O) = P(g | O) over the goals."""
    return posterior[goals.index(goal)]


def normalized_affinities(affinities: Sequence[float]) -> list[float]:
    """The affinity term of eq. 8: S_Affinity(f) / max_f' S_Affinity(f') over the frontiers
    of one request (all 0 when every affinity is 0)."""
    top = max(affinities)
    return [a / top if top > 0 else 0.0 for a in affinities]


# -- room adjacency (/room-adjacency): P(b | a), the room through a door of room a -----------
# Inverse temperature k of `adjacency_scores`, fitted (with the prompt phrasing and the
# symmetric form, one grid) by the NLL of the true neighbour type on the tuning houses' door
# graphs only (procthor-dev train + procthor-large train; bench/eval_room_adjacency.py,
# docs/results/2026-12-22-room-adjacency/results.json, "chosen").
ADJACENCY_SCALE = 0.55
# Weight of a room type the house has already shown (`seen_room_scores`): a chosen prior, not
# fitted. A house seldom has a second kitchen or living room; bedrooms, bathrooms and hallways
# repeat often, which is why the weight halves a seen type's odds rather than removing it.
SEEN_ROOM_WEIGHT = 0.5


def adjacency_scores(
    row: Sequence[float], content_free: Sequence[float], scale: float = ADJACENCY_SCALE
) -> list[float]:
    """score(b | a) = k * log softmax_b (s(a, b) - s(room, b)), with s(a, b) = log P(" {b}." |
    "In a floor plan, the {a} is connected to the") (`prompts.adjacency_prompt`), s(room, b)
    the same for the content-free from-room "room" (`prompts.CONTENT_FREE_ROOM`: the LM's
    prior over the names b after these words, divided out as in `debiased_row`) and k =
    ADJACENCY_SCALE. b = a is a candidate like any other (a hallway opens onto a hallway)."""
    return [float(scale * x) for x in debiased_row(row, content_free)]


def symmetric_adjacency(scores: Sequence[Sequence[float]]) -> list[list[float]]:
    """score_sym(a, b) = (score(a, b) + score(b, a)) / 2 over a square matrix (row a, column
    b, one room list for both): a door joins two rooms whichever side one stands on, so the
    evidence of both directions is pooled (the row of a is then softmaxed over b)."""
    arr = np.asarray(scores, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1]:
        raise ValueError(f"symmetric_adjacency needs a square matrix, got shape {arr.shape}")
    return [[float(x) for x in row] for row in 0.5 * (arr + arr.T)]


def seen_room_scores(
    scores: Sequence[float], seen: Sequence[bool], weight: float = SEEN_ROOM_WEIGHT
) -> list[float]:
    """score(b | a, S) = score(b | a) + log(w) for each b in S, the room types the house has
    already shown (w = SEEN_ROOM_WEIGHT): P(b | a, S) proportional to P(b | a) * w^[b in S],
    applied after the LM row. `seen[i]` says whether label i is in S."""
    if not 0.0 < weight <= 1.0:
        raise ValueError(f"seen-room weight must be in (0, 1], got {weight}")
    penalty = math.log(weight)
    return [float(s + penalty) if hit else float(s) for s, hit in zip(scores, seen, strict=True)]


def adjacency_posterior(scores: Sequence[float]) -> list[float]:
    """P(b | a, S) = exp(score(b | a, S)) / sum_b' exp(score(b' | a, S)) (eq. 4's softmax
    over the adjacency scores)."""
    return softmax(scores)


def restricted_distribution(dist: Sequence[float], keep: Sequence[bool]) -> list[float]:
    """P restricted to the labels kept and renormalised: P(b) / sum_{b' kept} P(b') for kept b,
    0 for the others (an evaluation over fewer room types than the service's list)."""
    arr = np.asarray(dist, dtype=np.float64) * np.asarray(keep, dtype=np.float64)
    total = arr.sum()
    if not total > 0:
        raise ValueError("no probability left on the kept labels")
    return [float(x) for x in arr / total]
