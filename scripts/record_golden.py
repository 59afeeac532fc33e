"""Record the navigation agent's golden run: tests/nav_agent/golden/golden_episodes.json.

    .venv/bin/python scripts/record_golden.py [--shared-data DIR] [--groups shipped/hro,...]

`tests/nav_agent/test_golden_replay.py` replays every recorded episode and fails on any
changed action. Regenerate the file ONLY when the agent's behaviour is meant to change, in a
commit that says which behaviour changed and why; a restructuring must pass the replay
unchanged. The recording needs ../shared/data (dev houses, Gibson maps): without it the script
stops rather than write a file that lacks those groups (`--groups` records a subset and keeps
the other groups of the existing file).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

TESTS = Path(__file__).resolve().parents[1] / "tests" / "nav_agent"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--shared-data", type=Path, help="the shared data folder (default ../shared/data)"
    )
    parser.add_argument("--groups", help="comma-separated group names (default: all)")
    args = parser.parse_args(argv)
    if args.shared_data is not None:
        os.environ["HRO_SHARED_DATA"] = str(args.shared_data)
    sys.path.insert(0, str(TESTS))
    import golden_run as g  # reads HRO_SHARED_DATA: set it first

    if not g.simd_pinned():  # numpy's kernels pinned as in the replay: start again with them
        env = {**os.environ, **g.PINNED_SIMD_ENV}
        script = str(Path(__file__).resolve())
        os.execve(sys.executable, [sys.executable, script, *(argv or sys.argv[1:])], env)

    names = [n.strip() for n in args.groups.split(",")] if args.groups else None
    known = {grp.name for grp in g.GROUPS}
    if names is not None and (bad := sorted(set(names) - known)):
        parser.error(f"--groups: unknown {bad}; known: {sorted(known)}")
    groups = [grp for grp in g.GROUPS if names is None or grp.name in names]
    missing = [g.shared_file(f) for f in (g.DEV_FILE, g.GIBSON_FILE)]
    missing = [p for p in missing if not p.exists()]
    if any(grp.needs_shared for grp in groups) and missing:
        parser.error(f"shared data not found: {', '.join(map(str, missing))} (give --shared-data)")
    out: dict = {"groups": {}}
    if names is not None and g.GOLDEN_FILE.exists():
        out = g.load_golden()
    scene_cache: dict[str, dict] = {}
    for group in groups:
        out["groups"][group.name] = record_group(g, group, scene_cache)
    write_golden(g, out)
    return 0


def record_group(g: Any, group: Any, scene_cache: dict[str, dict]) -> dict[str, Any]:
    """One group's episodes (`g` is tests/nav_agent/golden_run), with the settings they ran
    with; prints each episode's outcome. `scene_cache` keeps each source's scenes."""
    started = time.process_time()
    if group.source not in scene_cache:
        scene_cache[group.source] = {s.key: s for s in g.load_scenes(group.source)}
    scenes = scene_cache[group.source]
    episodes = g.select_episodes(group, list(scenes.values()))
    traces = list(g.run_group(group, scenes, episodes))
    entry = {
        "source": group.source,
        "policy": group.policy,
        "semantic": group.semantic,
        "max_steps": group.max_steps,
        "reasoner": group.reasoner,
        "picks": [list(pick) for pick in group.picks],
        "policy_overrides": dict(group.policy_overrides),
        "episodes": traces,
    }
    steps = sum(len(t["actions"]) for t in traces)
    print(
        f"{group.name}: {len(traces)} episodes, {steps} steps, "
        f"{time.process_time() - started:.1f} s CPU"
    )
    for t in traces:
        r = t["record"]
        print(f"   {t['episode_id']}: {r['steps']} steps {r['failure']} {r['stop_reason']!r}")
    return entry


def write_golden(g: Any, out: dict[str, Any]) -> None:
    """The golden file: the recording's settings, then its groups in golden_run's order."""
    out["format"] = g.FORMAT_VERSION
    out["resolution"] = list(g.RESOLUTION)
    out["check_every"] = g.CHECK_EVERY
    out["recorded_on"] = g.platform_info()
    g.GOLDEN_FILE.parent.mkdir(parents=True, exist_ok=True)
    ordered = {k: out[k] for k in ("format", "resolution", "check_every", "recorded_on")}
    recorded = out["groups"]
    ordered["groups"] = {grp.name: recorded[grp.name] for grp in g.GROUPS if grp.name in recorded}
    g.GOLDEN_FILE.write_text(json.dumps(ordered, indent=1) + "\n")
    print(f"wrote {g.GOLDEN_FILE}")


if __name__ == "__main__":
    raise SystemExit(main())
