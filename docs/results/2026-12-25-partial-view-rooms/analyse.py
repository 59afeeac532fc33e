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

from nav_agent.eval.run_tables import (
    load_runs,
    paired_table,
    plot_paired_spl,
    sr_spl_table,
    timing_lines,
    timing_ratios,
)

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
    # the addendum's tuning runs of eq. 8's a (only on the tuning set)
    "hro-rooms, partial views, a 0.4": str(
        HERE / "runs/{set}/hro-rooms-partial_a0.4/episodes.jsonl"
    ),
    "hro-rooms, partial views, a 0.6": str(
        HERE / "runs/{set}/hro-rooms-partial_a0.6/episodes.jsonl"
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
    ("hro-rooms, partial views, a 0.4", NEW),
    ("hro-rooms, partial views, a 0.6", NEW),
)


def main() -> None:
    runs = load_runs(SETS, list(RUNS), lambda s, p: Path(RUNS[p].format(set=s)))
    lines, table = sr_spl_table(runs, list(RUNS))
    pair_lines, paired = paired_table(runs, PAIRS)
    lines += ["", *pair_lines]
    timed = ("nearest", "hro-rooms-whole", "hro-rooms-partial")
    wall = timing_ratios(
        {n: HERE / "runs" / "dev" / f"timing_{n}" / "episodes.jsonl" for n in timed}, "nearest"
    )
    lines += ["", "Wall time, first 20 dev episodes, one run after the other (run.sh timing):"]
    lines += timing_lines(wall, "nearest")
    (HERE / "table.md").write_text("\n".join(lines) + "\n")
    payload = {"table": table, "paired": paired, "timing": wall}
    (HERE / "results.json").write_text(json.dumps(payload, indent=1) + "\n")
    print("\n".join(lines))
    plot_paired_spl(
        paired,
        (f"{NEW} - nearest", "hro-rooms - nearest"),
        NEW,
        HERE / "paired.png",
        xlabel="paired SPL difference, points (95 % interval)",
        title="hro-rooms against nearest, whole-room and partial views",
        fontsize=8,
    )


if __name__ == "__main__":
    main()
