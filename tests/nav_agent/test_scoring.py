"""The paper's scores on the agent side (nav_agent/scoring.py): S_MC (eq. 1) and the final
score (eq. 8), with their normalisation over one decision's frontiers."""

from __future__ import annotations

import numpy as np
import pytest

from nav_agent.config import FrontierConfig
from nav_agent.scoring import final_scores, mixed_criteria, normalised_affinity


def test_mixed_criteria_prefers_near_and_large_with_documented_normalisation():
    cfg = FrontierConfig(area_weight=0.4, distance_weight=0.6)
    s = mixed_criteria([10, 20, 20], [4.0, 2.0, 8.0], cfg)
    # area / max area, nearness = 1 - d / max d
    expected = [0.4 * 0.5 + 0.6 * 0.5, 0.4 * 1 + 0.6 * 0.75, 0.4 * 1 + 0.6 * 0.0]
    assert s == pytest.approx(expected)
    assert np.argmax(s) == 1
    assert mixed_criteria([5], [3.0], cfg) == pytest.approx([0.4])
    assert mixed_criteria([5, 5], [0.0, 0.0], cfg) == pytest.approx([1.0, 1.0])
    with pytest.raises(ValueError, match="finite"):
        mixed_criteria([5, 6], [1.0, np.inf], cfg)


def test_final_score_formula():
    aff = [0.2, 0.8, 0.4]
    mc = [0.9, 0.1, 0.5]
    s = final_scores(aff, mc, affinity_weight=0.6)
    assert s == pytest.approx(
        [0.6 * 0.25 + 0.4 * 0.9, 0.6 * 1.0 + 0.4 * 0.1, 0.6 * 0.5 + 0.4 * 0.5]
    )
    # all-zero affinities: the affinity term vanishes, ranking = mixed criteria
    assert normalised_affinity([0, 0]).tolist() == [0.0, 0.0]
    assert final_scores([0, 0], [0.3, 0.7], 0.6) == pytest.approx([0.12, 0.28])
    with pytest.raises(ValueError, match="affinities"):
        final_scores([1.0], [0.2, 0.3], 0.5)


# -- decision rules (how a frontier without objects is scored) -------------------------------
def test_expected_affinity_is_the_mean_of_the_seen_affinities() -> None:
    from nav_agent.scoring import expected_affinity

    assert expected_affinity([0.2, 0.4, 0.9]) == pytest.approx(0.5)
    assert expected_affinity([]) == 0.0


def test_paper_rule_is_eq8_whatever_the_evidence() -> None:
    from nav_agent.scoring import affinity_term

    aff = [0.3, 1 / 7, 0.1]
    t = affinity_term("paper", aff, [True, False, True], prior_aff=0.44)
    assert t == pytest.approx([1.0, (1 / 7) / 0.3, 0.1 / 0.3])


def test_prior_rule_gives_a_frontier_without_objects_the_prior_affinity() -> None:
    from nav_agent.scoring import affinity_term

    aff = [0.3, 1 / 7, 0.1]
    t = affinity_term("prior", aff, [True, False, True], prior_aff=0.44)
    # the empty frontier (expected 0.44) outranks weak evidence (0.3) and evidence against (0.1)
    assert t == pytest.approx([0.3 / 0.44, 1.0, 0.1 / 0.44])
    with pytest.raises(ValueError, match="evidence flags"):
        affinity_term("prior", aff, [True], prior_aff=0.44)


def test_ratio_rule_is_a_bounded_likelihood_ratio() -> None:
    from nav_agent.scoring import affinity_term

    aff = [0.88, 1 / 7, 0.11]
    t = affinity_term("ratio", aff, [True, False, True], prior_aff=0.44)
    # lambda = 2, 1 (no evidence), 0.25 -> lambda / (1 + lambda); no max-normalisation
    assert t == pytest.approx([2 / 3, 0.5, 0.2])
    with pytest.raises(ValueError, match="> 0"):
        affinity_term("ratio", aff, [True, False, True], prior_aff=0.0)
    with pytest.raises(ValueError, match="unknown decision rule"):
        affinity_term("odds", aff, [True, False, True], prior_aff=0.44)


def test_mix_scores_is_eq8_with_any_term() -> None:
    from nav_agent.scoring import mix_scores

    assert mix_scores([0.5, 1.0], [1.0, 0.0], 0.6) == pytest.approx([0.7, 0.6])
    with pytest.raises(ValueError, match="frontiers"):
        mix_scores([0.5], [1.0, 0.0], 0.6)


def test_no_frontiers_give_no_scores() -> None:
    """An empty decision (every frontier dropped) scores nothing instead of failing on the
    maximum of an empty array."""
    assert mixed_criteria([], [], FrontierConfig()).size == 0
    assert normalised_affinity([]).size == 0


@pytest.mark.parametrize("rule", ["prior", "ratio"])
@pytest.mark.parametrize(("n_aff", "n_flags"), [(1, 3), (3, 1), (2, 3), (3, 2)])
def test_evidence_flags_must_match_the_affinities(rule: str, n_aff: int, n_flags: int) -> None:
    """One flag per affinity, either way round (a length-1 list would otherwise broadcast)."""
    from nav_agent.scoring import affinity_term

    with pytest.raises(ValueError, match="evidence flags"):
        affinity_term(rule, [0.5] * n_aff, [True] * n_flags, 0.3)


def test_mixed_criteria_normalises_values_below_one_and_all_zero_areas() -> None:
    cfg = FrontierConfig()
    a, b = cfg.area_weight, cfg.distance_weight
    got = mixed_criteria([0.5, 0.25], [0.5, 0.25], cfg)
    assert got == pytest.approx([a * 1.0 + b * 0.0, a * 0.5 + b * 0.5])
    # every area 0: the area term is 0, not 0 / 0; every distance 0: nearness 1
    assert mixed_criteria([0.0, 0.0], [0.0, 0.0], cfg) == pytest.approx([b, b])


def test_ratio_rule_needs_a_positive_expected_affinity_and_rules_are_named() -> None:
    from nav_agent.scoring import affinity_term

    for prior in (0.0, -0.1):
        with pytest.raises(ValueError, match="must be > 0"):
            affinity_term("ratio", [0.5], [True], prior)
    for rule in ("unknown", "zzz", "a"):
        with pytest.raises(ValueError, match="unknown decision rule"):
            affinity_term(rule, [0.5], [True], 0.3)


@pytest.mark.parametrize(("n_term", "n_mc"), [(1, 3), (3, 1), (2, 3), (3, 2)])
def test_mix_scores_needs_one_term_per_frontier(n_term: int, n_mc: int) -> None:
    from nav_agent.scoring import mix_scores

    with pytest.raises(ValueError):
        mix_scores([0.5] * n_term, [0.5] * n_mc, 0.2)
