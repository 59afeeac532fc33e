"""Paired bootstrap differences between two policies (nav_agent.eval.paired)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nav_agent.eval.paired import (
    bootstrap_mean_interval,
    cluster_bootstrap_interval,
    paired_difference,
)


def test_constant_difference_has_a_zero_width_interval() -> None:
    a = {i: 0.8 for i in range(50)}
    b = {i: 0.5 for i in range(50)}
    d = paired_difference("spl", a, b, "hro", "nearest")
    assert d.n == 50
    assert d.mean == pytest.approx(0.3)
    assert d.lo == pytest.approx(0.3) and d.hi == pytest.approx(0.3)
    assert d.excludes_zero


def test_only_shared_episodes_are_paired() -> None:
    a = {"e1": 1.0, "e2": 0.0, "e3": 1.0}
    b = {"e2": 1.0, "e3": 1.0, "e4": 0.0}
    d = paired_difference("sr", a, b)
    assert d.n == 2
    assert d.mean == pytest.approx(-0.5)


def test_no_shared_episode_is_an_error() -> None:
    with pytest.raises(ValueError, match="share no episode"):
        paired_difference("sr", {"a": 1.0}, {"b": 1.0}, "hro", "nearest")


def test_interval_matches_the_normal_approximation_for_a_large_sample() -> None:
    # n = 2000 differences: the bootstrap interval of the mean approaches mean +- 1.96 s/sqrt(n)
    rng = np.random.default_rng(1)
    diffs = rng.normal(0.05, 0.3, size=2000)
    lo, hi = bootstrap_mean_interval(diffs)
    half = 1.96 * diffs.std(ddof=1) / math.sqrt(diffs.size)
    assert lo == pytest.approx(diffs.mean() - half, abs=0.15 * half)
    assert hi == pytest.approx(diffs.mean() + half, abs=0.15 * half)


def test_pairing_narrows_the_interval_when_episodes_differ_in_difficulty() -> None:
    # episode difficulty dominates each policy's SPL, the policy adds a small constant:
    # the paired interval is narrow and excludes zero
    rng = np.random.default_rng(2)
    difficulty = rng.uniform(0.0, 1.0, size=150)
    noise = rng.normal(0.0, 0.02, size=150)
    a = {i: float(difficulty[i] + 0.05 + noise[i]) for i in range(150)}
    b = {i: float(difficulty[i]) for i in range(150)}
    d = paired_difference("spl", a, b)
    assert d.excludes_zero
    assert d.hi - d.lo < 0.02


def test_the_interval_is_reproducible() -> None:
    a = {i: float(i % 3 == 0) for i in range(40)}
    b = {i: float(i % 2 == 0) for i in range(40)}
    assert paired_difference("sr", a, b) == paired_difference("sr", a, b)


def test_cluster_bootstrap_resamples_whole_clusters() -> None:
    # two clusters of 100 rows, all 1 and all 0: a resample holds 0, 1 or 2 copies of each,
    # so the interval spans [0, 1]; resampling rows alone would give about [0.43, 0.57]
    values = np.r_[np.ones(100), np.zeros(100)]
    clusters = ["a"] * 100 + ["b"] * 100
    assert cluster_bootstrap_interval(values, clusters, 2000, 0) == (0.0, 1.0)
    assert cluster_bootstrap_interval(np.ones(5), ["x"] * 5) == (1.0, 1.0)
    with pytest.raises(ValueError, match="no rows"):
        cluster_bootstrap_interval(np.zeros(0), [])
