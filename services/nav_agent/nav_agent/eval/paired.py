"""Paired comparison of two policies on the same episodes: mean difference and a 95 % interval.

For every episode both policies ran, d_i = metric_A(i) - metric_B(i) (SR: success 1/0, SPL in
[0, 1]). The point estimate is the mean of d_i; the interval is the percentile bootstrap over
episodes (resample the n paired differences with replacement `BOOTSTRAP_RESAMPLES` times, take
the 2.5th and 97.5th percentiles of the resampled means). Pairing removes the between-episode
variance (easy and hard episodes affect both policies), which is why a paired interval is much
narrower than the difference of two unpaired intervals. The resampling is seeded, so a table
is reproducible.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

BOOTSTRAP_RESAMPLES = 10_000  # percentile-interval error ~0.1 point at n = 150 episodes
BOOTSTRAP_SEED = 0  # fixed: the same records give the same interval
CONFIDENCE = 0.95


@dataclass(frozen=True)
class PairedDifference:
    """metric(A) - metric(B) over the episodes both ran (fractions, like SR and SPL)."""

    metric: str
    policy_a: str
    policy_b: str
    n: int
    mean: float
    lo: float  # lower end of the 95 % percentile-bootstrap interval
    hi: float  # upper end

    @property
    def excludes_zero(self) -> bool:
        return self.lo > 0.0 or self.hi < 0.0

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


def bootstrap_mean_interval(
    diffs: np.ndarray,
    resamples: int = BOOTSTRAP_RESAMPLES,
    seed: int = BOOTSTRAP_SEED,
    confidence: float = CONFIDENCE,
) -> tuple[float, float]:
    """Percentile-bootstrap interval of the mean of `diffs` (1-D)."""
    n = diffs.shape[0]
    if n == 0:
        raise ValueError("no paired episodes: cannot compute an interval")
    rng = np.random.default_rng(seed)
    means = np.empty(resamples, dtype=np.float64)
    # in blocks so that resamples x n indices never exceed a few MB
    block = max(1, 200_000 // n)
    for lo in range(0, resamples, block):
        hi = min(lo + block, resamples)
        idx = rng.integers(0, n, size=(hi - lo, n))
        means[lo:hi] = diffs[idx].mean(axis=1)
    tail = (1.0 - confidence) / 2.0
    low, high = np.quantile(means, [tail, 1.0 - tail])
    return float(low), float(high)


def cluster_bootstrap_interval(
    values: np.ndarray,
    clusters: Sequence[Any] | np.ndarray,
    resamples: int = BOOTSTRAP_RESAMPLES,
    seed: int = BOOTSTRAP_SEED,
) -> tuple[float, float]:
    """95 % percentile-bootstrap interval of the mean of `values` when rows come in clusters
    (the views of one building, the snapshots of one episode): whole clusters are resampled
    with replacement and the mean is taken over all their rows, so rows that move together
    do not count as independent."""
    values = np.asarray(values, dtype=np.float64)
    if values.size == 0:
        raise ValueError("no rows: cannot compute an interval")
    ids, inverse = np.unique(np.asarray(clusters), return_inverse=True)
    sums, counts = np.bincount(inverse, weights=values), np.bincount(inverse)
    pick = np.random.default_rng(seed).integers(0, ids.size, size=(resamples, ids.size))
    means = sums[pick].sum(axis=1) / counts[pick].sum(axis=1)
    return float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5))


def paired_difference(
    metric: str,
    a: Mapping[Any, float],
    b: Mapping[Any, float],
    policy_a: str = "A",
    policy_b: str = "B",
) -> PairedDifference:
    """Paired difference of `metric` between two runs keyed by episode; only the episodes
    present in both count (a ValueError when there are none)."""
    common = [k for k in a if k in b]
    if not common:
        raise ValueError(f"{policy_a} and {policy_b} share no episode: nothing to pair")
    diffs = np.array([float(a[k]) - float(b[k]) for k in common], dtype=np.float64)
    lo, hi = bootstrap_mean_interval(diffs)
    return PairedDifference(metric, policy_a, policy_b, len(common), float(diffs.mean()), lo, hi)
