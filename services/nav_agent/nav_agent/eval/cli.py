"""``hro-eval`` and ``hro-compare``: the evaluation entry points."""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import os
import sys
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

from nav_agent.eval.category_report import per_category_markdown
from nav_agent.eval.cli_args import (
    UsageError,
    compare_parser,
    eval_parser,
    parse_policies,
    parse_resolution,
    validate,
)
from nav_agent.eval.harness import API_KEY_ENV, EPISODES_SPEC, load_source, run_evaluation
from nav_agent.eval.local_service import LocalReasonerService
from nav_agent.eval.run_spec import (
    ExecutorSettings,
    OutputSettings,
    ReasonerSettings,
    RunSpec,
    SensorSettings,
    SourceSettings,
)
from nav_agent.eval.summary import plot_per_category
from nav_agent.eval.targets import parse_targets
from nav_agent.policies import LM_POLICIES
from nav_agent.sim import SceneError

log = logging.getLogger("hro-eval")


def spec_from_args(args: argparse.Namespace, policy: str) -> RunSpec:
    width, height = parse_resolution(args.resolution)
    settings = {k: getattr(args, k) for k in ("backend", "model", "scoring")}
    if args.no_knowledge_base:
        settings["knowledge_base"] = False
    return RunSpec(
        policy=policy,
        source=SourceSettings(
            houses=args.houses,
            episodes_per_house=args.episodes_per_house,
            seed=args.seed,
            min_geodesic_m=args.min_geodesic,
            gibson_maps=args.gibson_maps,
            gibson_episodes=args.gibson_episodes,
            max_episodes=args.max_episodes,
            max_steps=args.max_steps,
            targets=parse_targets(args.targets),
            episodes_per_target=args.episodes_per_target,
        ),
        reasoner=ReasonerSettings(
            url=args.reasoner_url,
            api_key=args.reasoner_api_key or os.environ.get(API_KEY_ENV) or None,
            settings={k: v for k, v in settings.items() if v is not None},
        ),
        executor=ExecutorSettings(workers=args.workers, ray_address=args.ray),
        sensor=SensorSettings(semantic=args.semantic, width=width, height=height),
        outputs=OutputSettings(
            out_dir=args.out, video=args.video, video_limit=args.video_limit, quiet=args.quiet
        ),
    )


@contextlib.contextmanager
def shared_reasoner(spec: RunSpec, needs_lm: bool) -> Iterator[RunSpec]:
    """Several processes share one reasoner: start a loopback service unless given a URL."""
    parallel = spec.executor.workers > 1 or spec.executor.ray_address is not None
    if not needs_lm or spec.reasoner.url is not None or not parallel:
        yield spec
        return
    extra: list[str] = []
    for key, value in spec.reasoner.settings.items():
        flag = key.replace("_", "-")
        if isinstance(value, bool):  # a switch: only "off" has a flag (--no-knowledge-base)
            extra += [] if value else [f"--no-{flag}"]
        else:
            extra += [f"--{flag}", str(value)]
    with LocalReasonerService(spec.out_dir / "reasoner.log", extra) as url:
        log.info("started a local reasoner at %s for %d workers", url, spec.executor.workers)
        yield replace(spec, reasoner=replace(spec.reasoner, url=url))


def _print_summary(summary: dict[str, Any], out_dir: Path) -> None:
    print((out_dir / "summary.md").read_text())
    print(f"results: {out_dir / 'episodes.jsonl'}  summary: {out_dir / 'summary.json'}")


def _run_main(argv: list[str] | None, compare: bool) -> int:
    parser = compare_parser() if compare else eval_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    logging.getLogger("httpx").setLevel(logging.WARNING)  # one line per request otherwise
    try:
        validate(args)
        policies = parse_policies(args.policies) if compare else [args.policy]
        base = spec_from_args(args, policies[0])
        needs_lm = any(p in LM_POLICIES for p in policies)
        with shared_reasoner(base, needs_lm) as base:
            if not compare:
                summary = run_evaluation(base)
                _print_summary(summary, base.out_dir)
                return 0
            return run_compare(base, policies)
    except UsageError as exc:
        parser.error(str(exc))
    except SceneError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted: finished episodes are kept; run again to resume", file=sys.stderr)
        return 130
    return 0


def run_compare(base: RunSpec, policies: list[str]) -> int:
    """Every policy on the same episode list; writes comparison.{json,md} and a bar chart."""
    base.out_dir.mkdir(parents=True, exist_ok=True)
    # One episode list for all policies: ProcTHOR lists are generated once, here (Gibson
    # episodes come from their files and need nothing).
    if base.source.houses is not None:
        load_source(replace(base, source=replace(base.source, max_episodes=None)))
    shared = base.out_dir / EPISODES_SPEC
    summaries: dict[str, dict[str, Any]] = {}
    for policy in policies:
        spec = replace(
            base,
            policy=policy,
            outputs=replace(base.outputs, out_dir=base.out_dir / policy),
            source=replace(base.source, episodes_file=shared if shared.exists() else None),
        )
        print(f"== policy {policy}")
        summaries[policy] = run_evaluation(spec)
    (base.out_dir / "comparison.json").write_text(json.dumps(summaries, indent=2) + "\n")
    table = comparison_markdown(summaries, semantic=base.sensor.semantic)
    if base.source.targets is not None:  # open vocabulary: one row per category found
        table += "\nPer category:\n\n" + per_category_markdown(summaries)
    (base.out_dir / "comparison.md").write_text(table)
    plot_per_category(summaries, base.out_dir / "per_category.png")
    print(table)
    return 0


def comparison_markdown(summaries: dict[str, dict[str, Any]], semantic: str) -> str:
    cats = sorted({c for s in summaries.values() for c in s["per_category"]})
    lm = next(
        (f"{s['model']} ({s['backend']})" for s in summaries.values() if s["backend"] != "none"),
        "none",
    )
    source = "ground truth" if semantic == "gt" else "noisy detector"
    lines = [
        f"LM: {lm}; semantic labels: {source}",
        "",
        "| policy | episodes | SR (%) | SPL (%) | DTS (m) | "
        + " | ".join(f"{c} SR/SPL" for c in cats)
        + " |",
        "|---|---:|---:|---:|---:|" + "---:|" * len(cats),
    ]
    for policy, s in summaries.items():
        cells = []
        for c in cats:
            row = s["per_category"].get(c)
            cells.append(
                f"{100 * row['sr']:.0f}/{100 * row['spl']:.0f} (n={row['n']})" if row else "-"
            )
        lines.append(
            f"| {policy} | {s['episodes']} | {100 * s['sr']:.1f} | {100 * s['spl']:.1f} | "
            f"{s['dts']:.2f} | " + " | ".join(cells) + " |"
        )
    return "\n".join(lines) + "\n"


def eval_main(argv: list[str] | None = None) -> int:
    return _run_main(argv, compare=False)


def compare_main(argv: list[str] | None = None) -> int:
    return _run_main(argv, compare=True)


if __name__ == "__main__":
    sys.exit(eval_main())
