"""The agent's side of the paper's frontier scoring: eq. 1 (mixed criteria) and eq. 8 (the
final score). The service computes the affinity of each frontier (eq. 7); the agent turns it
into an affinity term by one of the decision rules below and mixes it with S_MC here.

All scores are over the frontiers of one decision: S_MC's terms are normalised by their
maximum over those frontiers; every affinity term lies in [0, 1].

Decision rules (`PolicyConfig.decision_rule`; they differ in how a frontier without
evidence, i.e. without objects in its window, is scored):

- `paper` (`paper_affinity_term`): eq. 8 as published, S_aff / max S_aff; a frontier without
  objects gets the service's no-evidence posterior (uniform over the |R| rooms), so any weak
  evidence for a target room outranks it.
- `prior` (`prior_affinity_term`): a frontier without objects gets the expected affinity
  E[S_aff], the mean affinity of every frontier with objects the reasoner has scored in this
  episode (`expected_affinity`: an unexplored window is taken to be like an average explored
  one, on the classifier's own scale), then / max as in eq. 8.
- `ratio` (`ratio_affinity_term`): the evidence relative to that expectation, the ratio
  lambda = S_aff(O) / E[S_aff] (1 without objects), mapped to lambda / (1 + lambda) in
  (0, 1): 1/2 for no evidence, above for evidence for M(g), below for evidence against; no
  normalisation by the decision's best frontier.

Why not the room prior of houses P_0 (the share of floor area per room type, e.g. bedroom
0.44 in the tuning houses)? The classifiers' posteriors are much flatter than P_0 (object_nb:
P(bedroom | bed, lamp) = 0.22), so S_aff(P_0) would rank a frontier without objects above a
frontier next to a bed. The expected affinity is on the scale of the classifier that is used.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from nav_agent.config import DECISION_RULES, FrontierConfig

Scores = npt.NDArray[np.float64]


def mixed_criteria(
    areas: Sequence[float], distances: Sequence[float], config: FrontierConfig
) -> Scores:
    """Eq. 1, the mixed-criteria score of each frontier f_i:

        S_MC(f_i) = alpha * A(f_i) / max_f A(f) + beta * (1 - D(f_i) / max_f D(f))

    A = frontier area (cells), D = FMM path distance from the agent to the frontier point,
    alpha = `config.area_weight`, beta = `config.distance_weight`. Nearness (1 - D / max D),
    not distance, is scored so that nearer frontiers score higher; the farthest gets 0 (a
    single frontier scores alpha). A term whose maximum is 0 is 0 (area) or 1 (nearness).
    """
    a = np.asarray(areas, dtype=np.float64)
    d = np.asarray(distances, dtype=np.float64)
    if a.size == 0:
        return a
    if not np.all(np.isfinite(d)):
        raise ValueError("mixed criteria needs finite distances (drop unreachable frontiers)")
    area_term = a / a.max() if a.max() > 0 else np.zeros_like(a)
    near_term = 1.0 - d / d.max() if d.max() > 0 else np.ones_like(d)
    scores: Scores = config.area_weight * area_term + config.distance_weight * near_term
    return scores


def normalised_affinity(affinities: Sequence[float]) -> Scores:
    """S_aff(f_i) / max_f S_aff(f) (eq. 8's affinity term); all 0 when every affinity is 0."""
    aff = np.asarray(affinities, dtype=np.float64)
    if aff.size == 0:
        return aff
    top = aff.max()
    out: Scores = aff / top if top > 0 else np.zeros_like(aff)
    return out


def expected_affinity(seen: Sequence[float]) -> float:
    """E[S_aff] = (1 / |F_O|) * sum_{f in F_O} S_aff(f) over F_O, the frontiers with objects
    scored so far in the episode (this decision's included); 0 when there are none."""
    return float(np.mean(seen)) if len(seen) else 0.0


def paper_affinity_term(affinities: Sequence[float]) -> Scores:
    """Rule `paper`: S_aff(f_i) / max_f S_aff(f) (eq. 8), whatever the evidence."""
    return normalised_affinity(affinities)


def prior_affinity_term(
    affinities: Sequence[float], evidence: Sequence[bool], prior_aff: float
) -> Scores:
    """Rule `prior`: a_i = S_aff(f_i) if f_i has objects, else the expected affinity
    `prior_aff` (`expected_affinity`); then a_i / max_f a_f as in eq. 8."""
    aff = np.asarray(affinities, dtype=np.float64)
    has = np.asarray(evidence, dtype=bool)
    if aff.shape != has.shape:
        raise ValueError(f"{has.size} evidence flags for {aff.size} affinities")
    return normalised_affinity(np.where(has, aff, prior_aff).tolist())


def ratio_affinity_term(
    affinities: Sequence[float], evidence: Sequence[bool], prior_aff: float
) -> Scores:
    """Rule `ratio`: lambda_i = S_aff(f_i) / E[S_aff] if f_i has objects, else 1 (no
    evidence: as expected); the term is lambda_i / (1 + lambda_i)."""
    aff = np.asarray(affinities, dtype=np.float64)
    has = np.asarray(evidence, dtype=bool)
    if aff.shape != has.shape:
        raise ValueError(f"{has.size} evidence flags for {aff.size} affinities")
    if prior_aff <= 0:
        raise ValueError(f"the expected affinity must be > 0, got {prior_aff}")
    lam = np.where(has, aff / prior_aff, 1.0)
    out: Scores = lam / (1.0 + lam)
    return out


def affinity_term(
    rule: str, affinities: Sequence[float], evidence: Sequence[bool], prior_aff: float
) -> Scores:
    """The affinity term of eq. 8 under decision rule `rule` (see the module docstring)."""
    if rule == "paper":
        return paper_affinity_term(affinities)
    if rule == "prior":
        return prior_affinity_term(affinities, evidence, prior_aff)
    if rule == "ratio":
        return ratio_affinity_term(affinities, evidence, prior_aff)
    raise ValueError(f"unknown decision rule {rule!r}; choose from {list(DECISION_RULES)}")


def mix_scores(
    term: Sequence[float] | Scores, mc_scores: Sequence[float], affinity_weight: float
) -> Scores:
    """S(f_i) = a * term(f_i) + (1 - a) * S_MC(f_i): eq. 8 with any rule's affinity term."""
    t = np.asarray(term, dtype=np.float64)
    mc = np.asarray(mc_scores, dtype=np.float64)
    if t.shape != mc.shape:
        raise ValueError(f"{t.size} affinities for {mc.size} frontiers")
    scores: Scores = affinity_weight * t + (1.0 - affinity_weight) * mc
    return scores


def final_scores(
    affinities: Sequence[float], mc_scores: Sequence[float], affinity_weight: float
) -> Scores:
    """Eq. 8, the final score of each candidate frontier f_i:

        S(f_i) = a * S_aff(f_i) / max_f S_aff(f) + (1 - a) * S_MC(f_i)

    S_aff = the reasoner's affinity (eq. 7; for policy `rt` the 1/0 room match),
    S_MC = eq. 1, a = `PolicyConfig.affinity_weight`.
    """
    return mix_scores(paper_affinity_term(affinities), mc_scores, affinity_weight)
