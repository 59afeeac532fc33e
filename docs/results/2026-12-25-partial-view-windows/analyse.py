"""Tables and plot of the partial-view-windows record from the per-episode records.

    .venv/bin/python docs/results/2026-12-25-partial-view-windows/analyse.py

Reads this record's runs (runs/SET/NAME: `hro` with policy.window_view=partial, and on the
tuning set also with whole windows) and the reused ones: `hro` with whole windows (the
rooms-policy record), `nearest` and `oracle-room` (heldout-navigation), `hro-rooms` with
today's defaults (partial-view-rooms). Writes results.json, table.md and paired.png next to
this script: SR / SPL per policy and set, paired differences (95 % percentile bootstrap,
nav_agent.eval.paired), the episodes that kept nearest's path, the rerun check and the timing.
"""

from __future__ import annotations

import json
from pathlib import Path

from nav_agent.eval.results_file import read_records
from nav_agent.eval.run_tables import (
    load_runs,
    paired_table,
    plot_paired_spl,
    same_path_as,
    sr_spl_table,
    timing_lines,
    timing_ratios,
)

HERE = Path(__file__).resolve().parent
RESULTS = HERE.parent
SETS = ("tune", "dev", "apache", "gibson")
NEW = "hro, partial windows"
OLD = "hro, whole windows"
RUNS = {  # policy -> path of its episodes.jsonl per set ({set})
    NEW: str(HERE / "runs/{set}/hro-partial/episodes.jsonl"),
    OLD: str(RESULTS / "2026-12-22-rooms-policy/runs/{set}/hro/episodes.jsonl"),
    "nearest": str(RESULTS / "2026-12-22-heldout-navigation/{set}/runs/nearest/episodes.jsonl"),
    "hro-rooms": str(
        RESULTS / "2026-12-25-partial-view-rooms/runs/{set}/hro-rooms-partial/episodes.jsonl"
    ),
    "oracle-room": str(
        RESULTS / "2026-12-22-heldout-navigation/{set}/runs/oracle-room/episodes.jsonl"
    ),
}
TUNE_OLD = HERE / "runs/tune/hro-whole/episodes.jsonl"  # the rooms-policy record has no tune hro
PAIRS = (
    (NEW, "nearest"),
    (NEW, OLD),
    (OLD, "nearest"),
    ("hro-rooms", "nearest"),
    (NEW, "hro-rooms"),
    ("oracle-room", NEW),
)


def path_of(set_name: str, policy: str) -> Path:
    if set_name == "tune" and policy == OLD:
        return TUNE_OLD
    return Path(RUNS[policy].format(set=set_name))


def rerun_check() -> dict[str, int]:
    """hro with whole windows rerun today on the first 20 dev episodes (run.sh check) against
    the rooms-policy record's run: episodes whose success, SPL, steps and path are equal."""
    path = HERE / "runs/dev/hro_first20/episodes.jsonl"
    if not path.exists():
        return {}
    old = {r.key: r for r in read_records(Path(RUNS[OLD].format(set="dev")))}
    fields = ("success", "spl", "steps", "path_length", "failure")
    rerun = read_records(path)
    same = sum(all(getattr(r, f) == getattr(old[r.key], f) for f in fields) for r in rerun)
    return {"episodes": len(rerun), "identical": same}


def main() -> None:
    runs = load_runs(SETS, list(RUNS), path_of)
    lines, table = sr_spl_table(runs, list(RUNS))
    pair_lines, paired = paired_table(runs, PAIRS)
    same_lines, same = same_path_as(runs, (NEW, OLD))
    lines += ["", *pair_lines, "", "Episodes with nearest's step count and path length:", ""]
    lines += same_lines
    check = rerun_check()
    if check:
        lines += ["", f"Rerun of {OLD} on the first dev episodes: {check['identical']} of "
                  f"{check['episodes']} identical to the rooms-policy record's run."]  # fmt: skip
    timed = ("nearest", "hro-whole", "hro-partial")
    wall = timing_ratios(
        {n: HERE / "runs" / "dev" / f"timing_{n}" / "episodes.jsonl" for n in timed}, "nearest"
    )
    if wall:
        lines += ["", "Wall time, first 20 dev episodes, one run after the other (run.sh timing):"]
        lines += timing_lines(wall, "nearest")
    (HERE / "table.md").write_text("\n".join(lines) + "\n")
    payload = {"table": table, "paired": paired, "same_as_nearest": same, "rerun": check}
    (HERE / "results.json").write_text(json.dumps(payload | {"timing": wall}, indent=1) + "\n")
    print("\n".join(lines))
    plot_paired_spl(
        paired,
        (f"{NEW} - nearest", f"{OLD} - nearest", "hro-rooms - nearest"),
        NEW,
        HERE / "paired.png",
        xlabel="paired SPL difference against nearest (points, 95 % interval)",
        title="hro with partial-view windows against nearest",
        fontsize=8,
    )


if __name__ == "__main__":
    main()
