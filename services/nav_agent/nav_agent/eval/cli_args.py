"""Command-line flags of ``hro-eval`` and ``hro-compare`` and their validation."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from nav_agent.config import DECISION_RULES, POLICY_NAMES
from nav_agent.eval.run_spec import (
    DEFAULT_EPISODES_PER_HOUSE,
    DEFAULT_MAX_STEPS,
    DEFAULT_MIN_GEODESIC_M,
    DEFAULT_RESOLUTION,
)
from nav_agent.eval.targets import DEFAULT_EPISODES_PER_TARGET, TargetError, parse_targets
from nav_agent.policies import RULE_POLICIES, SERVICE_POLICIES, TRUTH_POLICIES

POLICIES = POLICY_NAMES  # config.PolicyName
DEFAULT_COMPARE_POLICIES = ("hro", "object", "rt", "nearest", "random")  # run anywhere
DEFAULT_SEED = 0
MAX_MIN_GEODESIC_M = 25.0  # leaves a 5 m band below the generator's 30 m upper bound


class UsageError(Exception):
    """A flag or an input path is wrong; the message names it."""


def _add_common(parser: argparse.ArgumentParser) -> None:
    src = parser.add_argument_group("episode source (one of)")
    src.add_argument(
        "--houses",
        type=Path,
        nargs="+",
        help="ProcTHOR house .json, JSON list, .jsonl.gz or folder (several: their houses "
        "together, named SOURCE.HOUSE)",
    )
    src.add_argument("--episodes-per-house", type=int, default=DEFAULT_EPISODES_PER_HOUSE)
    src.add_argument("--seed", type=int, default=DEFAULT_SEED, help="episode generator seed")
    src.add_argument(
        "--min-geodesic",
        type=float,
        default=DEFAULT_MIN_GEODESIC_M,
        help="generated episodes: shortest start-to-goal geodesic in metres",
    )
    src.add_argument("--gibson-maps", type=Path, help="SemExp {split}_info.pbz2 map file")
    src.add_argument(
        "--gibson-episodes", type=Path, help="folder holding content/{scene}_episodes.json.gz"
    )
    src.add_argument("--max-episodes", type=int, default=None, help="run at most N episodes")
    _add_open_vocabulary(parser, src)
    parser.add_argument(
        "--out", type=Path, required=True, help="output folder (resumed if it exists)"
    )
    reasoner = parser.add_mutually_exclusive_group()
    reasoner.add_argument("--reasoner-url", help="URL of a running room reasoner service")
    reasoner.add_argument(
        "--in-process-reasoner",
        action="store_true",
        help="load the LM in this process (the default when no URL is given)",
    )
    parser.add_argument(
        "--reasoner-api-key",
        default=None,
        help="API key of the reasoner service (default: $HRO_API_KEY), sent as X-API-Key",
    )
    parser.add_argument("--backend", default=None, help="reasoner backend when started here")
    parser.add_argument("--model", default=None, help="reasoner model when started here")
    parser.add_argument("--scoring", default=None, help="reasoner scoring mode when started here")
    parser.add_argument("--workers", type=int, default=1, help="episode worker processes")
    parser.add_argument(
        "--ray",
        nargs="?",
        const="local",
        default=None,
        metavar="ADDRESS",
        help="run episodes as Ray tasks (local Ray when no address is given)",
    )
    _add_run(parser)


def _add_run(parser: argparse.ArgumentParser) -> None:
    """Sensor, outputs and episode length."""
    parser.add_argument("--semantic", choices=("gt", "noisy"), default="gt")
    parser.add_argument("--video", action="store_true", help="write a GIF and an MP4 per episode")
    parser.add_argument(
        "--video-limit", type=int, default=None, metavar="N", help="videos for the first N only"
    )
    parser.add_argument(
        "--resolution",
        default=f"{DEFAULT_RESOLUTION[0]}x{DEFAULT_RESOLUTION[1]}",
        help="sensor WIDTHxHEIGHT",
    )
    parser.add_argument("--max-steps", type=int, default=DEFAULT_MAX_STEPS)
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    _add_agent(parser)


def _add_agent(parser: argparse.ArgumentParser) -> None:
    """The agent's decision rule and any other config override."""
    parser.add_argument(
        "--decision-rule",
        choices=DECISION_RULES,
        default=None,
        help=f"how {'/'.join(RULE_POLICIES)} score a frontier without objects "
        "(config policy.decision_rule; formulas in nav_agent.scoring)",
    )
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="agent config override, e.g. policy.affinity_weight=0.4 (VALUE as JSON); repeatable",
    )


def _add_open_vocabulary(parser: argparse.ArgumentParser, src: argparse._ArgumentGroup) -> None:
    """--targets and --episodes-per-target (eval/targets.py), --no-knowledge-base."""
    src.add_argument(
        "--targets",
        default=None,
        metavar="NAME,...|all",
        help="generated (ProcTHOR) episodes for these categories of the table instead of the "
        "six goals ('all': every category present); --episodes-per-target each per house",
    )
    src.add_argument(
        "--episodes-per-target",
        type=int,
        default=DEFAULT_EPISODES_PER_TARGET,
        help="with --targets: episodes per house and target present",
    )
    parser.add_argument(
        "--no-knowledge-base",
        action="store_true",
        help="reasoner started here: M(target) from the LM only, knowledge base off "
        "(a service at --reasoner-url: start it with --no-knowledge-base)",
    )


# The worked examples that end `--help` (the docs tests parse their command lines).
SHIPPED_HOUSES = "services/nav_agent/nav_agent/data/houses"
EVAL_EXAMPLE = f"""example: HRO on one seeded episode per shipped house, the LM loaded in-process:
  hro-eval --houses {SHIPPED_HOUSES} --episodes-per-house 1 --policy hro --out runs/hro-shipped
  (results: runs/hro-shipped/summary.md, episodes.jsonl; run it again to resume)"""
COMPARE_EXAMPLE = f"""example: HRO against nearest-frontier exploration on the same episodes:
  hro-compare --houses {SHIPPED_HOUSES} \\
    --episodes-per-house 1 --policies hro,nearest --out runs/first-compare
  (runs/first-compare/comparison.md: SR/SPL per policy and the paired differences)"""


def eval_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hro-eval",
        description="Run one navigation policy over ObjectNav episodes.",
        epilog=EVAL_EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _add_common(parser)
    parser.add_argument(
        "--policy",
        choices=POLICIES,
        default="hro",
        help="frontier-selection policy (nav_agent.policies): hro scores the objects near a "
        "frontier, hro-rooms the room beyond it (room graph + /room-adjacency; "
        "--set policy.beyond_spread_threshold=T), oracle-room / oracle-objects / "
        "oracle-beyond the true rooms, oracle-region-rooms / oracle-openings / "
        "oracle-map-rooms hro-rooms with one more stage told the truth, oracle-segmentation "
        "hro-rooms on the true rooms of the map only (ProcTHOR only)",
    )
    return parser


def compare_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hro-compare",
        description="Run several policies on the same episodes.",
        epilog=COMPARE_EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _add_common(parser)
    parser.add_argument(
        "--policies",
        default=",".join(DEFAULT_COMPARE_POLICIES),
        help=f"comma-separated list of {', '.join(POLICIES)} "
        f"({'/'.join(TRUTH_POLICIES)}: ProcTHOR only)",
    )
    return parser


def missing_path_message(flag: str, path: Path) -> str:
    """The error for an input path that does not exist: which flag to set, and for a path
    into the shared data set (outside the repository) where that data is expected."""
    message = f"{flag}: {path} does not exist; set {flag} to an existing file or folder"
    if "shared" in path.parts:
        message += " (the shared data set is not part of the repository: ../shared/data by default)"
    return message


def parse_resolution(text: str) -> tuple[int, int]:
    try:
        width, height = (int(part) for part in text.lower().split("x"))
    except ValueError as exc:
        raise UsageError(f"--resolution must look like 160x120, got {text!r}") from exc
    if not (16 <= width <= 4096 and 16 <= height <= 4096):
        raise UsageError(f"--resolution {text!r} is outside 16..4096 pixels per side")
    return width, height


def parse_policies(text: str) -> list[str]:
    names = [p.strip() for p in text.split(",") if p.strip()]
    bad = [p for p in names if p not in POLICIES]
    if bad or not names:
        raise UsageError(f"--policies: unknown {bad or text!r}; choose from {', '.join(POLICIES)}")
    return names


def parse_overrides(items: list[str]) -> dict[str, Any]:
    """`--set SECTION.KEY=VALUE` items -> {"section.key": value}; VALUE is JSON (a bare word
    is taken as a string). The agent config validates the keys and types."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        section, dot, field = key.strip().partition(".")
        if not sep or not dot or not section or not field:
            raise UsageError(f"--set {item!r}: expected SECTION.KEY=VALUE")
        try:
            value = json.loads(text)
        except json.JSONDecodeError:
            value = text
        out[f"{section}.{field}"] = value
    return out


def validate(args: argparse.Namespace) -> None:
    """Check the flag combination and that input paths exist; raise UsageError naming the flag."""
    has_houses = args.houses is not None
    has_gibson = args.gibson_maps is not None or args.gibson_episodes is not None
    if has_houses == has_gibson:
        raise UsageError("give either --houses PATH or --gibson-maps FILE --gibson-episodes DIR")
    if has_gibson and (args.gibson_maps is None or args.gibson_episodes is None):
        raise UsageError("--gibson-maps and --gibson-episodes go together")
    for flag, path in (
        *(("--houses", p) for p in (args.houses or [])),
        ("--gibson-maps", args.gibson_maps),
        ("--gibson-episodes", args.gibson_episodes),
    ):
        if path is not None and not path.exists():
            raise UsageError(missing_path_message(flag, path))
    for flag, value, low in (
        ("--workers", args.workers, 1),
        ("--episodes-per-house", args.episodes_per_house, 1),
        ("--episodes-per-target", args.episodes_per_target, 1),
        ("--max-steps", args.max_steps, 1),
    ):
        if value < low:
            raise UsageError(f"{flag} must be >= {low}, got {value}")
    if not DEFAULT_MIN_GEODESIC_M <= args.min_geodesic <= MAX_MIN_GEODESIC_M:
        raise UsageError(
            f"--min-geodesic must lie in [{DEFAULT_MIN_GEODESIC_M}, {MAX_MIN_GEODESIC_M}] m, "
            f"got {args.min_geodesic}"
        )
    if args.max_episodes is not None and args.max_episodes < 1:
        raise UsageError(f"--max-episodes must be >= 1, got {args.max_episodes}")
    if args.out.exists() and not args.out.is_dir():
        raise UsageError(f"--out: {args.out} exists and is not a folder")
    parse_resolution(args.resolution)
    if args.targets is not None:
        if has_gibson:
            raise UsageError("--targets needs --houses (Gibson episodes come from their files)")
        try:
            parse_targets(args.targets)
        except TargetError as exc:
            raise UsageError(str(exc)) from exc
    if args.no_knowledge_base and args.reasoner_url is not None:
        raise UsageError(
            "--no-knowledge-base applies to a reasoner started here; start the service at "
            "--reasoner-url with `hro-reasoner serve --no-knowledge-base` instead"
        )
    parse_overrides(args.set)
    lm_policies = set(SERVICE_POLICIES)
    wanted = {getattr(args, "policy", None), *str(getattr(args, "policies", "")).split(",")}
    oracles = sorted(str(p) for p in wanted & set(TRUTH_POLICIES))
    if oracles and has_gibson:
        raise UsageError(
            f"policy {oracles[0]} needs ProcTHOR room polygons (--houses); Gibson maps have none"
        )
    remote_ray = args.ray is not None and args.ray != "local"
    if remote_ray and args.reasoner_url is None and wanted & lm_policies:
        raise UsageError(
            "--ray ADDRESS runs episodes on other machines: give --reasoner-url of a reasoner "
            "they can reach (a loopback service started here would not be)"
        )
