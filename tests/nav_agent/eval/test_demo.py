"""`hro-demo` (the main job of `make demo`) end to end on one shipped house: it
starts the room reasoner service with its default backend on loopback, runs HRO over HTTP and
writes the summary, the chart and one GIF."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from PIL import Image

from nav_agent.eval.demo import main

HOUSE = (
    Path(__file__).resolve().parents[3]
    / "services/nav_agent/nav_agent/data/houses/procthor_houses_20_house_14.json"
)
STEPS = 80  # the 12-turn look around and some walking
# Two episodes of the house, so that one needs the reasoner's decisions (in house_100 both demo
# episodes see their target after the look around: 0 reasoner calls).
EPISODES = 2


@pytest.mark.slow
def test_demo_runs_end_to_end_on_one_house(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "demo"
    (out / "stale").mkdir(parents=True)  # the demo starts afresh
    args = ["--out", str(out), "--houses", str(HOUSE), "--max-steps", str(STEPS)]
    assert main([*args, "--episodes-per-house", str(EPISODES)]) == 0
    printed = capsys.readouterr().out
    assert "backend embedding" in printed and "demo finished" in printed
    assert not (out / "stale").exists()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["policy"] == "hro" and summary["episodes"] == EPISODES and summary["complete"]
    assert summary["backend"] == "embedding" and summary["model"] == "all-mpnet-base-v2"
    assert summary["skipped_episodes"] == []
    rows = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert len(rows) == EPISODES and all("house_14" in row["scene"] for row in rows)
    assert all(1 <= row["steps"] <= STEPS and not row["degraded"] for row in rows)
    # At least one episode succeeds after the reasoner decided where to go (over HTTP).
    decided = [row for row in rows if row["success"] and row["reasoner_calls"] >= 1]
    assert decided and decided[0]["failure"] == "success", [
        (r["episode_id"], r["failure"], r["steps"], r["reasoner_calls"]) for r in rows
    ]
    assert (out / "summary.md").read_text() in printed
    assert (out / "per_category.png").stat().st_size > 0
    (gif,) = sorted((out / "videos").glob("*.gif"))
    with Image.open(gif) as img:
        assert img.n_frames >= 2  # one frame per step
    assert (out / "reasoner.log").exists()
