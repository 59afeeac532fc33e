"""The agent's side of the paper's frontier scoring: eq. 1 (mixed criteria) and eq. 8 (the
final score). The service computes the affinity of each frontier (eq. 7); the agent
normalises it over the decision's frontiers and mixes it with S_MC here.

All scores are over the frontiers of one decision: each term is normalised by its maximum
over those frontiers, so every term lies in [0, 1].
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from nav_agent.config import FrontierConfig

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


def final_scores(
    affinities: Sequence[float], mc_scores: Sequence[float], affinity_weight: float
) -> Scores:
    """Eq. 8, the final score of each candidate frontier f_i:

        S(f_i) = a * S_aff(f_i) / max_f S_aff(f) + (1 - a) * S_MC(f_i)

    S_aff = the reasoner's affinity (eq. 7; for policy `rt` the 1/0 room match),
    S_MC = eq. 1, a = `PolicyConfig.affinity_weight`.
    """
    mc = np.asarray(mc_scores, dtype=np.float64)
    aff = normalised_affinity(affinities)
    if aff.shape != mc.shape:
        raise ValueError(f"{aff.size} affinities for {mc.size} frontiers")
    scores: Scores = affinity_weight * aff + (1.0 - affinity_weight) * mc
    return scores
