"""Load every scene under ../shared (or given paths) and report counts and skipped objects.

    .venv/bin/python scripts/check_scenes.py [PATH ...]

A PATH is a house file or folder, or a SemExp ``*_info.pbz2`` maps file. Exit status 1 when a
scene fails to load (the error names the file and the problem).
"""

from __future__ import annotations

import os
import sys
from collections import Counter
from pathlib import Path

from nav_agent.categories import load_categories
from nav_agent.sim import SceneError, load_gibson_maps, load_houses

SHARED_DATA = Path(
    os.environ.get("HRO_SHARED_DATA")
    or Path(__file__).resolve().parents[1] / ".." / "shared" / "data"
)
DEFAULT_PATHS = (SHARED_DATA / "houses", SHARED_DATA / "gibson" / "train_info.pbz2")


def check(path: Path) -> tuple[int, int]:
    goals = load_categories().goal_names
    try:
        scenes = load_gibson_maps(path) if path.name.endswith(".pbz2") else load_houses(path)
    except SceneError as exc:
        print(f"FAILED {exc}")
        return 0, 1
    failures = 0
    objects = kept = by_type = 0
    skipped: Counter[str] = Counter()
    goal_counts: Counter[str] = Counter()
    for scene in scenes:
        try:
            geo = scene.build()
        except SceneError as exc:
            print(f"FAILED {exc}")
            failures += 1
            continue
        rep = scene.report
        objects, kept, by_type = (
            objects + rep.objects,
            kept + rep.kept,
            by_type + rep.kept_by_type_size,
        )
        skipped.update(rep.skipped)
        goal_counts.update(goals[g] for g in scene.goals_present())
        area = geo.navigable.sum() * geo.frame.res**2
        print(f"  {scene.name} floor {scene.floor_id}: navigable {area:6.1f} m^2, "
              f"goals {[goals[g] for g in scene.goals_present()]}")  # fmt: skip
    print(f"{path}: {len(scenes)} scenes, {failures} failed")
    if objects:
        print(f"  objects {objects}, kept {kept} ({by_type} sized by objectType), "
              f"skipped {sum(skipped.values())}")  # fmt: skip
        for what, n in skipped.most_common():
            print(f"    skipped {n} x {what}")
    print(f"  scenes holding each goal: {dict(goal_counts)}")
    return len(scenes), failures


def main(argv: list[str]) -> int:
    paths = [Path(p) for p in argv] or [p for p in DEFAULT_PATHS if p.exists()]
    if not paths:
        print(
            f"error: no paths given and {SHARED_DATA} is absent: give scene files or folders as "
            "arguments, or set HRO_SHARED_DATA to the shared data folder",
            file=sys.stderr,
        )
        return 2
    total = failed = 0
    for path in paths:
        n, f = check(path)
        total, failed = total + n, failed + f
    print(f"total: {total} scenes, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
