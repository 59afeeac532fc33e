"""Per goal category, the share of goal instances the camera sees from some navigable pose nearby.

    python scripts/goal_visibility.py [--gibson-maps FILE.pbz2] [--houses PATH] [--goals tv,...]
                                      [--json OUT.json] [--list]

Visible = at least `VISIBLE_MIN_PIXELS` label pixels of the instance in one semantic frame
(valid depth, back-projected onto the instance) from one of up to `POSES_PER_INSTANCE`
navigable poses within `VIEW_RADIUS_M`, facing it (`nav_agent/sim/visibility.py`). An
instance no pose sees cannot be mapped by any agent. Without a source it checks the Gibson
train maps of the shared data (`$HRO_SHARED_DATA`, default ../shared/data).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections import defaultdict
from dataclasses import asdict
from pathlib import Path

from nav_agent.categories import load_categories
from nav_agent.sim import SceneError, load_gibson_maps, load_houses
from nav_agent.sim.visibility import scene_visibility

SHARED = Path(
    os.environ.get("HRO_SHARED_DATA", Path(__file__).resolve().parents[1] / "../shared/data")
)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--gibson-maps", type=Path, default=None)
    parser.add_argument("--houses", type=Path, default=None)
    parser.add_argument("--goals", default=None, help="comma-separated goal names (default all)")
    parser.add_argument("--json", type=Path, default=None, help="write every instance here")
    parser.add_argument("--list", action="store_true", help="print every instance")
    args = parser.parse_args(argv)
    table = load_categories()
    try:
        goals = (
            [table.goal_index(name.strip()) for name in args.goals.split(",")]
            if args.goals
            else None
        )
    except KeyError as exc:
        parser.error(f"--goals: {exc.args[0]}")
    maps = args.gibson_maps
    if maps is None and args.houses is None:
        maps = SHARED / "gibson" / "train_info.pbz2"
        if not maps.exists():
            parser.error(
                f"{maps} does not exist: pass --gibson-maps or --houses, or set HRO_SHARED_DATA"
            )
    try:
        scenes = (load_gibson_maps(maps) if maps else []) + (
            load_houses(args.houses) if args.houses else []
        )
        rows = []
        for scene in scenes:
            present = scene.goals_present()
            chosen = [g for g in goals if g in present] if goals is not None else present
            rows.extend(scene_visibility(scene, chosen))
    except SceneError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    by_goal: dict[int, list[bool]] = defaultdict(list)
    for row in rows:
        by_goal[row.goal].append(row.visible)
        if args.list:
            print(
                f"  {table.goal_names[row.goal]:13s} {row.scene:14s} at {row.centre_xz}: "
                f"{row.cells:5d} cells, visible from {row.visible_poses}/{row.poses} poses, "
                f"best {row.best_pixels} px"
            )
    print("| category | instances | visible | share (%) |")
    print("|---|---:|---:|---:|")
    for goal in sorted(by_goal):
        seen = by_goal[goal]
        share = 100.0 * sum(seen) / len(seen)
        print(f"| {table.goal_names[goal]} | {len(seen)} | {sum(seen)} | {share:.0f} |")
    total = [v for seen in by_goal.values() for v in seen]
    if total:
        print(f"| all | {len(total)} | {sum(total)} | {100.0 * sum(total) / len(total):.0f} |")
    if args.json:
        args.json.write_text(json.dumps([asdict(r) for r in rows], indent=1), encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
