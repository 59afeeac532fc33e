"""`hro-demo` (the main job of `make demo`) end to end on the smallest shipped house: it
starts the room reasoner service with its default backend on loopback, runs HRO over HTTP and
writes the summary, the chart and one GIF."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from PIL import Image

from nav_agent.eval.demo import main

HOUSE = (
    Path(__file__).resolve().parents[3] / "services/nav_agent/nav_agent/data/houses/house_100.json"
)
STEPS = 40  # the 12-turn look around and some walking


@pytest.mark.slow
def test_demo_runs_end_to_end_on_one_house(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "demo"
    (out / "stale").mkdir(parents=True)  # the demo starts afresh
    assert main(["--out", str(out), "--houses", str(HOUSE), "--max-steps", str(STEPS)]) == 0
    printed = capsys.readouterr().out
    assert "backend embedding" in printed and "demo finished" in printed
    assert not (out / "stale").exists()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["policy"] == "hro" and summary["episodes"] == 1 and summary["complete"]
    assert summary["backend"] == "embedding" and summary["model"] == "all-mpnet-base-v2"
    assert summary["skipped_episodes"] == []
    (row,) = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert "house_100" in row["scene"]
    # (this house's one demo episode sees its target after the look around: no LM decision
    # is needed, so `reasoner_calls` may be 0; the service's /info above shows the LM)
    assert 1 <= row["steps"] <= STEPS and not row["degraded"]
    assert row["failure"] in {"success", "timeout", "wrong_stop", "collision_stuck"}
    assert (out / "summary.md").read_text() in printed
    assert (out / "per_category.png").stat().st_size > 0
    (gif,) = sorted((out / "videos").glob("*.gif"))
    with Image.open(gif) as img:
        assert img.n_frames >= 2  # one frame per step
    assert (out / "reasoner.log").exists()
