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


def main(out: Path) -> None:
    runs = load_runs(SETS, POLICIES, lambda s, p: path_of(out, s, p))
    lines, table = sr_spl_table(runs, POLICIES)
    pair_lines, paired = paired_table(runs, PAIRS)
    same_lines, same = same_path_as(runs, (NEW, "hro-rooms 5 cm", BEFORE))
    lines += ["", *pair_lines, "", "Episodes with nearest's step count and path length:", ""]
    lines += same_lines
    timed = ("timing_nearest", "timing_hro-rooms", "timing_hro-rooms_margin0")
    wall = timing_ratios({n: out / "dev" / n / "episodes.jsonl" for n in timed}, "timing_nearest")
    lines += ["", "Wall time, first 20 dev episodes, one run after the other (run.sh timing):"]
    lines += timing_lines(wall, "nearest")
    (HERE / "table.md").write_text("\n".join(lines) + "\n")
    (HERE / "results.json").write_text(
        json.dumps(
            {"table": table, "paired": paired, "same_as_nearest": same, "timing": wall},
            indent=1,
        )
        + "\n"
    )
    print("\n".join(lines))
    wanted = (
        f"{NEW} - nearest",
        "hro-rooms 5 cm - nearest",
        f"{BEFORE} - nearest",
        "oracle-map-rooms - nearest",
    )
    plot_paired_spl(
        paired,
        wanted,
        NEW,
        HERE / "paired.png",
        xlabel="paired SPL difference against nearest (points, 95 % interval)",
        figsize=(7.5, 3.6),
    )


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE / "runs")
