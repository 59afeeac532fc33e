"""Paired differences between the policies of one ``hro-compare`` run.

Every policy of a comparison ran the same episode list (``DIR/{policy}/episodes.jsonl``).
For each pair of policies (A before B in the ``--policies`` order) and each of SR and SPL,
`nav_agent.eval.paired.paired_difference` gives mean(A - B) over the episodes both finished
and its 95 % percentile-bootstrap interval. ``hro-compare`` prints the table, appends it to
``comparison.md`` and stores the rows under the key ``"paired"`` of ``comparison.json``
(beside the per-policy summaries).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from itertools import combinations
from pathlib import Path
from typing import Any

from nav_agent.eval.paired import PairedDifference, paired_difference
from nav_agent.eval.records import EpisodeKey, EpisodeRecord
from nav_agent.eval.results_file import read_records

PAIRED_METRICS = ("sr", "spl")


def metric_by_episode(records: Sequence[EpisodeRecord], metric: str) -> dict[EpisodeKey, float]:
    """{episode key: success (1/0) or SPL} of one policy's records."""
    if metric == "sr":
        return {r.key: 1.0 if r.success else 0.0 for r in records}
    if metric == "spl":
        return {r.key: float(r.spl) for r in records}
    raise ValueError(f"unknown metric {metric!r}; choose from {list(PAIRED_METRICS)}")


def paired_rows(
    records: Mapping[str, Sequence[EpisodeRecord]], policies: Sequence[str]
) -> list[PairedDifference]:
    """SR and SPL differences for every pair of `policies` (in order) with records."""
    rows: list[PairedDifference] = []
    present = [p for p in policies if records.get(p)]
    for a, b in combinations(present, 2):
        for metric in PAIRED_METRICS:
            va = metric_by_episode(records[a], metric)
            vb = metric_by_episode(records[b], metric)
            if any(k in vb for k in va):
                rows.append(paired_difference(metric, va, vb, a, b))
    return rows


def read_policy_records(out_dir: Path, policies: Sequence[str]) -> dict[str, list[EpisodeRecord]]:
    """Each policy's records from ``out_dir/{policy}/episodes.jsonl``."""
    return {p: read_records(out_dir / p / "episodes.jsonl") for p in policies}


def paired_markdown(rows: Sequence[PairedDifference]) -> str:
    """The paired table: difference and 95 % interval in percentage points."""
    lines = [
        "Paired differences (A - B, same episodes; 95 % percentile-bootstrap interval, "
        "points; * = interval excludes 0):",
        "",
        "| A | B | metric | episodes | A - B | 95 % interval |",
        "|---|---|---|---:|---:|---|",
    ]
    for r in rows:
        mark = " *" if r.excludes_zero else ""
        lines.append(
            f"| {r.policy_a} | {r.policy_b} | {r.metric.upper()} | {r.n} | "
            f"{100 * r.mean:+.1f}{mark} | [{100 * r.lo:+.1f}, {100 * r.hi:+.1f}] |"
        )
    return "\n".join(lines) + "\n"


def paired_json(rows: Sequence[PairedDifference]) -> list[dict[str, Any]]:
    return [r.to_json() for r in rows]
