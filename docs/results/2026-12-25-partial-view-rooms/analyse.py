"""Tables and plot of the partial-view record's navigation from the per-episode records.

    .venv/bin/python docs/results/2026-12-25-partial-view-rooms/analyse.py

Reads this record's runs (runs/SET/hro-rooms-partial: hro-rooms with
policy.region_views=partial-while-open) and the reused ones: `hro-rooms` (whole-room views)
and `oracle-region-rooms` from the partial-map record, `nearest` and `oracle-room` from the
heldout-navigation record. Writes results.json, table.md and paired.png next to this script:
SR / SPL per policy and set and paired differences (95 % percentile bootstrap,
nav_agent.eval.paired).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from nav_agent.eval.compare import metric_by_episode
from nav_agent.eval.paired import paired_difference
from nav_agent.eval.results_file import read_records

HERE = Path(__file__).resolve().parent
RESULTS = HERE.parent
SETS = ("tune", "dev", "apache", "gibson")
NEW = "hro-rooms, partial views"
RUNS = {  # policy -> path of its episodes.jsonl per set ({set})
    NEW: str(HERE / "runs/{set}/hro-rooms-partial/episodes.jsonl"),
    "hro-rooms": str(RESULTS / "2026-12-22-partial-map-rooms/runs/{set}/hro-rooms/episodes.jsonl"),
    "nearest": str(RESULTS / "2026-12-22-heldout-navigation/{set}/runs/nearest/episodes.jsonl"),
    "oracle-room": str(
        RESULTS / "2026-12-22-heldout-navigation/{set}/runs/oracle-room/episodes.jsonl"
    ),
    # told each region's true room, the classifier is not asked: the view does not matter
    "oracle-region-rooms": str(
        RESULTS / "2026-12-22-partial-map-rooms/runs/{set}/oracle-region-rooms/episodes.jsonl"
    ),
}
PAIRS = (
    (NEW, "nearest"),
    (NEW, "hro-rooms"),
    ("hro-rooms", "nearest"),
    ("oracle-room", "nearest"),
    ("oracle-region-rooms", NEW),  # what the rooms of the regions still lose
    ("oracle-region-rooms", "hro-rooms"),
)


def pair(a: dict[Any, Any], b: dict[Any, Any], metric: str) -> dict[str, Any]:
    d = paired_difference(
        metric,
        metric_by_episode(list(a.values()), metric),
        metric_by_episode(list(b.values()), metric),
    )
    return {"mean": 100 * d.mean, "low": 100 * d.lo, "high": 100 * d.hi, "n": d.n}


def load() -> dict[str, dict[str, dict[Any, Any]]]:
    runs: dict[str, dict[str, dict[Any, Any]]] = {}
    for s in SETS:
        runs[s] = {}
        for p, pattern in RUNS.items():
            path = Path(pattern.format(set=s))
            if path.exists():
                runs[s][p] = {r.key: r for r in read_records(path)}
    return runs


def main() -> None:
    runs = load()
    table: dict[str, Any] = {}
    lines = ["| policy | " + " | ".join(SETS) + " |", "|---" * (len(SETS) + 1) + "|"]
    for p in RUNS:
        cells = []
        for s in SETS:
            r = list(runs[s].get(p, {}).values())
            if not r:
                cells.append("-")
                continue
            sr = 100 * sum(x.success for x in r) / len(r)
            spl = 100 * sum(float(x.spl) for x in r) / len(r)
            cells.append(f"{sr:.1f} / {spl:.1f} ({len(r)})")
            table.setdefault(s, {})[p] = {"sr": sr, "spl": spl, "episodes": len(r)}
        lines.append(f"| {p} | " + " | ".join(cells) + " |")
    lines += ["", "| pair | set | SR | SPL |", "|---|---|---|---|"]
    paired: dict[str, Any] = {}
    for a, b in PAIRS:
        for s, per in runs.items():
            if a in per and b in per:
                row = {m: pair(per[a], per[b], m) for m in ("sr", "spl")}
                paired[f"{a} - {b} / {s}"] = row
                fmt = [
                    f"{row[m]['mean']:+.1f} [{row[m]['low']:+.1f}, {row[m]['high']:+.1f}]"
                    for m in ("sr", "spl")
                ]
                lines.append(f"| {a} - {b} | {s} | {fmt[0]} | {fmt[1]} |")
    wall = timing()
    lines += ["", "Wall time, first 20 dev episodes, one run after the other (run.sh timing):"]
    lines += [
        f"- {name}: {w['wall_s']:.1f} s, {w['steps']} steps; {w['per_episode']:.2f}x nearest per "
        f"episode, {w['per_step']:.2f}x per step"
        for name, w in wall.items()
    ]
    (HERE / "table.md").write_text("\n".join(lines) + "\n")
    payload = {"table": table, "paired": paired, "timing": wall}
    (HERE / "results.json").write_text(json.dumps(payload, indent=1) + "\n")
    print("\n".join(lines))
    plot(paired)


def timing() -> dict[str, dict[str, float]]:
    """Wall time and steps of the timing runs, and their ratios to `nearest`'s."""
    runs = {}
    for name in ("nearest", "hro-rooms-whole", "hro-rooms-partial"):
        path = HERE / "runs" / "dev" / f"timing_{name}" / "episodes.jsonl"
        if path.exists():
            recs = read_records(path)
            runs[name] = (sum(r.wall_s for r in recs), sum(r.steps for r in recs))
    if "nearest" not in runs:
        return {}
    t0, s0 = runs["nearest"]
    return {
        k: {"wall_s": t, "steps": s, "per_episode": t / t0, "per_step": (t / s) / (t0 / s0)}
        for k, (t, s) in runs.items()
    }


def plot(paired: dict[str, Any]) -> None:
    keys = [k for k in paired if k.split(" / ")[0] in (f"{NEW} - nearest", "hro-rooms - nearest")]
    fig, ax = plt.subplots(figsize=(7.5, 3.4))
    for i, k in enumerate(keys):
        r = paired[k]["spl"]
        colour = "tab:blue" if k.startswith(NEW) else "tab:grey"
        err = [[r["mean"] - r["low"]], [r["high"] - r["mean"]]]
        ax.errorbar(r["mean"], i, xerr=err, fmt="o", color=colour)
    ax.axvline(0, color="black", lw=0.8)
    ax.set_yticks(range(len(keys)), keys, fontsize=8)
    ax.set_xlabel("paired SPL difference, points (95 % interval)")
    ax.set_title("hro-rooms against nearest, whole-room and partial views")
    fig.tight_layout()
    fig.savefig(HERE / "paired.png", dpi=120)


if __name__ == "__main__":
    main()
