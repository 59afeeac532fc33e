"""scripts/tune_policy.py: the search order, the choice and its report (episodes faked)."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

from nav_agent.eval.records import EpisodeRecord
from nav_agent.eval.results_file import ResultsWriter

REPO = Path(__file__).resolve().parents[3]
HOUSES = REPO / "services/nav_agent/nav_agent/data/houses"


@pytest.fixture(scope="module")
def tune():
    spec = importlib.util.spec_from_file_location("tune_policy", REPO / "scripts/tune_policy.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["tune_policy"] = module
    spec.loader.exec_module(module)
    return module


# fake SPL per configuration: ratio beats prior beats paper; a = 0.4 best; n = 8 best
FAKE_SPL = {"paper": 0.5, "prior": 0.6, "ratio": 0.7}


def fake_run(base, policy, name, overrides):
    if policy == "nearest":
        spl = 0.55
    else:
        spl = FAKE_SPL[overrides["policy.decision_rule"]]
        spl += 0.05 if overrides["policy.affinity_weight"] == 0.4 else 0.0
        spl += 0.02 if overrides["frontiers.num_candidates"] == 8 else 0.0
    out = base.out_dir / name
    out.mkdir(parents=True, exist_ok=True)
    with ResultsWriter(out / "episodes.jsonl") as w:
        for i in range(6):
            w.append(
                EpisodeRecord(
                    "s",
                    str(i),
                    "bed",
                    True,
                    spl,
                    0.0,
                    10,
                    1.0,
                    1.0,
                    0,
                    False,
                    "success",
                    policy=policy,
                )
            )
    return {"sr": 1.0, "spl": spl}


def test_coordinate_search_and_choice(tune, tmp_path, monkeypatch):
    monkeypatch.setattr(tune, "run_one", fake_run)
    monkeypatch.setattr(tune, "load_source", lambda spec: ({}, []))
    out = tmp_path / "tune"
    assert (
        tune.main(
            [
                "--houses",
                str(HOUSES),
                "--out",
                str(out),
                "--weights",
                "0.6,0.4,0.8",
                "--candidates",
                "4,8",
            ]
        )
        == 0
    )
    doc = json.loads((out / "tuning.json").read_text())
    names = [r["name"] for r in doc["runs"]]
    assert names == [
        "paper_a0.6_n4",
        "prior_a0.6_n4",
        "ratio_a0.6_n4",
        "ratio_a0.4_n4",
        "ratio_a0.8_n4",
        "ratio_a0.4_n8",
    ]
    assert doc["choice"]["rule"] == "ratio" and doc["choice"]["a"] == 0.4
    assert doc["choice"]["n"] == 8
    assert doc["choice"]["flags"] == (
        "--decision-rule ratio --set policy.affinity_weight=0.4 --set frontiers.num_candidates=8"
    )
    best = doc["runs"][-1]["spl_vs_nearest"]
    assert best["mean"] == pytest.approx(0.77 - 0.55) and best["n"] == 6
    assert "Choice: `--decision-rule ratio" in (out / "tuning.md").read_text()


def test_room_prior_of_the_shipped_houses(tune, capsys):
    assert tune.main(["--room-prior", "--houses", str(HOUSES)]) == 0
    prior = json.loads(capsys.readouterr().out)
    assert sum(prior.values()) == pytest.approx(1.0, abs=0.01)
    assert set(prior) <= {"Bedroom", "Bathroom", "Kitchen", "LivingRoom"}


def test_bad_flags_are_named(tune, tmp_path):
    with pytest.raises(SystemExit):
        tune.main(["--houses", str(HOUSES), "--out", str(tmp_path), "--rules", "odds"])
    with pytest.raises(SystemExit):
        tune.main(["--houses", str(tmp_path / "none"), "--out", str(tmp_path)])


def test_evenly_spaced_samples_every_source(tune):
    assert tune.evenly_spaced(list(range(10)), 4) == [0, 3, 6, 9]
    assert tune.evenly_spaced(list(range(3)), 5) == [0, 1, 2]
    assert tune.evenly_spaced(list(range(3)), None) == [0, 1, 2]
