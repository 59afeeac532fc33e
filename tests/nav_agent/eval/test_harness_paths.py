"""The harness paths the other tests do not take: `--semantic noisy`, `--video`, Gibson maps
(../shared/data/gibson), and the real packaged LM in-process against the harness-started
local service with 2 workers."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from PIL import Image

from nav_agent.eval.cli import eval_main
from nav_agent.eval.harness import NOISY_SEMANTIC_RATES
from nav_agent.eval.results_file import read_records
from nav_agent.perception.noisy_detector import NoisyDetector

HOUSES = Path(__file__).resolve().parents[3] / "services/nav_agent/nav_agent/data/houses"
SHARED = Path(
    os.environ.get("HRO_SHARED_DATA") or Path(__file__).resolve().parents[3] / ".." / "shared/data"
)
ONE = ["--episodes-per-house", "1", "--max-episodes", "1", "--quiet"]


def records(out: Path) -> list[dict]:
    rows = [r.to_json() for r in read_records(out / "episodes.jsonl")]
    for row in rows:
        row.pop("wall_s")
    return rows


def test_noisy_semantic_and_video_through_the_cli(tmp_path, monkeypatch):
    """`--semantic noisy` puts the noisy detector (the documented rates) between the sensor
    and the map of every step; `--video` writes one GIF frame per step."""
    calls = {"n": 0}
    real = NoisyDetector.__call__

    def counting(self, semantic, depth=None):
        calls["n"] += 1
        assert (self.config.drop_rate, self.config.confuse_rate, self.config.invent_rate) == (
            NOISY_SEMANTIC_RATES["drop_rate"],
            NOISY_SEMANTIC_RATES["confuse_rate"],
            NOISY_SEMANTIC_RATES["invent_rate"],
        )
        return real(self, semantic, depth)

    monkeypatch.setattr(NoisyDetector, "__call__", counting)
    base = ["--houses", str(HOUSES / "house_100.json"), *ONE, "--policy", "nearest"]
    base += ["--max-steps", "20"]
    assert eval_main([*base, "--out", str(tmp_path / "gt")]) == 0
    assert calls["n"] == 0  # ground truth: no detector
    out = tmp_path / "noisy"
    assert eval_main([*base, "--semantic", "noisy", "--video", "--out", str(out)]) == 0
    (row,) = records(out)
    assert calls["n"] == row["steps"]  # one noisy frame per observation acted on
    summary = json.loads((out / "summary.json").read_text())
    assert summary["semantic"] == "noisy" and summary["episodes"] == 1
    (gif,) = sorted((out / "videos").glob("*.gif"))
    assert "house_100" in gif.name
    with Image.open(gif) as img:
        assert img.n_frames >= row["steps"]
    assert not (tmp_path / "gt" / "videos").exists()


def test_gibson_maps_through_the_cli(tmp_path):
    maps = SHARED / "gibson" / "train_info.pbz2"
    if not maps.exists():
        pytest.skip(f"shared data not present: {maps} (set HRO_SHARED_DATA to .../shared/data)")
    from nav_agent.sim.episodes import generate_episodes, save_episodes
    from nav_agent.sim.gibson import load_gibson_maps

    scenes = [s for s in load_gibson_maps(maps) if s.name == "Allensville"]
    episodes = generate_episodes(scenes, 1, 0)[:1]
    folder = tmp_path / "episodes"
    save_episodes(folder / "content" / "Allensville_episodes.json.gz", episodes)
    out = tmp_path / "run"
    argv = ["--gibson-maps", str(maps), "--gibson-episodes", str(folder), "--policy", "nearest"]
    assert eval_main([*argv, "--max-steps", "30", "--quiet", "--out", str(out)]) == 0
    (row,) = records(out)
    assert row["scene"].startswith("Allensville") and row["episode_id"] == episodes[0].episode_id
    assert row["target"] == episodes[0].goal_name and 1 <= row["steps"] <= 30
    assert json.loads((out / "summary.json").read_text())["episodes"] == 1


@pytest.mark.slow
def test_real_lm_in_process_and_through_the_local_service_give_equal_results(tmp_path):
    """HRO with the packaged SmolLM2: loaded in this process (1 worker) and behind the
    loopback service the harness starts for 2 workers; the same records."""
    argv = ["--houses", str(HOUSES / "procthor_houses_20_house_18.json"), "--policy", "hro"]
    argv += ["--episodes-per-house", "2", "--max-steps", "60", "--quiet"]
    assert eval_main([*argv, "--backend", "packaged", "--out", str(tmp_path / "w1")]) == 0
    w2 = tmp_path / "w2"
    assert eval_main([*argv, "--backend", "packaged", "--workers", "2", "--out", str(w2)]) == 0
    # workers finish in any order: compare the records episode by episode
    one, two = (sorted(records(d), key=lambda r: r["episode_id"]) for d in (tmp_path / "w1", w2))
    assert len(one) == 2 and one == two  # steps, path length, calls, outcome: all equal
    assert sum(r["reasoner_calls"] for r in one) >= 1 and not any(r["degraded"] for r in one)
    assert (w2 / "reasoner.log").exists()  # the harness started the service
    for out in (tmp_path / "w1", w2):
        summary = json.loads((out / "summary.json").read_text())
        assert summary["backend"] == "packaged" and summary["model"] == "SmolLM2-135M-Instruct"
