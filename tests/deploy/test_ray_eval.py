"""End to end: `hro-eval --ray` runs give the same episode records as the serial runner.

Three tiny HRO episodes talk to the reasoner on Ray Serve (fake deterministic LM), once in this
process and once as Ray tasks; their records must match field for field (except wall time).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from nav_agent.eval import harness

pytest.importorskip("ray", reason="Ray (the [ray] extra) is not installed")

pytestmark = [pytest.mark.ray, pytest.mark.slow]

HOUSE = (
    Path(harness.__file__).resolve().parents[1]
    / "data"
    / "houses"
    / "procthor_houses_20_house_18.json"
)
# Three short episodes keep this test to seconds on a 2-core machine.
EPISODES = 3
MAX_STEPS = 80
TIMING_FIELDS = {"wall_s"}


def _records(out: Path) -> dict[str, dict[str, Any]]:
    rows = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    return {r["episode_id"]: {k: v for k, v in r.items() if k not in TIMING_FIELDS} for r in rows}


def test_ray_run_matches_serial_run(tmp_path: Path, served: str) -> None:
    if not HOUSE.exists():
        pytest.skip(f"{HOUSE} is not shipped")
    common: dict[str, Any] = {
        "policy": "hro",
        "source": harness.SourceSettings(
            houses=HOUSE, episodes_per_house=EPISODES, max_episodes=EPISODES, max_steps=MAX_STEPS
        ),
        "reasoner": harness.ReasonerSettings(url=served),
    }
    serial = harness.run_evaluation(
        harness.RunSpec(outputs=harness.OutputSettings(tmp_path / "serial", quiet=True), **common)
    )
    on_ray = harness.run_evaluation(
        harness.RunSpec(
            outputs=harness.OutputSettings(tmp_path / "ray", quiet=True),
            executor=harness.ExecutorSettings(ray_address="local"),
            **common,
        )
    )
    assert serial["episodes"] == on_ray["episodes"] == EPISODES
    expected, got = _records(tmp_path / "serial"), _records(tmp_path / "ray")
    assert got == expected
    # At least one episode used the (remote, replicated) reasoner's answers.
    assert any(r["reasoner_calls"] > 0 for r in got.values()), got
    assert (serial["sr"], serial["spl"]) == (on_ray["sr"], on_ray["spl"])
