"""Per-category comparison of several runs on the same episodes (open-vocabulary targets).

`category_rows` gives SR/SPL per category and run; `paired_rows` the paired difference of each
run against a baseline (`nav_agent.eval.paired`), over all episodes and per category;
`target_room_check` where the instances of each category actually lie in the houses (ProcTHOR
room types) against the rooms M(target) names, for the knowledge base and the LM.
``scripts/open_vocab_report.py`` writes them as Markdown, JSON and a PNG.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from nav_agent.categories import load_categories
from nav_agent.eval.paired import paired_difference
from nav_agent.eval.records import EpisodeKey, EpisodeRecord
from nav_agent.sim import Scene

# ProcTHOR roomType -> the reasoner's room names (the four types ProcTHOR houses use).
PROCTHOR_ROOMS = {
    "Kitchen": "kitchen",
    "LivingRoom": "living room",
    "Bedroom": "bedroom",
    "Bathroom": "bathroom",
}

Runs = Mapping[str, Sequence[EpisodeRecord]]


def common_keys(runs: Runs) -> set[EpisodeKey]:
    """Episodes every run finished (only these are compared)."""
    sets = [{r.key for r in recs} for recs in runs.values()]
    return set.intersection(*sets) if sets else set()


def category_rows(runs: Runs, keys: set[EpisodeKey]) -> list[dict[str, Any]]:
    """One row per category: n and, per run, SR and SPL (fractions) over `keys`."""
    by_cat: dict[str, dict[str, list[EpisodeRecord]]] = defaultdict(lambda: defaultdict(list))
    for label, recs in runs.items():
        for r in recs:
            if r.key in keys:
                by_cat[r.target][label].append(r)
    rows = []
    for cat in sorted(by_cat):
        row: dict[str, Any] = {"category": cat, "n": len(next(iter(by_cat[cat].values())))}
        for label in runs:
            recs = by_cat[cat][label]
            row[label] = {
                "sr": float(np.mean([r.success for r in recs])),
                "spl": float(np.mean([r.spl for r in recs])),
            }
        rows.append(row)
    return rows


def paired_rows(runs: Runs, baseline: str, keys: set[EpisodeKey]) -> list[dict[str, Any]]:
    """Paired difference (run - baseline) of SR and SPL with 95 % intervals, over all common
    episodes ("all") and per category."""
    base = {r.key: r for r in runs[baseline] if r.key in keys}
    cats = ["all", *sorted({r.target for r in base.values()})]
    out = []
    for label, recs in runs.items():
        if label == baseline:
            continue
        mine = {r.key: r for r in recs if r.key in keys}
        for cat in cats:
            ks = [k for k in mine if cat == "all" or base[k].target == cat]
            for metric in ("sr", "spl"):
                a = {k: _metric(mine[k], metric) for k in ks}
                b = {k: _metric(base[k], metric) for k in ks}
                d = paired_difference(metric, a, b, label, baseline)
                out.append({"category": cat, **d.to_json()})
    return out


def _metric(record: EpisodeRecord, metric: str) -> float:
    return float(record.success) if metric == "sr" else float(record.spl)


def instance_rooms(scene: Scene, target: int) -> set[str]:
    """Reasoner room names of the ProcTHOR rooms holding an instance of target index
    `target` (a footprint cell inside the room's floor polygon); empty when absent."""
    from matplotlib.path import Path as PolygonPath

    cells = scene.geometry.goal_cells.get(target)
    if cells is None or not cells.any():
        return set()
    rows, cols = np.nonzero(cells)
    frame = scene.geometry.frame
    points = np.array([frame.center_of(int(i), int(j)) for i, j in zip(rows, cols, strict=True)])
    found = set()
    for room_type, poly in scene.rooms:
        name = PROCTHOR_ROOMS.get(room_type)
        if name is not None and PolygonPath(poly).contains_points(points).any():
            found.add(name)
    return found


def target_room_check(
    scenes: Sequence[Scene], sources: Mapping[str, Mapping[str, Sequence[str]]]
) -> list[dict[str, Any]]:
    """Per category: the houses holding it, how often each room type holds it, and for each
    source of M(target) (e.g. knowledge base, LM) its rooms and `hit`: the share of those
    houses where some instance lies in a room of M(target)."""
    table = load_categories()
    cats = sorted({c for rooms in sources.values() for c in rooms})
    rows = []
    for cat in cats:
        per_house = [instance_rooms(s, table.target_index(cat)) for s in scenes]
        per_house = [rooms for rooms in per_house if rooms]
        counts: dict[str, int] = defaultdict(int)
        for rooms in per_house:
            for room in rooms:
                counts[room] += 1
        row: dict[str, Any] = {"category": cat, "houses": len(per_house), "rooms": dict(counts)}
        for label, m in sources.items():
            chosen = set(m.get(cat, ()))
            hits = sum(bool(rooms & chosen) for rooms in per_house)
            row[label] = {
                "rooms": list(m.get(cat, ())),
                "hit": hits / len(per_house) if per_house else None,
            }
        rows.append(row)
    return rows


def write_sr_plot(rows: Sequence[Mapping[str, Any]], labels: Sequence[str], path: Path) -> None:
    """Grouped bars of SR per category and run."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cats = [str(r["category"]) for r in rows]
    fig, ax = plt.subplots(figsize=(max(6.0, 0.9 * len(cats) + 2), 4.2))
    width = 0.8 / max(1, len(labels))
    for i, label in enumerate(labels):
        xs = [j + i * width for j in range(len(cats))]
        ax.bar(xs, [100 * r[label]["sr"] for r in rows], width=width, label=label)
    ax.set_xticks(
        [j + 0.4 - width / 2 for j in range(len(cats))],
        [f"{c}\n(n={r['n']})" for c, r in zip(cats, rows, strict=True)],
        rotation=45,
        ha="right",
        fontsize=8,
    )
    ax.set_ylabel("success rate (%)")
    ax.set_ylim(0, 105)
    ax.set_title("Success rate per category (same episodes)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def per_category_markdown(summaries: Mapping[str, Mapping[str, Any]]) -> str:
    """A category-per-row table of SR / SPL per policy (`hro-compare --targets`: the wide
    table of comparison.md has a column per category, unreadable for dozens of them)."""
    policies = list(summaries)
    cats = sorted({c for s in summaries.values() for c in s["per_category"]})
    lines = [
        "| category | " + " | ".join(f"{p} SR / SPL (%) (n)" for p in policies) + " |",
        "|---|" + "---:|" * len(policies),
    ]
    for cat in cats:
        cells = []
        for p in policies:
            row = summaries[p]["per_category"].get(cat)
            cells.append(
                f"{100 * row['sr']:.0f} / {100 * row['spl']:.0f} ({row['n']})" if row else "-"
            )
        lines.append(f"| {cat} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def all_pairs(runs: Runs, keys: set[EpisodeKey]) -> list[dict[str, Any]]:
    """Paired SR and SPL differences over all common episodes for every pair of runs (a, b)
    with a listed after b (e.g. LM-only M(target) against the knowledge base)."""
    labels = list(runs)
    by_label = {lab: {r.key: r for r in runs[lab] if r.key in keys} for lab in labels}
    out = []
    for i, a in enumerate(labels):
        for b in labels[:i]:
            for metric in ("sr", "spl"):
                xa = {k: _metric(r, metric) for k, r in by_label[a].items()}
                xb = {k: _metric(r, metric) for k, r in by_label[b].items()}
                out.append(paired_difference(metric, xa, xb, a, b).to_json())
    return out
