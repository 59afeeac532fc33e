"""Generate reproducible ObjectNav episodes.

    python -m nav_agent.sim.make_episodes procthor HOUSES OUT.json.gz [--per-goal N] [--seed S]
    python -m nav_agent.sim.make_episodes gibson MAPS.pbz2 OUT_DIR [--per-goal N] [--seed S]

Rejected starts (goal reachable only through a wall; a pocket the agent cannot drive out of,
see `episodes.GenerationReport`) are counted and printed. The ProcTHOR form writes one episode
file; the Gibson form writes SemExp-format files
``OUT_DIR/content/{scene}_episodes.json.gz`` that ``load_gibson(MAPS, OUT_DIR)`` reads back.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .episodes import (
    GenerationReport,
    generate_episodes,
    save_episodes,
    select_per_scene,
    write_gibson_episodes,
)
from .errors import SceneError
from .procthor import load_houses

DEFAULT_PER_GOAL = 2
DEFAULT_SEED = 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("source", choices=["procthor", "gibson"])
    parser.add_argument("input", type=Path, help="house file/folder, or a SemExp maps .pbz2")
    parser.add_argument("out", type=Path, help="episode file (procthor) or folder (gibson)")
    parser.add_argument("--per-goal", type=int, default=DEFAULT_PER_GOAL)
    parser.add_argument("--seed", type=int, default=DEFAULT_SEED)
    parser.add_argument(
        "--min-geodesic", type=float, default=1.0, help="shortest start-to-goal geodesic (m)"
    )
    parser.add_argument(
        "--per-scene", type=int, default=None, help="keep at most N episodes per scene"
    )
    args = parser.parse_args(argv)
    if args.per_goal < 1:
        parser.error("--per-goal must be at least 1")
    report = GenerationReport()
    try:
        if args.source == "procthor":
            episodes = generate_episodes(
                load_houses(args.input),
                args.per_goal,
                args.seed,
                min_geodesic_m=args.min_geodesic,
                report=report,
            )
            if args.per_scene is not None:
                episodes = select_per_scene(episodes, args.per_scene, args.seed)
            save_episodes(args.out, episodes)
            print(f"{args.out}: {len(episodes)} episodes")
        else:
            files = write_gibson_episodes(
                args.input,
                args.out,
                args.per_goal,
                args.seed,
                args.per_scene,
                args.min_geodesic,
                report,
            )
            print(f"{args.out}: {len(files)} episode files")
        print(
            f"rejected: {report.through_wall_cells} start cells whose goal is reachable only "
            f"through a wall ({report.candidate_cells} candidate cells kept); "
            f"{report.no_drive_out} of {report.drawn} drawn starts the agent cannot drive out of"
        )
    except (SceneError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
