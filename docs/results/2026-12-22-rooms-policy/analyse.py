"""Tables of the room-beyond record from the per-episode records under OUT (run.sh layout).

    .venv/bin/python docs/results/2026-12-22-rooms-policy/analyse.py OUT DEST

Writes DEST/results.json, DEST/table.md and DEST/paired.png: SR / SPL per policy and set,
paired differences (95 % percentile bootstrap, nav_agent.eval.paired), the share of
oracle-room's margin over nearest that hro-rooms keeps, the stage losses, wall time per
episode of hro-rooms against nearest on the episodes both ran on this machine today.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from nav_agent.eval.paired import paired_difference
from nav_agent.eval.results_file import read_records

SETS = ("dev", "apache", "gibson")
POLICIES = ("hro-rooms", "oracle-beyond", "hro", "nearest", "oracle-room", "oracle-objects")
PAIRS = (
    ("hro-rooms", "nearest"),
    ("oracle-beyond", "nearest"),
    ("hro", "nearest"),
    ("oracle-room", "nearest"),
    ("hro-rooms", "hro"),
    ("oracle-room", "oracle-beyond"),  # what the look-ahead area misses of the window's truth
    ("oracle-beyond", "hro-rooms"),  # what the estimate of the room beyond loses
)


def load(out: Path, set_name: str, policy: str) -> dict[Any, Any]:
    path = out / set_name / policy / "episodes.jsonl"
    return {r.key: r for r in read_records(path)} if path.exists() else {}


def pair(a: dict[Any, Any], b: dict[Any, Any], metric: str, na: str, nb: str) -> dict[str, Any]:
    get = (lambda r: 1.0 if r.success else 0.0) if metric == "sr" else (lambda r: float(r.spl))
    d = paired_difference(
        metric, {k: get(r) for k, r in a.items()}, {k: get(r) for k, r in b.items()}, na, nb
    )
    return {"n": d.n, "mean": 100 * d.mean, "lo": 100 * d.lo, "hi": 100 * d.hi}


def wall(out: Path, set_name: str, runs: dict[str, dict[Any, Any]]) -> dict[str, Any] | None:
    """Wall time per episode on the episodes today's nearest rerun (first 20) shares (in
    results.json only: those runs were made at other times, under other load)."""
    near = load(out, set_name, "nearest_first20")
    rooms = runs.get("hro-rooms", {})
    keys = [k for k in near if k in rooms]
    if not keys:
        return None
    out_d: dict[str, Any] = {"episodes": len(keys)}
    for name, recs in (("nearest", near), ("hro-rooms", rooms), ("hro", runs.get("hro", {}))):
        if all(k in recs for k in keys):
            w = sum(recs[k].wall_s for k in keys) / len(keys)
            steps = sum(recs[k].steps for k in keys)
            out_d[name] = {"s_per_episode": w, "ms_per_step": 1000 * w * len(keys) / steps}
    out_d["ratio_episode"] = out_d["hro-rooms"]["s_per_episode"] / out_d["nearest"]["s_per_episode"]
    out_d["ratio_step"] = out_d["hro-rooms"]["ms_per_step"] / out_d["nearest"]["ms_per_step"]
    return out_d


def timing(out: Path) -> dict[str, Any] | None:
    """nearest then hro-rooms on the first 20 dev episodes, run one after the other."""
    near, rooms = load(out, "dev", "timing_nearest"), load(out, "dev", "timing_hro-rooms")
    keys = [k for k in near if k in rooms]
    if not keys:
        return None
    res: dict[str, Any] = {"episodes": len(keys)}
    for name, recs in (("nearest", near), ("hro-rooms", rooms)):
        w = sum(recs[k].wall_s for k in keys)
        res[name] = {
            "s_per_episode": w / len(keys),
            "ms_per_step": 1000 * w / sum(recs[k].steps for k in keys),
        }
    res["ratio_episode"] = res["hro-rooms"]["s_per_episode"] / res["nearest"]["s_per_episode"]
    res["ratio_step"] = res["hro-rooms"]["ms_per_step"] / res["nearest"]["ms_per_step"]
    return res


def analyse_set(out: Path, set_name: str) -> dict[str, Any]:
    runs = {p: load(out, set_name, p) for p in POLICIES}
    runs = {p: r for p, r in runs.items() if r}
    res: dict[str, Any] = {"policies": {}, "paired": {}}
    for p, recs in runs.items():
        n = len(recs)
        res["policies"][p] = {
            "episodes": n,
            "sr": 100 * sum(r.success for r in recs.values()) / n,
            "spl": 100 * sum(r.spl for r in recs.values()) / n,
        }
    for a, b in PAIRS:
        if a in runs and b in runs:
            res["paired"][f"{a} - {b}"] = {
                m: pair(runs[a], runs[b], m, a, b) for m in ("sr", "spl")
            }
    p = res["paired"]
    if "hro-rooms - nearest" in p and "oracle-room - nearest" in p:
        res["margin_kept"] = (
            p["hro-rooms - nearest"]["spl"]["mean"] / p["oracle-room - nearest"]["spl"]["mean"]
        )
    res["wall"] = wall(out, set_name, runs)
    return res


def analyse_tuning(out: Path) -> dict[str, Any]:
    """Each tuning run (OUT/tune/hro-rooms_tT) against the record's nearest on those episodes."""
    near = load(out, "tune", "nearest")
    res: dict[str, Any] = {}
    for run in sorted((out / "tune").glob("hro-rooms_t*")):
        recs = load(out, "tune", run.name)
        if not recs:
            continue
        n = len(recs)
        res[run.name] = {
            "episodes": n,
            "sr": 100 * sum(r.success for r in recs.values()) / n,
            "spl": 100 * sum(r.spl for r in recs.values()) / n,
            "spl_minus_nearest": pair(recs, near, "spl", run.name, "nearest") if near else None,
        }
    return res


def fmt(d: dict[str, Any]) -> str:
    star = " *" if d["lo"] > 0 or d["hi"] < 0 else ""
    return f"{d['mean']:+.1f}{star} [{d['lo']:+.1f}, {d['hi']:+.1f}]"


def markdown(results: dict[str, Any]) -> str:
    lines = ["| set | policy | episodes | SR (%) | SPL (%) |", "|---|---|---:|---:|---:|"]
    for s, res in results.items():
        for p, v in res["policies"].items():
            lines.append(f"| {s} | {p} | {v['episodes']} | {v['sr']:.1f} | {v['spl']:.1f} |")
    lines += ["", "| set | pair | n | SR diff [95 %] | SPL diff [95 %] |", "|---|---|---:|---|---|"]
    for s, res in results.items():
        for name, d in res["paired"].items():
            lines.append(f"| {s} | {name} | {d['spl']['n']} | {fmt(d['sr'])} | {fmt(d['spl'])} |")
    lines.append("")
    for s, res in results.items():
        if "margin_kept" in res:
            lines.append(
                f"- {s}: hro-rooms keeps {100 * res['margin_kept']:.0f} % of oracle-room's SPL "
                "margin over nearest"
            )
    return "\n".join(lines) + "\n"


def plot(results: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sets = [s for s in results if results[s]["paired"]]
    if not sets:
        return
    fig, axes = plt.subplots(1, len(sets), figsize=(5 * len(sets), 3.6), squeeze=False)
    for ax, s in zip(axes[0], sets, strict=True):
        items = list(results[s]["paired"].items())
        for i, (_name, d) in enumerate(items):
            spl = d["spl"]
            ax.errorbar(
                spl["mean"],
                i,
                xerr=[[spl["mean"] - spl["lo"]], [spl["hi"] - spl["mean"]]],
                fmt="o",
                capsize=3,
            )
        ax.axvline(0, color="grey", lw=0.8)
        ax.set_yticks(range(len(items)), [n for n, _ in items], fontsize=8)
        ax.set_xlabel("paired SPL difference (points, 95 % interval)")
        ax.set_title(s)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(out: Path, dest: Path) -> int:
    results = {s: analyse_set(out, s) for s in SETS if (out / s).is_dir()}
    tuning = analyse_tuning(out) if (out / "tune").is_dir() else {}
    dest.mkdir(parents=True, exist_ok=True)
    text = (
        markdown(results)
        + "\nTuning (60 episodes):\n\n| run | SR (%) | SPL (%) | SPL - nearest |\n"
    )
    text += "|---|---:|---:|---|\n"
    for name, v in tuning.items():
        diff = fmt(v["spl_minus_nearest"]) if v["spl_minus_nearest"] else ""
        text += f"| {name} ({v['episodes']}) | {v['sr']:.1f} | {v['spl']:.1f} | {diff} |\n"
    timed = timing(out)
    if timed:
        text += (
            f"\nTiming (nearest, then hro-rooms, first {timed['episodes']} dev episodes): "
            f"{timed['hro-rooms']['s_per_episode']:.2f} s / "
            f"{timed['nearest']['s_per_episode']:.2f} s "
            f"per episode = {timed['ratio_episode']:.2f}x; per step "
            f"{timed['hro-rooms']['ms_per_step']:.1f} / {timed['nearest']['ms_per_step']:.1f} ms = "
            f"{timed['ratio_step']:.2f}x\n"
        )
    payload = {"held_out": results, "tuning": tuning, "timing": timed}
    (dest / "results.json").write_text(json.dumps(payload, indent=1) + "\n")
    (dest / "table.md").write_text(text)
    plot(results, dest / "paired.png")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1]), Path(sys.argv[2])))
