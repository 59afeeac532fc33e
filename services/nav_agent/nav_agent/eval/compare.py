"""Paired differences between the policies of one ``hro-compare`` run.

Every policy of a comparison ran the same episode list (``DIR/{policy}/episodes.jsonl``).
For each pair of policies (A before B in the ``--policies`` order) and each of SR and SPL,
`nav_agent.eval.paired.paired_difference` gives mean(A - B) over the episodes both finished
and its 95 % percentile-bootstrap interval. ``hro-compare`` prints the table, appends it to
``comparison.md`` and stores the rows under the key ``"paired"`` of ``comparison.json``
(beside the per-policy summaries); `write_comparison` writes both files and the plots.

``python -m nav_agent.eval.compare DIR NAME [NAME ...]`` rebuilds those files from finished
runs in ``DIR/NAME/`` (runs made separately, e.g. `hro` with the tuned flags beside
baselines run earlier on the same ``episodes_spec.json``), without running an episode.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Mapping, Sequence
from itertools import combinations
from pathlib import Path
from typing import Any

from nav_agent.eval.category_report import per_category_markdown
from nav_agent.eval.paired import PairedDifference, paired_difference
from nav_agent.eval.records import EpisodeKey, EpisodeRecord
from nav_agent.eval.results_file import read_records
from nav_agent.eval.summary import plot_per_category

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


def plot_paired(rows: Sequence[PairedDifference], path: Path) -> None:
    """Forest plot: each pair's SR and SPL difference (points) with its 95 % interval."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    metrics = [m for m in PAIRED_METRICS if any(r.metric == m for r in rows)]
    fig, axes = plt.subplots(1, len(metrics), figsize=(5 * len(metrics), 0.45 * len(rows) + 1.5))
    for ax, metric in zip(list(getattr(axes, "flat", [axes])), metrics, strict=True):
        sel = [r for r in rows if r.metric == metric]
        ys = list(range(len(sel)))[::-1]
        for y, r in zip(ys, sel, strict=True):
            colour = "tab:green" if r.lo > 0 else "tab:red" if r.hi < 0 else "tab:gray"
            ax.plot([100 * r.lo, 100 * r.hi], [y, y], color=colour, lw=2)
            ax.plot([100 * r.mean], [y], "o", color=colour)
        ax.axvline(0.0, color="black", lw=0.8)
        ax.set_yticks(ys, [f"{r.policy_a} - {r.policy_b}" for r in sel])
        ax.set_xlabel(f"{metric.upper()} difference (points, 95 % interval)")
        ax.set_title(f"Paired {metric.upper()} differences (n = {sel[0].n if sel else 0})")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def paired_json(rows: Sequence[PairedDifference]) -> list[dict[str, Any]]:
    return [r.to_json() for r in rows]


def write_comparison(
    out_dir: Path, summaries: dict[str, dict[str, Any]], semantic: str, by_category: bool = False
) -> str:
    """comparison.{json,md} (summaries and the paired table), per_category.png and paired.png
    (the paired differences with their intervals) of the runs
    in out_dir/{name}/ for each name of `summaries`; returns the markdown. `by_category`
    (open-vocabulary runs) adds a table with one row per category."""
    names = list(summaries)
    rows = paired_rows(read_policy_records(out_dir, names), names)
    doc: dict[str, Any] = {**summaries, "paired": paired_json(rows)}
    (out_dir / "comparison.json").write_text(json.dumps(doc, indent=2) + "\n")
    table = comparison_markdown(summaries, semantic=semantic)
    if by_category:
        table += "\nPer category:\n\n" + per_category_markdown(summaries)
    if rows:
        table += "\n" + paired_markdown(rows)
        plot_paired(rows, out_dir / "paired.png")
    (out_dir / "comparison.md").write_text(table)
    plot_per_category(summaries, out_dir / "per_category.png")
    return table


def comparison_markdown(summaries: dict[str, dict[str, Any]], semantic: str) -> str:
    cats = sorted({c for s in summaries.values() for c in s["per_category"]})
    lm = next(
        (f"{s['model']} ({s['backend']})" for s in summaries.values() if s["backend"] != "none"),
        "none",
    )
    source = "ground truth" if semantic == "gt" else "noisy detector"
    lines = [
        f"LM: {lm}; semantic labels: {source}",
        "",
        "| policy | episodes | SR (%) | SPL (%) | DTS (m) | "
        + " | ".join(f"{c} SR/SPL" for c in cats)
        + " |",
        "|---|---:|---:|---:|---:|" + "---:|" * len(cats),
    ]
    for policy, s in summaries.items():
        cells = []
        for c in cats:
            row = s["per_category"].get(c)
            cells.append(
                f"{100 * row['sr']:.0f}/{100 * row['spl']:.0f} (n={row['n']})" if row else "-"
            )
        lines.append(
            f"| {policy} | {s['episodes']} | {100 * s['sr']:.1f} | {100 * s['spl']:.1f} | "
            f"{s['dts']:.2f} | " + " | ".join(cells) + " |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m nav_agent.eval.compare",
        description="Rebuild comparison.md/json from finished runs DIR/NAME/ (no episode runs).",
    )
    parser.add_argument("dir", type=Path)
    parser.add_argument("names", nargs="+", help="run folders under DIR, in table order")
    args = parser.parse_args(argv)
    summaries: dict[str, dict[str, Any]] = {}
    for name in args.names:
        path = args.dir / name / "summary.json"
        if not path.exists():
            parser.error(f"{path} does not exist (run that policy first)")
        summaries[name] = json.loads(path.read_text())
    semantics = {s.get("semantic", "gt") for s in summaries.values()}
    if len(semantics) != 1:
        parser.error(f"the runs mix semantic settings {sorted(semantics)}")
    print(write_comparison(args.dir, summaries, semantics.pop()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
