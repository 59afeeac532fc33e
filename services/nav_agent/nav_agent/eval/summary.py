"""Summaries of a run: ``summary.json``, ``summary.md`` and ``per_category.png``."""

from __future__ import annotations

import json
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from nav_agent.eval.records import FAILURES, EpisodeRecord


def _mean(values: Sequence[float]) -> float:
    return float(sum(values) / len(values)) if values else 0.0


def summarise(
    records: Sequence[EpisodeRecord], *, policy: str, model: str, backend: str, **extra: Any
) -> dict[str, Any]:
    """SR, SPL and DTS over all episodes and per goal category; SR and SPL are fractions."""
    by_cat: dict[str, list[EpisodeRecord]] = defaultdict(list)
    for rec in records:
        by_cat[rec.target].append(rec)
    failures = {name: sum(r.failure == name for r in records) for name in FAILURES}
    return {
        "episodes": len(records),
        "sr": _mean([float(r.success) for r in records]),
        "spl": _mean([r.spl for r in records]),
        "dts": _mean([r.dts for r in records]),
        "per_category": {
            cat: {
                "n": len(recs),
                "sr": _mean([float(r.success) for r in recs]),
                "spl": _mean([r.spl for r in recs]),
            }
            for cat, recs in sorted(by_cat.items())
        },
        "failures": failures,
        "degraded_episodes": sum(r.degraded for r in records),
        "reasoner_calls": sum(r.reasoner_calls for r in records),
        "policy": policy,
        "model": model,
        "backend": backend,
        **extra,
    }


def summary_markdown(summary: dict[str, Any]) -> str:
    lines = [
        f"# HRO evaluation: policy `{summary['policy']}`",
        "",
        f"LM: `{summary['model']}` (backend `{summary['backend']}`); "
        f"episodes: {summary['episodes']}",
        "",
        "| category | episodes | SR (%) | SPL (%) |",
        "|---|---:|---:|---:|",
    ]
    for cat, row in summary["per_category"].items():
        lines.append(f"| {cat} | {row['n']} | {100 * row['sr']:.1f} | {100 * row['spl']:.1f} |")
    lines.append(
        f"| **all** | {summary['episodes']} | {100 * summary['sr']:.1f} | "
        f"{100 * summary['spl']:.1f} |"
    )
    lines += ["", f"Mean distance to success: {summary['dts']:.2f} m", ""]
    lines.append(
        "Failures: " + ", ".join(f"{name} {count}" for name, count in summary["failures"].items())
    )
    return "\n".join(lines) + "\n"


PLOT_MANY_CATEGORIES = 8  # more categories than this: x labels at 60 degrees, smaller


def plot_per_category(summaries: dict[str, dict[str, Any]], path: Path) -> None:
    """Bar chart of SR per goal category, one bar group per policy (the paper's figure 3)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cats = sorted({c for s in summaries.values() for c in s["per_category"]})
    fig, ax = plt.subplots(figsize=(max(6.0, min(1.2 * len(cats), 0.45 * len(cats) + 8) + 2), 4))
    width = 0.8 / max(1, len(summaries))
    for i, (policy, summ) in enumerate(summaries.items()):
        xs = [j + i * width for j in range(len(cats))]
        ys = [100 * summ["per_category"].get(c, {"sr": 0.0})["sr"] for c in cats]
        ax.bar(xs, ys, width=width, label=policy)
    many = len(cats) > PLOT_MANY_CATEGORIES  # open-vocabulary runs: steeper, smaller labels
    ax.set_xticks(
        [j + 0.4 - width / 2 for j in range(len(cats))],
        cats,
        rotation=60 if many else 20,
        ha="right" if many else "center",
        fontsize=7 if many else None,
    )
    ax.set_ylabel("success rate (%)")
    ax.set_ylim(0, 100)
    ax.set_title("Success rate per goal category")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write_summary(out_dir: Path, summary: dict[str, Any]) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    (out_dir / "summary.md").write_text(summary_markdown(summary))
    plot_per_category({summary["policy"]: summary}, out_dir / "per_category.png")
