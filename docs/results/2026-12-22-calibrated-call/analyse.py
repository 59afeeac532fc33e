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

from nav_agent.eval.run_tables import (
    load_runs,
    paired_table,
    plot_paired_spl,
    same_path_as,
    sr_spl_table,
)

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


def main(out: Path) -> None:
    runs = load_runs(SETS, POLICIES, lambda s, p: path_of(out, s, p))
    lines, table = sr_spl_table(runs, POLICIES, rows="set")
    pair_lines, paired = paired_table(runs, PAIRS)
    same_lines, same = same_path_as(runs, (NEW, "hro-rooms"))
    lines += ["", *pair_lines, ""]
    lines += [
        "Episodes with nearest's step count and path length (as far as these two tell, its path):"
    ]
    lines += ["", *same_lines]
    (HERE / "table.md").write_text("\n".join(lines) + "\n")
    (HERE / "results.json").write_text(
        json.dumps({"table": table, "paired": paired, "same_as_nearest": same}, indent=1) + "\n"
    )
    print("\n".join(lines))
    plot_paired_spl(
        paired,
        (f"{NEW} - nearest", "hro-rooms - nearest"),
        NEW,
        HERE / "paired.png",
        xlabel="paired SPL difference against nearest (points, 95 % interval)",
        figsize=(7, 3.2),
    )


if __name__ == "__main__":
    main(Path(sys.argv[1]))
