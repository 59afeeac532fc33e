"""Tables and plot of the partial-fit-every-type record from the per-episode records.

    .venv/bin/python docs/results/2026-12-25-partial-fit-every-type/analyse.py

Reads this record's runs (runs/SET/POLICY: hro and hro-rooms with today's defaults, the
partial-view fit that recalls every room type) and the reused ones: the same policies with the
first partial-view fit (partial-view-windows and partial-view-rooms records), hro with whole
windows (rooms-policy record, and on the tuning set the partial-view-windows record) and
`nearest` (heldout-navigation). Writes results.json, table.md and paired.png next to this
script: SR / SPL per policy and set and paired differences (95 % percentile bootstrap,
nav_agent.eval.paired), and the addendum's wall time (runs/dev/timing_POLICY).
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
HRO, ROOMS = "hro", "hro-rooms"
HRO_FIRST, ROOMS_FIRST = "hro, first partial fit", "hro-rooms, first partial fit"
HRO_WHOLE = "hro, whole windows"
RUNS = {  # policy -> path of its episodes.jsonl per set ({set})
    HRO: str(HERE / "runs/{set}/hro/episodes.jsonl"),
    ROOMS: str(HERE / "runs/{set}/hro-rooms/episodes.jsonl"),
    HRO_FIRST: str(
        RESULTS / "2026-12-25-partial-view-windows/runs/{set}/hro-partial/episodes.jsonl"
    ),
    ROOMS_FIRST: str(
        RESULTS / "2026-12-25-partial-view-rooms/runs/{set}/hro-rooms-partial/episodes.jsonl"
    ),
    HRO_WHOLE: str(RESULTS / "2026-12-22-rooms-policy/runs/{set}/hro/episodes.jsonl"),
    "nearest": str(RESULTS / "2026-12-22-heldout-navigation/{set}/runs/nearest/episodes.jsonl"),
}
TUNE_HRO_WHOLE = RESULTS / "2026-12-25-partial-view-windows/runs/tune/hro-whole/episodes.jsonl"
PAIRS = (
    (HRO, "nearest"),
    (ROOMS, "nearest"),
    (HRO, HRO_FIRST),
    (ROOMS, ROOMS_FIRST),
    (HRO, HRO_WHOLE),
    (HRO_FIRST, "nearest"),
    (ROOMS_FIRST, "nearest"),
)


def path_of(set_name: str, policy: str) -> Path:
    if set_name == "tune" and policy == HRO_WHOLE:
        return TUNE_HRO_WHOLE
    return Path(RUNS[policy].format(set=set_name))


def main() -> None:
    runs = load_runs(SETS, list(RUNS), path_of)
    lines, table = sr_spl_table(runs, list(RUNS))
    pair_lines, paired = paired_table(runs, PAIRS)
    lines += ["", *pair_lines]
    timed = ("nearest", HRO, ROOMS)
    wall = timing_ratios(
        {n: HERE / "runs" / "dev" / f"timing_{n}" / "episodes.jsonl" for n in timed}, "nearest"
    )
    lines += ["", "Wall time, first 20 dev episodes, one run after the other (run.sh timing):"]
    lines += timing_lines(wall, "nearest")
    (HERE / "table.md").write_text("\n".join(lines) + "\n")
    (HERE / "results.json").write_text(
        json.dumps({"table": table, "paired": paired, "timing": wall}, indent=1) + "\n"
    )
    print("\n".join(lines))
    plot_paired_spl(
        paired,
        (
            f"{HRO} - nearest",
            f"{ROOMS} - nearest",
            f"{HRO_FIRST} - nearest",
            f"{ROOMS_FIRST} - nearest",
        ),
        HRO,
        HERE / "paired.png",
        xlabel="paired SPL difference against nearest (points, 95 % interval)",
        title="hro and hro-rooms against nearest (blue: hro, today's fit)",
        fontsize=8,
    )


if __name__ == "__main__":
    main()
