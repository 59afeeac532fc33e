"""Choose HRO's decision rule, affinity weight a and candidate count n on a tuning set.

    python scripts/tune_policy.py --houses ../shared/data/houses/procthor-large \
        ../shared/data/houses/procthor-dev/train.jsonl.gz --episodes-per-house 1 \
        --min-geodesic 4 --max-episodes 40 --out runs/tune
    python scripts/tune_policy.py --room-prior --houses ...   # room prior (docs/EVALUATION.md)

One episode list is generated for the whole search (``OUT/episodes_spec.json``; with
``--max-episodes N``, N episodes evenly spaced over the generated list, so that every source
is sampled; ``--episodes-only`` writes that list and stops, e.g. to prepare a held-out
``hro-compare`` folder); every
configuration runs policy ``hro`` on it (``OUT/{rule}_a{a}_n{n}/``, resumable like
``hro-eval``), and ``nearest`` runs once as the reference. ``--search coordinate`` (default)
tries every rule at the first a and n, then every a with the best rule, then every n with the
best rule and a (``len(rules) + len(a) + len(n) - 2`` runs); ``--search grid`` runs all
combinations. The criterion is the mean SPL of hro over the episodes (ties: SR, then the
earlier configuration). Several processes can share the search: ``--rules R --no-report``
(one with, the others with ``--no-nearest``), then one call over all rules resumes the
finished runs and reports. ``OUT/tuning.json`` and ``OUT/tuning.md`` hold every run, its paired
SPL difference to nearest (95 % bootstrap interval) and the choice with the flags to report
with (``--decision-rule R --set policy.affinity_weight=A --set frontiers.num_candidates=N``).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from dataclasses import dataclass, replace
from itertools import product
from pathlib import Path
from typing import Any

import numpy as np

from nav_agent.eval.cli import shared_reasoner
from nav_agent.eval.cli_args import missing_path_message
from nav_agent.eval.compare import metric_by_episode
from nav_agent.eval.harness import EPISODES_SPEC, load_source, run_evaluation
from nav_agent.eval.paired import paired_difference
from nav_agent.eval.results_file import read_records
from nav_agent.eval.run_spec import (
    ExecutorSettings,
    OutputSettings,
    ReasonerSettings,
    RunSpec,
    SourceSettings,
)
from nav_agent.sim import load_episodes, save_episodes
from nav_agent.sim.procthor import house_files, read_house_file

RULES = ("paper", "prior", "ratio")


@dataclass(frozen=True)
class Config:
    rule: str
    a: float
    n: int

    @property
    def name(self) -> str:
        return f"{self.rule}_a{self.a:g}_n{self.n}"

    def overrides(self) -> dict[str, Any]:
        return {
            "policy.decision_rule": self.rule,
            "policy.affinity_weight": self.a,
            "frontiers.num_candidates": self.n,
        }

    def flags(self) -> str:
        return (
            f"--decision-rule {self.rule} --set policy.affinity_weight={self.a:g} "
            f"--set frontiers.num_candidates={self.n}"
        )


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--houses", type=Path, nargs="+", required=True)
    p.add_argument("--out", type=Path)
    p.add_argument("--episodes-per-house", type=int, default=1)
    p.add_argument("--min-geodesic", type=float, default=4.0)
    p.add_argument("--max-episodes", type=int, default=None)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--rules", default=",".join(RULES))
    p.add_argument("--weights", default="0.6,0.4,0.8", help="a values; the first is the start")
    p.add_argument("--candidates", default="4,8", help="n values; the first is the start")
    p.add_argument("--search", choices=("coordinate", "grid"), default="coordinate")
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--reasoner-url", default=None)
    p.add_argument("--backend", default=None)
    p.add_argument("--model", default=None)
    p.add_argument("--scoring", default=None)
    p.add_argument("--room-prior", action="store_true", help="print P_0 of the houses and exit")
    p.add_argument("--episodes-only", action="store_true", help="write the episode list, stop")
    p.add_argument(
        "--no-nearest", action="store_true", help="skip the nearest run (another process runs it)"
    )
    p.add_argument(
        "--no-report",
        action="store_true",
        help="run only; a later call over all rules (finished runs resume) writes the report",
    )
    args = p.parse_args(argv)
    if not args.room_prior and args.out is None:
        p.error("--out is required (except with --room-prior)")
    for path in args.houses:
        if not path.exists():
            p.error(missing_path_message("--houses", path))
    args.rule_list = [r.strip() for r in args.rules.split(",") if r.strip()]
    bad = [r for r in args.rule_list if r not in RULES]
    if bad or not args.rule_list:
        p.error(f"--rules: unknown {bad}; choose from {', '.join(RULES)}")
    try:
        args.a_list = [float(x) for x in args.weights.split(",")]
        args.n_list = [int(x) for x in args.candidates.split(",")]
    except ValueError as exc:
        p.error(f"--weights / --candidates: {exc}")
    if any(not 0 <= a <= 1 for a in args.a_list) or any(n < 1 for n in args.n_list):
        p.error("--weights must lie in [0, 1] and --candidates be >= 1")
    return args


def room_prior(paths: list[Path]) -> dict[str, float]:
    """Share of floor area per room type over the houses (shoelace area of floorPolygon)."""
    area: Counter[str] = Counter()
    for path in paths:
        for file in house_files(path):
            for _, house in read_house_file(file):
                for room in house.get("rooms", []):
                    pts = np.array([[q["x"], q["z"]] for q in room["floorPolygon"]], dtype=float)
                    x, z = pts[:, 0], pts[:, 1]
                    a = 0.5 * abs(float(np.dot(x, np.roll(z, 1)) - np.dot(z, np.roll(x, 1))))
                    area[str(room.get("roomType", "Room"))] += a
    total = sum(area.values())
    return {k: round(v / total, 3) for k, v in area.most_common()}


def evenly_spaced(items: list[Any], n: int | None) -> list[Any]:
    """n items at evenly spaced positions of the list (all when n is None or >= len)."""
    if n is None or n >= len(items):
        return list(items)
    idx = np.linspace(0, len(items) - 1, n).round().astype(int)
    return [items[i] for i in idx]


def base_spec(args: argparse.Namespace) -> RunSpec:
    houses = args.houses[0] if len(args.houses) == 1 else tuple(args.houses)
    settings = {k: getattr(args, k) for k in ("backend", "model", "scoring")}
    return RunSpec(
        policy="hro",
        source=SourceSettings(
            houses=houses,
            episodes_per_house=args.episodes_per_house,
            seed=args.seed,
            min_geodesic_m=args.min_geodesic,
        ),
        reasoner=ReasonerSettings(
            url=args.reasoner_url, settings={k: v for k, v in settings.items() if v}
        ),
        executor=ExecutorSettings(workers=args.workers),
        outputs=OutputSettings(out_dir=args.out, quiet=True),
    )


def run_one(base: RunSpec, policy: str, name: str, overrides: dict[str, Any]) -> dict[str, Any]:
    spec = replace(
        base,
        policy=policy,
        agent_overrides=overrides,
        outputs=replace(base.outputs, out_dir=base.out_dir / name),
        source=replace(base.source, episodes_file=base.out_dir / EPISODES_SPEC),
    )
    summary = run_evaluation(spec)
    print(f"{name}: SR {100 * summary['sr']:.1f} SPL {100 * summary['spl']:.1f}", flush=True)
    return summary


def score(out: Path, name: str) -> tuple[float, float]:
    recs = read_records(out / name / "episodes.jsonl")
    if not recs:
        return (0.0, 0.0)
    return (float(np.mean([r.spl for r in recs])), float(np.mean([r.success for r in recs])))


def search(base: RunSpec, args: argparse.Namespace) -> list[Config]:
    """Run the configurations of the search; returns them in the order run."""
    done: list[Config] = []

    def run(cfgs: list[Config]) -> Config:
        for c in cfgs:
            if c not in done:
                run_one(base, "hro", c.name, c.overrides())
                done.append(c)
        return max(cfgs, key=lambda c: (*score(base.out_dir, c.name), -cfgs.index(c)))

    a0, n0 = args.a_list[0], args.n_list[0]
    if args.search == "grid":
        run([Config(r, a, n) for r, a, n in product(args.rule_list, args.a_list, args.n_list)])
        return done
    best = run([Config(r, a0, n0) for r in args.rule_list])
    best = run([Config(best.rule, a, n0) for a in args.a_list])
    run([Config(best.rule, best.a, n) for n in args.n_list])
    return done


def report(out: Path, configs: list[Config], args: argparse.Namespace) -> dict[str, Any]:
    nearest = read_records(out / "nearest" / "episodes.jsonl")
    rows = []
    for c in configs:
        recs = read_records(out / c.name / "episodes.jsonl")
        spl, sr = score(out, c.name)
        d = paired_difference(
            "spl",
            metric_by_episode(recs, "spl"),
            metric_by_episode(nearest, "spl"),
            c.name,
            "nearest",
        )
        rows.append(
            {
                "config": c.__dict__,
                "name": c.name,
                "episodes": len(recs),
                "sr": sr,
                "spl": spl,
                "spl_vs_nearest": d.to_json(),
            }
        )
    best = max(rows, key=lambda r: (r["spl"], r["sr"], -rows.index(r)))
    n_spl, n_sr = score(out, "nearest")
    chosen = Config(**best["config"])
    doc = {
        "tuning_set": [str(p) for p in args.houses],
        "episodes": best["episodes"],
        "min_geodesic_m": args.min_geodesic,
        "search": args.search,
        "criterion": "mean SPL of hro (ties: SR, then the earlier configuration)",
        "nearest": {"sr": n_sr, "spl": n_spl},
        "runs": rows,
        "choice": {**chosen.__dict__, "flags": chosen.flags()},
    }
    (out / "tuning.json").write_text(json.dumps(doc, indent=2) + "\n")
    lines = [
        f"Tuning set: {', '.join(doc['tuning_set'])}; {doc['episodes']} episodes "
        f"(min geodesic {args.min_geodesic} m); search {args.search}; "
        f"criterion: {doc['criterion']}",
        "",
        f"nearest: SR {100 * n_sr:.1f} SPL {100 * n_spl:.1f}",
        "",
        "| rule | a | n | episodes | SR (%) | SPL (%) | SPL - nearest | 95 % interval |",
        "|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        c, d = r["config"], r["spl_vs_nearest"]
        lines.append(
            f"| {c['rule']} | {c['a']:g} | {c['n']} | {r['episodes']} | {100 * r['sr']:.1f} | "
            f"{100 * r['spl']:.1f} | {100 * d['mean']:+.1f} | "
            f"[{100 * d['lo']:+.1f}, {100 * d['hi']:+.1f}] |"
        )
    lines += ["", f"Choice: `{chosen.flags()}`"]
    (out / "tuning.md").write_text("\n".join(lines) + "\n")
    return doc


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if args.room_prior:
        print(json.dumps(room_prior(args.houses), indent=2))
        return 0
    base = base_spec(args)
    base.out_dir.mkdir(parents=True, exist_ok=True)
    stored = base.out_dir / EPISODES_SPEC
    if not stored.exists():
        _, episodes = load_source(replace(base, source=replace(base.source, max_episodes=None)))
        save_episodes(stored, evenly_spaced(episodes, args.max_episodes))
    if args.episodes_only:
        print(f"{len(load_episodes(stored))} episodes in {stored}")
        return 0
    (base.out_dir / "command.txt").write_text(" ".join(sys.argv) + "\n")  # for the record
    with shared_reasoner(base, needs_lm=True) as spec:
        if not args.no_nearest:
            run_one(spec, "nearest", "nearest", {})
        configs = search(spec, args)
    if args.no_report:
        return 0
    doc = report(base.out_dir, configs, args)
    print((base.out_dir / "tuning.md").read_text())
    print(f"choice: {doc['choice']['flags']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
