"""Tables and plot of the calibrated-call record from the per-episode records.

    .venv/bin/python docs/results/2026-12-22-calibrated-call/analyse.py OUT

Reads the new runs from OUT (run.sh layout: OUT/SET/POLICY/episodes.jsonl) and the reused
ones from the records beside this one (hro-rooms: rooms-policy; nearest, oracle-room:
heldout-navigation; oracle-map-rooms: stage-oracles). Writes results.json, table.md and
paired.png next to this script: SR / SPL per policy and set, paired differences (95 %
percentile bootstrap, nav_agent.eval.paired) against `nearest` and against `hro-rooms`.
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
NEW = "hro-rooms-calibrated"
REUSED = {  # policy -> (record folder, path under it per set)
    "hro-rooms": ("2026-12-22-rooms-policy/runs", "{set}/hro-rooms"),
    "nearest": ("2026-12-22-heldout-navigation", "{set}/runs/nearest"),
    "oracle-room": ("2026-12-22-heldout-navigation", "{set}/runs/oracle-room"),
    "oracle-map-rooms": ("2026-12-22-stage-oracles/runs", "{set}/oracle-map-rooms"),
}
TUNE = {"hro-rooms": "2026-12-22-rooms-policy/runs/tune/hro-rooms_t0.1"}
POLICIES = (NEW, "hro-rooms", "nearest", "oracle-map-rooms", "oracle-room")
PAIRS = ((NEW, "nearest"), (NEW, "hro-rooms"), ("hro-rooms", "nearest"))


def path_of(out: Path, set_name: str, policy: str) -> Path:
    if set_name == "tune" and policy in TUNE:
        return RESULTS / TUNE[policy] / "episodes.jsonl"
    if set_name == "tune" and policy == "nearest":
        return RESULTS / "2026-12-22-heldout-navigation/tune/runs/nearest/episodes.jsonl"
    if policy in REUSED:
        base, sub = REUSED[policy]
        return RESULTS / base / sub.format(set=set_name) / "episodes.jsonl"
    return out / set_name / policy / "episodes.jsonl"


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
    lines = ["| set | " + " | ".join(POLICIES) + " |", "|---" * (len(POLICIES) + 1) + "|"]
    for s, per in runs.items():
        cells = []
        for p in POLICIES:
            r = list(per[p].values()) if p in per else []
            sr = 100 * sum(x.success for x in r) / len(r) if r else float("nan")
            spl = 100 * sum(float(x.spl) for x in r) / len(r) if r else float("nan")
            cells.append(f"{sr:.1f} / {spl:.1f} ({len(r)})" if r else "-")
            table.setdefault(s, {})[p] = {"sr": sr, "spl": spl, "episodes": len(r)}
        lines.append(f"| {s} | " + " | ".join(cells) + " |")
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
    lines += [
        "",
        "Episodes with nearest's step count and path length (as far as these two tell, its path):",
        "",
    ]
    same: dict[str, Any] = {}
    for s, per in runs.items():
        for p in (NEW, "hro-rooms"):
            if p in per and "nearest" in per:
                n = per["nearest"]
                k = sum(
                    1
                    for e, r in per[p].items()
                    if e in n and (r.steps, r.path_length) == (n[e].steps, n[e].path_length)
                )
                same[f"{p} / {s}"] = [k, len(per[p])]
                lines.append(f"- {p} / {s}: {k} of {len(per[p])}")
    (HERE / "table.md").write_text("\n".join(lines) + "\n")
    (HERE / "results.json").write_text(
        json.dumps({"table": table, "paired": paired, "same_as_nearest": same}, indent=1) + "\n"
    )
    print("\n".join(lines))
    plot(paired)


def plot(paired: dict[str, Any]) -> None:
    fig, ax = plt.subplots(figsize=(7, 3.2))
    keys = [k for k in paired if k.split(" / ")[0] in (f"{NEW} - nearest", "hro-rooms - nearest")]
    for i, k in enumerate(keys):
        r = paired[k]["spl"]
        colour = "tab:blue" if k.startswith(NEW) else "tab:grey"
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
    main(Path(sys.argv[1]))
