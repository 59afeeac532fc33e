"""How often `hro-rooms` keeps the nearest ordering: per decision, the room values spread less
than `policy.beyond_spread_threshold` (`FrontierSelector.kept_nearest`).

    .venv/bin/python docs/results/2026-12-22-calibrated-call/count_kept_nearest.py \
        SET CALL [--max-episodes N]

SET is `dev` or `apache` (the held-out record's episode lists, as in run.sh), CALL `width` or
`calibrated`. Runs the episodes in one process as `hro-eval --workers 1` would (the harness's
worker context, the in-process reasoner), reads the selector's counters after each one, checks
each episode's record against the record's run (`runs/SET/...`, same SPL and steps) and
writes `kept_nearest/SET_CALL.json` next to this script.
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
from pathlib import Path

from nav_agent.eval.harness import OutputSettings, RunSpec, SourceSettings, WorkerContext
from nav_agent.eval.results_file import read_records

HERE = Path(__file__).resolve().parent
SHARED = HERE.parents[2] / ".." / "shared" / "data" / "houses"
SOURCES = {
    "dev": ((SHARED / "procthor-dev/val.jsonl.gz", SHARED / "procthor-dev/test.jsonl.gz"), 4),
    "apache": ((SHARED / "procthor-apache",), 6),
}
HELD_OUT = HERE.parent / "2026-12-22-heldout-navigation"  # its episode lists
RECORDED = {  # the runs whose episodes these must reproduce
    "calibrated": HERE / "runs/{set}/hro-rooms-calibrated/episodes.jsonl",
    "width": HERE.parent / "2026-12-22-rooms-policy/runs/{set}/hro-rooms/episodes.jsonl",
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("set", choices=sorted(SOURCES))
    parser.add_argument("call", choices=sorted(RECORDED))
    parser.add_argument("--max-episodes", type=int, default=None)
    args = parser.parse_args()
    houses, per_house = SOURCES[args.set]
    work = Path(tempfile.mkdtemp())  # the harness reads its episode list there: the record's
    shutil.copy(HELD_OUT / args.set / "episodes_spec.json", work / "episodes_spec.json")
    spec = RunSpec(
        outputs=OutputSettings(out_dir=work, quiet=True),
        policy="hro-rooms",
        source=SourceSettings(
            houses=houses,
            episodes_per_house=per_house,
            min_geodesic_m=4.0,
            max_episodes=args.max_episodes,
        ),
        agent_overrides={
            "policy.beyond_spread_threshold": 0.1,
            "policy.beyond_call": args.call,
        },
    )
    recorded = {r.key: r for r in read_records(Path(str(RECORDED[args.call]).format(set=args.set)))}
    ctx = WorkerContext(spec)
    rows, mismatched = [], []
    for key in list(ctx.episodes)[: args.max_episodes]:
        record = ctx.run_job(key)["record"]
        selector = ctx.agent.selector if ctx.agent is not None else None
        assert selector is not None
        rows.append(
            {
                "episode_id": record["episode_id"],
                "decisions": selector.calls,
                "kept_nearest": selector.kept_nearest,
            }
        )
        old = recorded.get(key)
        if old is None or (old.steps, round(old.spl, 6)) != (
            record["steps"],
            round(record["spl"], 6),
        ):
            mismatched.append(record["episode_id"])
    calls = sum(r["decisions"] for r in rows)
    kept = sum(r["kept_nearest"] for r in rows)
    out = {
        "set": args.set,
        "call": args.call,
        "episodes": len(rows),
        "reasoner_decisions": calls,
        "kept_nearest": kept,
        "share_kept": kept / calls if calls else None,
        "episodes_not_matching_the_record": mismatched,
        "per_episode": rows,
    }
    (HERE / "kept_nearest").mkdir(exist_ok=True)
    (HERE / "kept_nearest" / f"{args.set}_{args.call}.json").write_text(
        json.dumps(out, indent=1) + "\n"
    )
    print({k: v for k, v in out.items() if k != "per_episode"})


if __name__ == "__main__":
    main()
