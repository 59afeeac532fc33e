"""``hro-eval`` and ``hro-compare``: the evaluation entry points."""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import sys
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

from nav_agent.config import ConfigError
from nav_agent.eval.cli_args import (
    UsageError,
    compare_parser,
    eval_parser,
    parse_overrides,
    parse_policies,
    parse_resolution,
    validate,
)
from nav_agent.eval.compare import write_comparison
from nav_agent.eval.harness import (
    API_KEY_ENV,
    EPISODES_SPEC,
    agent_config,
    load_source,
    run_evaluation,
)
from nav_agent.eval.local_service import LocalReasonerService
from nav_agent.eval.run_settings import RunSettingsMismatch
from nav_agent.eval.run_spec import (
    ExecutorSettings,
    OutputSettings,
    ReasonerSettings,
    RunSpec,
    SensorSettings,
    SourceSettings,
)
from nav_agent.eval.targets import parse_targets
from nav_agent.policies import SERVICE_POLICIES
from nav_agent.sim import SceneError

log = logging.getLogger("hro-eval")


def spec_from_args(args: argparse.Namespace, policy: str) -> RunSpec:
    width, height = parse_resolution(args.resolution)
    settings = {k: getattr(args, k) for k in ("backend", "model", "scoring")}
    if args.no_knowledge_base:
        settings["knowledge_base"] = False
    houses = args.houses
    if houses is not None:
        houses = houses[0] if len(houses) == 1 else tuple(houses)
    overrides = parse_overrides(getattr(args, "set", []) or [])
    if getattr(args, "decision_rule", None) is not None:
        overrides["policy.decision_rule"] = args.decision_rule
    return RunSpec(
        policy=policy,
        agent_overrides=overrides,
        source=SourceSettings(
            houses=houses,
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
        yield replace(spec, reasoner=replace(spec.reasoner, url=url, local_service=True))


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
        for policy in policies:  # a bad --set or --decision-rule fails before any episode
            agent_config(replace(base, policy=policy))
        needs_lm = any(p in SERVICE_POLICIES for p in policies)
        with shared_reasoner(base, needs_lm) as base:
            if not compare:
                summary = run_evaluation(base)
                _print_summary(summary, base.out_dir)
                return 0
            return run_compare(base, policies)
    except (UsageError, ConfigError) as exc:
        parser.error(str(exc))
    except (SceneError, RunSettingsMismatch) as exc:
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
    by_category = base.source.targets is not None  # open vocabulary: one row per category
    print(write_comparison(base.out_dir, summaries, base.sensor.semantic, by_category))
    return 0


def eval_main(argv: list[str] | None = None) -> int:
    return _run_main(argv, compare=False)


def compare_main(argv: list[str] | None = None) -> int:
    return _run_main(argv, compare=True)


if __name__ == "__main__":
    sys.exit(eval_main())
