"""Tables and plot of the partial-map-rooms record from the per-episode records.

    .venv/bin/python docs/results/2026-12-22-partial-map-rooms/analyse.py [OUT]

Reads this record's runs (runs/SET/NAME/episodes.jsonl next to this script, or OUT with the
same layout; `hro-rooms` is today's default, the `5 cm` runs segment on the map's own cells,
at 60799ca) and the reused ones from the records beside it: `hro-rooms` before (the 5 cm
segmentation without margin, calibrated-call record), `nearest` and `oracle-room`
(heldout-navigation), `oracle-map-rooms` (stage-oracles), `oracle-beyond` (rooms-policy).
Writes results.json, table.md and paired.png next to this script: SR / SPL per policy and
set, paired differences (95 % percentile bootstrap, nav_agent.eval.paired) and the timing.
"""

from __future__ import annotations

import json
import sys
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
NEW = "hro-rooms"
BEFORE = "hro-rooms before"
REUSED = {  # policy -> (record folder, path under it per set)
    BEFORE: ("2026-12-22-calibrated-call/runs", "{set}/hro-rooms-calibrated"),
    "nearest": ("2026-12-22-heldout-navigation", "{set}/runs/nearest"),
    "oracle-room": ("2026-12-22-heldout-navigation", "{set}/runs/oracle-room"),
    "oracle-map-rooms": ("2026-12-22-stage-oracles/runs", "{set}/oracle-map-rooms"),
    "oracle-beyond": ("2026-12-22-rooms-policy/runs", "{set}/oracle-beyond"),
}
# this record's runs: policy label -> run name under runs/SET (those not run on a set are left out)
OWN = {
    NEW: "hro-rooms",
    "hro-rooms 5 cm": "hro-rooms_5cm",
    "hro-rooms 5 cm, shares 0.71 / 0.58": "hro-rooms_5cm_shares_0.71_0.58",
    "hro-rooms 5 cm, threshold 0.05": "hro-rooms_5cm_t0.05",
    "oracle-region-rooms 5 cm": "oracle-region-rooms_5cm",
    "oracle-openings 5 cm": "oracle-openings_5cm",
    "oracle-region-rooms": "oracle-region-rooms",
    "oracle-openings": "oracle-openings",
}
TUNE_REUSED_HERE = {"oracle-map-rooms": "oracle-map-rooms", "oracle-beyond": "oracle-beyond"}
POLICIES = (*OWN, BEFORE, "nearest", "oracle-map-rooms", "oracle-beyond", "oracle-room")
PAIRS = (
    (NEW, "nearest"),
    (NEW, BEFORE),
    ("hro-rooms 5 cm", "nearest"),
    ("hro-rooms 5 cm", BEFORE),
    (NEW, "hro-rooms 5 cm"),
    (BEFORE, "nearest"),
    ("hro-rooms 5 cm, shares 0.71 / 0.58", "hro-rooms 5 cm"),
    ("hro-rooms 5 cm, threshold 0.05", "hro-rooms 5 cm"),
    ("oracle-region-rooms 5 cm", "nearest"),
    ("oracle-openings 5 cm", "nearest"),
    ("oracle-region-rooms", NEW),
    ("oracle-openings", "oracle-region-rooms"),
    ("oracle-map-rooms", "oracle-openings"),
    ("oracle-beyond", "oracle-map-rooms"),
    ("oracle-openings", "nearest"),
    ("oracle-map-rooms", "nearest"),
    ("oracle-beyond", "nearest"),
)


def path_of(out: Path, set_name: str, policy: str) -> Path:
    if policy in OWN:
        return out / set_name / OWN[policy] / "episodes.jsonl"
    if set_name == "tune":
        if policy in TUNE_REUSED_HERE:
            return out / "tune" / TUNE_REUSED_HERE[policy] / "episodes.jsonl"
        if policy == "nearest":
            return RESULTS / "2026-12-22-heldout-navigation/tune/runs/nearest/episodes.jsonl"
    if policy in REUSED:
        base, sub = REUSED[policy]
        return RESULTS / base / sub.format(set=set_name) / "episodes.jsonl"
    return out / set_name / "-" / "episodes.jsonl"  # not run on this set


def pair(a: dict[Any, Any], b: dict[Any, Any], metric: str) -> dict[str, Any]:
    d = paired_difference(
        metric,
        metric_by_episode(list(a.values()), metric),
        metric_by_episode(list(b.values()), metric),
    )
    return {"mean": 100 * d.mean, "low": 100 * d.lo, "high": 100 * d.hi, "n": d.n}


def main(out: Path) -> None:
    runs: dict[str, dict[str, dict[Any, Any]]] = {}
    for s in SETS:
        runs[s] = {}
        for p in POLICIES:
            path = path_of(out, s, p)
            if path.exists():
                runs[s][p] = {r.key: r for r in read_records(path)}
    table: dict[str, Any] = {}
    lines = ["| policy | " + " | ".join(SETS) + " |", "|---" * (len(SETS) + 1) + "|"]
    for p in POLICIES:
        cells = []
        for s in SETS:
            r = list(runs[s][p].values()) if p in runs[s] else []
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
    lines += ["", "Episodes with nearest's step count and path length:", ""]
    same: dict[str, Any] = {}
    for s, per in runs.items():
        for p in (NEW, "hro-rooms 5 cm", BEFORE):
            if p in per and "nearest" in per:
                n = per["nearest"]
                k = sum(
                    1
                    for e, r in per[p].items()
                    if e in n and (r.steps, r.path_length) == (n[e].steps, n[e].path_length)
                )
                same[f"{p} / {s}"] = [k, len(per[p])]
                lines.append(f"- {p} / {s}: {k} of {len(per[p])}")
    wall = timing(out)
    lines += ["", "Wall time, first 20 dev episodes, one run after the other (run.sh timing):"]
    lines += [
        f"- {name}: {w['wall_s']:.1f} s, {w['steps']} steps; {w['per_episode']:.2f}x nearest per "
        f"episode, {w['per_step']:.2f}x per step"
        for name, w in wall.items()
    ]
    (HERE / "table.md").write_text("\n".join(lines) + "\n")
    (HERE / "results.json").write_text(
        json.dumps(
            {"table": table, "paired": paired, "same_as_nearest": same, "timing": wall},
            indent=1,
        )
        + "\n"
    )
    print("\n".join(lines))
    plot(paired)


def timing(out: Path) -> dict[str, dict[str, float]]:
    """Wall time and steps of the timing runs, and their ratios to `nearest`'s."""
    runs = {}
    for name in ("timing_nearest", "timing_hro-rooms", "timing_hro-rooms_margin0"):
        path = out / "dev" / name / "episodes.jsonl"
        if path.exists():
            recs = read_records(path)
            runs[name] = (sum(r.wall_s for r in recs), sum(r.steps for r in recs))
    if "timing_nearest" not in runs:
        return {}
    t0, s0 = runs["timing_nearest"]
    return {
        k: {"wall_s": t, "steps": s, "per_episode": t / t0, "per_step": (t / s) / (t0 / s0)}
        for k, (t, s) in runs.items()
    }


def plot(paired: dict[str, Any]) -> None:
    fig, ax = plt.subplots(figsize=(7.5, 3.6))
    wanted = (
        f"{NEW} - nearest",
        "hro-rooms 5 cm - nearest",
        f"{BEFORE} - nearest",
        "oracle-map-rooms - nearest",
    )
    keys = [k for k in paired if k.split(" / ")[0] in wanted]
    for i, k in enumerate(keys):
        r = paired[k]["spl"]
        colour = "tab:blue" if k.startswith(f"{NEW} -") else "tab:grey"
        ax.errorbar(
            r["mean"],
            i,
            xerr=[[r["mean"] - r["low"]], [r["high"] - r["mean"]]],
            fmt="o",
            color=colour,
        )
    ax.axvline(0, color="k", lw=0.8)
    ax.set_yticks(range(len(keys)), keys, fontsize=7)
    ax.set_xlabel("paired SPL difference against nearest (points, 95 % interval)")
    fig.tight_layout()
    fig.savefig(HERE / "paired.png", dpi=120)


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE / "runs")
