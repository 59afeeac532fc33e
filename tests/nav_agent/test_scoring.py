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
