"""Tables of runs gathered from several folders (nav_agent.eval.run_tables): the records'
SR / SPL table, paired differences, kept-nearest counts, wall-time ratios and the plot."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from nav_agent.eval.records import EpisodeRecord
from nav_agent.eval.results_file import ResultsWriter
from nav_agent.eval.run_tables import (
    load_runs,
    paired_table,
    plot_paired_spl,
    same_path_as,
    sr_spl_table,
    timing_lines,
    timing_ratios,
)


def record(ep: int, success: bool, spl: float, steps: int = 10, wall_s: float = 1.0):
    return EpisodeRecord(
        scene="s",
        episode_id=str(ep),
        target="bed",
        success=success,
        spl=spl,
        dts=0.0,
        steps=steps,
        path_length=steps * 0.25,
        start_geodesic=1.0,
        reasoner_calls=0,
        degraded=False,
        failure="success" if success else "timeout",
        policy="p",
        wall_s=wall_s,
    )


def write(path: Path, records: list[EpisodeRecord]) -> Path:
    with ResultsWriter(path) as w:
        for r in records:
            w.append(r)
    return path


@pytest.fixture
def runs(tmp_path: Path):
    # on "dev" "new" succeeds everywhere (SPL 0.8), nearest on even episodes (SPL 0.5);
    # on "apache" only nearest ran
    write(tmp_path / "dev/new.jsonl", [record(i, True, 0.8) for i in range(20)])
    near = [record(i, i % 2 == 0, 0.5 if i % 2 == 0 else 0.0) for i in range(20)]
    write(tmp_path / "dev/nearest.jsonl", near)
    write(tmp_path / "apache/nearest.jsonl", near[:4])
    return load_runs(
        ("dev", "apache", "gibson"),
        ("new", "nearest"),
        lambda s, p: tmp_path / s / f"{p}.jsonl",
    )


def test_load_runs_keeps_the_runs_that_exist(runs):
    assert {s: sorted(per) for s, per in runs.items()} == {
        "dev": ["nearest", "new"],
        "apache": ["nearest"],
        "gibson": [],
    }
    assert len(runs["dev"]["new"]) == 20 and len(runs["apache"]["nearest"]) == 4


def test_sr_spl_table_by_policy_and_by_set(runs):
    lines, table = sr_spl_table(runs, ("new", "nearest"))
    assert lines == [
        "| policy | dev | apache | gibson |",
        "|---|---|---|---|",
        "| new | 100.0 / 80.0 (20) | - | - |",
        "| nearest | 50.0 / 25.0 (20) | 50.0 / 25.0 (4) | - |",
    ]
    assert table["dev"]["nearest"] == {"sr": 50.0, "spl": 25.0, "episodes": 20}
    assert "new" not in table["apache"] and "gibson" not in table  # no NaN rows
    by_set, same = sr_spl_table(runs, ("new", "nearest"), rows="set")
    assert by_set[0] == "| set | new | nearest |"
    assert by_set[3] == "| apache | - | 50.0 / 25.0 (4) |" and same == table


def test_paired_table_in_points_only_where_both_ran(runs):
    lines, paired = paired_table(runs, (("new", "nearest"), ("nearest", "new")))
    assert list(paired) == ["new - nearest / dev", "nearest - new / dev"]
    spl = paired["new - nearest / dev"]["spl"]
    assert spl["mean"] == pytest.approx(55.0) and spl["n"] == 20
    assert spl["low"] > 0 and spl["high"] <= 80.0
    assert paired["nearest - new / dev"]["sr"]["mean"] == pytest.approx(-50.0)
    assert lines[2].startswith("| new - nearest | dev | +50.0 [+")


def test_same_path_as_counts_episodes_with_nearests_steps_and_path(tmp_path: Path):
    base = [record(i, True, 0.5, steps=10 + i) for i in range(6)]
    other = [dataclasses.replace(r, steps=99) if i < 2 else r for i, r in enumerate(base)]
    write(tmp_path / "nearest.jsonl", base)
    write(tmp_path / "new.jsonl", other)
    runs = load_runs(("dev",), ("new", "nearest"), lambda s, p: tmp_path / f"{p}.jsonl")
    lines, same = same_path_as(runs, ("new", "missing"))
    assert same == {"new / dev": [4, 6]} and lines == ["- new / dev: 4 of 6"]


def test_timing_ratios_per_episode_and_per_step(tmp_path: Path):
    near = write(
        tmp_path / "a.jsonl", [record(i, True, 1.0, steps=10, wall_s=2.0) for i in range(2)]
    )
    slow = write(
        tmp_path / "b.jsonl", [record(i, True, 1.0, steps=5, wall_s=3.0) for i in range(2)]
    )
    paths = {"nearest": near, "new": slow, "absent": tmp_path / "none.jsonl"}
    wall = timing_ratios(paths, "nearest")
    assert list(wall) == ["nearest", "new"]
    assert wall["new"]["per_episode"] == pytest.approx(1.5)
    assert wall["new"]["per_step"] == pytest.approx(3.0)
    assert timing_lines(wall, "nearest")[1] == (
        "- new: 6.0 s, 10 steps; 1.50x nearest per episode, 3.00x per step"
    )
    assert timing_ratios({"new": slow}, "nearest") == {}


def test_plot_paired_spl_writes_a_png(runs, tmp_path: Path):
    _, paired = paired_table(runs, (("new", "nearest"),))
    path = tmp_path / "paired.png"
    plot_paired_spl(paired, ("new - nearest",), "new", path, xlabel="SPL difference")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
