"""Per-category comparison of runs on the same episodes (open-vocabulary evaluation)."""

from __future__ import annotations

from pathlib import Path

import pytest

from nav_agent.categories import load_categories
from nav_agent.eval.category_report import (
    all_pairs,
    category_rows,
    common_keys,
    instance_rooms,
    paired_rows,
    per_category_markdown,
    target_room_check,
    write_sr_plot,
)
from nav_agent.eval.records import EpisodeRecord
from nav_agent.sim import load_houses

HOUSES = Path(__file__).resolve().parents[3] / "services/nav_agent/nav_agent/data/houses"


def rec(ep: str, target: str, success: bool, spl: float) -> EpisodeRecord:
    return EpisodeRecord(
        scene="h", episode_id=ep, target=target, success=success, spl=spl, dts=0.0, steps=1,
        path_length=1.0, start_geodesic=1.0, reasoner_calls=0, degraded=False,
        failure="success" if success else "timeout", collisions=0, stop_reason="",
        policy="p", wall_s=0.0,
    )  # fmt: skip


def test_rows_and_paired_differences_use_common_episodes_only():
    a = [rec("1", "sink", True, 0.8), rec("2", "sink", True, 0.6), rec("3", "book", False, 0.0)]
    b = [rec("1", "sink", False, 0.0), rec("2", "sink", True, 0.4), rec("3", "book", True, 0.5)]
    b.append(rec("4", "book", True, 1.0))  # only b ran it: left out
    runs = {"hro": a, "nearest": b}
    keys = common_keys(runs)
    assert len(keys) == 3
    rows = {r["category"]: r for r in category_rows(runs, keys)}
    assert rows["sink"]["n"] == 2 and rows["book"]["n"] == 1
    assert rows["sink"]["hro"] == {"sr": 1.0, "spl": pytest.approx(0.7)}
    assert rows["book"]["nearest"] == {"sr": 1.0, "spl": 0.5}
    paired = {(p["category"], p["metric"]): p for p in paired_rows(runs, "nearest", keys)}
    assert paired[("all", "sr")]["mean"] == pytest.approx(0.0) and paired[("all", "sr")]["n"] == 3
    assert paired[("sink", "sr")]["mean"] == pytest.approx(0.5)
    assert paired[("sink", "spl")]["mean"] == pytest.approx(0.5)
    assert paired[("book", "spl")]["mean"] == pytest.approx(-0.5)
    assert paired[("sink", "sr")]["lo"] <= 0.5 <= paired[("sink", "sr")]["hi"]
    pairs = {(p["policy_a"], p["policy_b"], p["metric"]): p for p in all_pairs(runs, keys)}
    assert set(pairs) == {("nearest", "hro", "sr"), ("nearest", "hro", "spl")}
    assert pairs[("nearest", "hro", "spl")]["mean"] == pytest.approx((-0.8 - 0.2 + 0.5) / 3)


def test_per_category_markdown_has_a_row_per_category():
    summaries = {
        "hro": {"per_category": {"sink": {"n": 2, "sr": 1.0, "spl": 0.7}}},
        "nearest": {"per_category": {"book": {"n": 1, "sr": 0.0, "spl": 0.0}}},
    }
    text = per_category_markdown(summaries)
    assert "| book | - | 0 / 0 (1) |" in text and "| sink | 100 / 70 (2) | - |" in text


def test_instance_rooms_and_target_room_check(tmp_path):
    scenes = load_houses(HOUSES)
    table = load_categories()
    fridge = table.target_index("refrigerator")
    with_fridge = [s for s in scenes if fridge in s.targets_present()]
    assert with_fridge
    rooms = [instance_rooms(s, fridge) for s in with_fridge]
    assert all(rooms) and all(r <= {"kitchen", "living room", "bedroom", "bathroom"} for r in rooms)
    assert instance_rooms(with_fridge[0], 10_000) == set()  # absent target
    sources = {"right": {"refrigerator": list(rooms[0])}, "wrong": {"refrigerator": ["office"]}}
    (row,) = target_room_check(with_fridge[:1], sources)
    assert row["houses"] == 1 and row["right"]["hit"] == 1.0 and row["wrong"]["hit"] == 0.0
    rows = [{"category": "sink", "n": 2, "a": {"sr": 0.5}, "b": {"sr": 1.0}}]
    write_sr_plot(rows, ["a", "b"], tmp_path / "sr.png")
    assert (tmp_path / "sr.png").stat().st_size > 0
