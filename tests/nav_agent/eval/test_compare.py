"""hro-compare's paired table, several --houses sources, --set and --decision-rule."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import pytest

from nav_agent.eval.cli_args import UsageError, compare_parser, parse_overrides, validate
from nav_agent.eval.compare import paired_markdown, paired_rows
from nav_agent.eval.harness import agent_config, load_source
from nav_agent.eval.records import EpisodeRecord
from nav_agent.eval.run_spec import OutputSettings, RunSpec, SourceSettings

HOUSES = Path(__file__).resolve().parents[3] / "services/nav_agent/nav_agent/data/houses"


def record(ep: int, success: bool, spl: float, policy: str) -> EpisodeRecord:
    return EpisodeRecord(
        scene="s",
        episode_id=str(ep),
        target="bed",
        success=success,
        spl=spl,
        dts=0.0,
        steps=10,
        path_length=1.0,
        start_geodesic=1.0,
        reasoner_calls=0,
        degraded=False,
        failure="success" if success else "timeout",
        policy=policy,
    )


def test_paired_rows_for_every_pair_and_metric():
    recs = {
        "hro": [record(i, True, 0.8, "hro") for i in range(20)],
        "nearest": [record(i, i % 2 == 0, 0.5 if i % 2 == 0 else 0.0, "n") for i in range(20)],
        "object": [record(i, True, 0.8, "o") for i in range(10)],  # only half finished
    }
    rows = paired_rows(recs, ["hro", "nearest", "object", "random"])
    got = [(r.policy_a, r.policy_b, r.metric, r.n) for r in rows]
    assert got == [
        ("hro", "nearest", "sr", 20),
        ("hro", "nearest", "spl", 20),
        ("hro", "object", "sr", 10),
        ("hro", "object", "spl", 10),
        ("nearest", "object", "sr", 10),
        ("nearest", "object", "spl", 10),
    ]
    sr = rows[0]
    assert sr.mean == pytest.approx(0.5) and sr.lo > 0 and sr.excludes_zero
    table = paired_markdown(rows)
    assert "| hro | nearest | SR | 20 | +50.0 * |" in table
    assert "| hro | object | SPL | 10 | +0.0 | [+0.0, +0.0] |" in table


def args(*argv: str) -> argparse.Namespace:
    return compare_parser().parse_args([*argv, "--out", "/tmp/unused-r10-compare"])


@pytest.mark.parametrize(
    "policy", ["oracle-room", "oracle-objects", "oracle-beyond", "oracle-region-rooms"]
)
def test_oracle_room_on_gibson_is_a_usage_error(tmp_path, policy):
    maps = tmp_path / "m.pbz2"
    maps.write_bytes(b"")
    ns = args("--gibson-maps", str(maps), "--gibson-episodes", str(tmp_path))
    ns.policies = f"hro,{policy}"
    with pytest.raises(UsageError, match=f"{policy} needs ProcTHOR"):
        validate(ns)


def test_set_and_decision_rule_reach_the_agent_config():
    assert parse_overrides(["policy.affinity_weight=0.4", "frontiers.num_candidates=8"]) == {
        "policy.affinity_weight": 0.4,
        "frontiers.num_candidates": 8,
    }
    assert parse_overrides(["policy.decision_rule=ratio"]) == {"policy.decision_rule": "ratio"}
    with pytest.raises(UsageError, match=r"SECTION\.KEY=VALUE"):
        parse_overrides(["affinity_weight=0.4"])
    from nav_agent.eval.cli import spec_from_args

    spec = spec_from_args(
        args(
            "--houses",
            str(HOUSES),
            "--decision-rule",
            "prior",
            "--set",
            "frontiers.num_candidates=6",
        ),
        "hro",
    )
    cfg = agent_config(spec)
    assert cfg.policy.decision_rule == "prior" and cfg.frontiers.num_candidates == 6
    from nav_agent.config import ConfigError

    bad = spec_from_args(args("--houses", str(HOUSES), "--set", "policy.weight=1"), "hro")
    with pytest.raises(ConfigError, match="weight"):
        agent_config(bad)
    bad = spec_from_args(args("--houses", str(HOUSES), "--set", "nope.x=1"), "hro")
    with pytest.raises(ConfigError, match="unknown section"):
        agent_config(bad)


def test_several_house_sources_are_named_apart(tmp_path):
    a = HOUSES / "house_100.json"
    b = tmp_path / "other"
    b.mkdir()
    (b / "house_100.json").write_text(a.read_text())  # the same house name in two sources
    spec = RunSpec(
        policy="nearest",
        source=SourceSettings(houses=(a, b), episodes_per_house=1),
        outputs=OutputSettings(out_dir=tmp_path / "run", quiet=True),
    )
    scenes, episodes = load_source(spec)
    assert {name for name, _ in scenes} == {"houses-house_100.house_100", "other.house_100"}
    assert {e.scene for e in episodes} == {name for name, _ in scenes}
    ns = args("--houses", str(a), str(b))
    validate(ns)
    ns = args("--houses", str(a), str(tmp_path / "missing"))
    with pytest.raises(UsageError, match="missing"):
        validate(ns)


def one_episode(tmp_path: Path, policy: str) -> tuple[dict[str, Any], EpisodeRecord]:
    """`policy` through the harness on one shipped-house episode: the summary and its record."""
    from nav_agent.eval.harness import run_evaluation
    from nav_agent.eval.results_file import read_records

    spec = RunSpec(
        policy=policy,
        source=SourceSettings(
            houses=HOUSES / "house_100.json",
            episodes_per_house=1,
            max_episodes=1,
            min_geodesic_m=5.0,
        ),
        outputs=OutputSettings(out_dir=tmp_path / "run", quiet=True),
    )
    summary = run_evaluation(spec)
    (rec,) = read_records(tmp_path / "run" / "episodes.jsonl")
    return summary, rec


@pytest.mark.slow
@pytest.mark.parametrize("policy", ["oracle-room", "oracle-objects", "oracle-beyond"])
def test_oracle_room_runs_through_the_harness(tmp_path, policy):
    summary, rec = one_episode(tmp_path, policy)
    assert summary["backend"] == "oracle" and summary["episodes"] == 1
    assert rec.reasoner_calls > 0 and not rec.degraded


@pytest.mark.slow
def test_a_stage_oracle_runs_through_the_harness_with_the_real_service(tmp_path):
    """oracle-map-rooms (every stage oracle's query: cell_rooms, region_rooms, room_beyond):
    the truth from the house, M(target) and the door prior from the in-process reasoner."""
    summary, rec = one_episode(tmp_path, "oracle-map-rooms")
    assert summary["backend"] not in ("oracle", "none") and summary["episodes"] == 1
    assert rec.reasoner_calls > 0 and not rec.degraded


def test_comparison_rebuilt_from_finished_runs(tmp_path, capsys):
    from nav_agent.eval.compare import main
    from nav_agent.eval.results_file import ResultsWriter
    from nav_agent.eval.summary import summarise, write_summary

    for name, spl in (("hro_prior", 0.9), ("nearest", 0.6)):
        recs = [record(i, True, spl, name) for i in range(8)]
        with ResultsWriter(tmp_path / name / "episodes.jsonl") as w:
            for r in recs:
                w.append(r)
        summary = summarise(recs, policy=name, model="m", backend="b", semantic="gt")
        write_summary(tmp_path / name, summary)
    assert main([str(tmp_path), "hro_prior", "nearest"]) == 0
    table = (tmp_path / "comparison.md").read_text()
    assert "| hro_prior | nearest | SPL | 8 | +30.0 * |" in table
    doc = json.loads((tmp_path / "comparison.json").read_text())
    assert set(doc) == {"hro_prior", "nearest", "paired"}
    assert (tmp_path / "paired.png").stat().st_size > 0
    with pytest.raises(SystemExit):
        main([str(tmp_path), "hro_prior", "missing"])
