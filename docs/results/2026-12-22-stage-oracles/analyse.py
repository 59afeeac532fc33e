"""Tables and plot of the stage-oracle record from the per-episode records.

    .venv/bin/python docs/results/2026-12-22-stage-oracles/analyse.py OUT

Reads the two new runs per set from OUT (run.sh layout: OUT/SET/POLICY/episodes.jsonl) and
the reused runs from the records beside this one (hro-rooms, oracle-beyond: rooms-policy;
nearest, oracle-room: heldout-navigation). Writes results.json, table.md and stages.png next
to this script: SR / SPL per policy and set, paired differences (95 % percentile bootstrap,
nav_agent.eval.paired) of each stage oracle against the policy one stage less true.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from nav_agent.eval.paired import paired_difference
from nav_agent.eval.results_file import read_records

HERE = Path(__file__).resolve().parent
RESULTS = HERE.parent
SETS = ("dev", "apache")
NEW = ("oracle-region-rooms", "oracle-openings", "oracle-map-rooms", "oracle-segmentation")
REUSED = {
    "hro-rooms": RESULTS / "2026-12-22-rooms-policy/runs",
    "oracle-beyond": RESULTS / "2026-12-22-rooms-policy/runs",
    "nearest": RESULTS / "2026-12-22-heldout-navigation",
    "oracle-room": RESULTS / "2026-12-22-heldout-navigation",
}
POLICIES = ("hro-rooms", *NEW, "oracle-beyond", "nearest", "oracle-room")
# (stage told the truth, the run with it, the run without it)
STAGES = (
    ("region classes (objects -> room)", "oracle-region-rooms", "hro-rooms"),
    ("same-room / new-room call", "oracle-openings", "oracle-region-rooms"),
    ("segmentation", "oracle-map-rooms", "oracle-openings"),
    ("door prior", "oracle-beyond", "oracle-map-rooms"),
)
# beside the chain: one stage told the truth with the others estimated
ALONE = (("segmentation alone", "oracle-segmentation", "hro-rooms"),)
VS_NEAREST = (*NEW, "hro-rooms", "oracle-beyond")


def path_of(out: Path, set_name: str, policy: str) -> Path:
    if policy in REUSED:
        base = REUSED[policy]
        sub = f"{set_name}/{policy}" if base.name == "runs" else f"{set_name}/runs/{policy}"
        return base / sub / "episodes.jsonl"
    return out / set_name / policy / "episodes.jsonl"


def pair(a: dict[Any, Any], b: dict[Any, Any], metric: str) -> dict[str, Any]:
    get = (lambda r: 1.0 if r.success else 0.0) if metric == "sr" else (lambda r: float(r.spl))
    d = paired_difference(
        metric, {k: get(r) for k, r in a.items()}, {k: get(r) for k, r in b.items()}
    )
    return {"n": d.n, "mean": 100 * d.mean, "lo": 100 * d.lo, "hi": 100 * d.hi}


def fmt(d: dict[str, Any]) -> str:
    star = " *" if d["lo"] > 0 or d["hi"] < 0 else ""
    return f"{d['mean']:+.1f}{star} [{d['lo']:+.1f}, {d['hi']:+.1f}]"


def analyse(out: Path) -> dict[str, Any]:
    result: dict[str, Any] = {}
    for s in SETS:
        runs = {p: {r.key: r for r in read_records(path_of(out, s, p))} for p in POLICIES}
        n = {p: len(r) for p, r in runs.items()}
        summary = {
            p: {
                "episodes": n[p],
                "sr": 100 * sum(r.success for r in recs.values()) / n[p],
                "spl": 100 * sum(r.spl for r in recs.values()) / n[p],
            }
            for p, recs in runs.items()
        }
        stages = {
            name: {m: pair(runs[a], runs[b], m) for m in ("sr", "spl")}
            for name, a, b in (*STAGES, *ALONE)
        }
        nearest = {
            p: {m: pair(runs[p], runs["nearest"], m) for m in ("sr", "spl")} for p in VS_NEAREST
        }
        result[s] = {"policies": summary, "stages": stages, "vs_nearest": nearest}
    return result


def markdown(result: dict[str, Any]) -> str:
    lines = ["| policy | " + " | ".join(f"{s} SR / SPL (n)" for s in SETS) + " |", "|---|---|---|"]
    for p in POLICIES:
        cells = [result[s]["policies"][p] for s in SETS]
        lines.append(f"| {p} | " + " | ".join(
            f"{c['sr']:.1f} / {c['spl']:.1f} ({c['episodes']})" for c in cells) + " |")  # fmt: skip
    lines += ["", "| stage told the truth (SPL points gained) | " + " | ".join(SETS) + " |"]
    lines.append("|---|---|---|")
    for name, a, b in (*STAGES, *ALONE):
        cells = [fmt(result[s]["stages"][name]["spl"]) for s in SETS]
        lines.append(f"| {name}: {a} - {b} | " + " | ".join(cells) + " |")
    lines += ["", "| policy - nearest | " + " | ".join(f"{s} SR | {s} SPL" for s in SETS) + " |"]
    lines.append("|---|---|---|---|---|")
    for p in VS_NEAREST:
        cells = [fmt(result[s]["vs_nearest"][p][m]) for s in SETS for m in ("sr", "spl")]
        lines.append(f"| {p} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot(result: dict[str, Any], path: Path) -> None:
    fig, ax = plt.subplots(figsize=(8.5, 3.4))
    width = 0.38
    for i, s in enumerate(SETS):
        ds = [result[s]["stages"][name]["spl"] for name, _, _ in STAGES]
        xs = [k + (i - 0.5) * width for k in range(len(STAGES))]
        err = [[d["mean"] - d["lo"] for d in ds], [d["hi"] - d["mean"] for d in ds]]
        ax.bar(xs, [d["mean"] for d in ds], width, yerr=err, capsize=3, label=f"procthor-{s}")
    ax.axhline(0, color="black", linewidth=0.8)
    ax.set_xticks(range(len(STAGES)), [name for name, _, _ in STAGES], fontsize=8)
    ax.set_ylabel("SPL gained by the truth (points)")
    ax.set_title("hro-rooms: SPL each stage loses (paired, 95 % interval)", fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def same_as_record(out: Path) -> dict[str, dict[str, int]]:
    """Each policy rerun on the first dev episodes (run.sh check) against the run compared:
    episodes whose success, SPL, steps, path length and failure are all equal."""
    fields = ("success", "spl", "steps", "path_length", "failure")
    found = {}
    for policy in ("hro-rooms", "oracle-beyond", "oracle-openings"):
        path = out / "dev" / f"{policy}_first10" / "episodes.jsonl"
        if not path.exists():
            continue
        rerun = read_records(path)
        runs = {r.key: r for r in read_records(path_of(out, "dev", policy))}
        same = sum(all(getattr(r, f) == getattr(runs[r.key], f) for f in fields) for r in rerun)
        found[policy] = {"episodes": len(rerun), "identical": same}
    return found


def main() -> None:
    out = Path(sys.argv[1] if len(sys.argv) > 1 else "runs/stage-oracles")
    result = analyse(out)
    result["reruns"] = same_as_record(out)
    (HERE / "results.json").write_text(json.dumps(result, indent=1) + "\n")
    (HERE / "table.md").write_text(markdown(result))
    plot(result, HERE / "stages.png")
    print(markdown(result))
    print("reruns on the first dev episodes:", result["reruns"])


if __name__ == "__main__":
    main()
