"""End-to-end harness behaviour on tiny runs of the shipped example houses."""

import dataclasses
import json
from pathlib import Path

import pytest

from nav_agent.eval.cli import eval_main
from nav_agent.eval.harness import (
    ExecutorSettings,
    OutputSettings,
    RunSpec,
    SourceSettings,
    run_evaluation,
)
from nav_agent.eval.results_file import read_records

HOUSES = Path(__file__).resolve().parents[3] / "services/nav_agent/nav_agent/data/houses"


def spec(out: Path, max_episodes: int = 2, workers: int = 1) -> RunSpec:
    return RunSpec(
        policy="nearest",
        source=SourceSettings(houses=HOUSES, episodes_per_house=1, max_episodes=max_episodes),
        executor=ExecutorSettings(workers=workers),
        outputs=OutputSettings(out_dir=out, quiet=True),
    )


def comparable(path: Path) -> list[dict]:
    rows = [r.to_json() for r in read_records(path)]
    for row in rows:
        row.pop("wall_s")
    return sorted(rows, key=lambda r: (r["scene"], r["episode_id"]))


def test_results_do_not_depend_on_worker_count(tmp_path):
    one = run_evaluation(spec(tmp_path / "w1", workers=1))
    two = run_evaluation(spec(tmp_path / "w2", workers=2))
    assert one["episodes"] == two["episodes"] == 2
    assert comparable(tmp_path / "w1/episodes.jsonl") == comparable(tmp_path / "w2/episodes.jsonl")
    assert one["sr"] == two["sr"] and one["spl"] == two["spl"]


def test_resume_skips_finished_episodes(tmp_path):
    out = tmp_path / "run"
    run_evaluation(spec(out, max_episodes=1))
    first = (out / "episodes.jsonl").read_text()
    summary = run_evaluation(spec(out, max_episodes=2))
    lines = (out / "episodes.jsonl").read_text().splitlines()
    assert len(lines) == 2 and lines[0] == first.strip()  # the first episode was not re-run
    assert summary["episodes"] == 2 and summary["complete"]
    again = run_evaluation(spec(out, max_episodes=2))  # nothing left: nothing appended
    assert len((out / "episodes.jsonl").read_text().splitlines()) == 2
    assert again["sr"] == summary["sr"]
    stored = json.loads((out / "episodes_spec.json").read_text())
    assert len(stored["episodes"]) >= 2


def test_cli_writes_the_documented_files(tmp_path, capsys):
    out = tmp_path / "cli"
    argv = ["--houses", str(HOUSES), "--episodes-per-house", "1", "--max-episodes", "1"]
    rc = eval_main([*argv, "--policy", "random", "--out", str(out), "--quiet"])
    assert rc == 0
    for name in ("episodes.jsonl", "summary.json", "summary.md", "per_category.png"):
        assert (out / name).exists(), name
    summary = json.loads((out / "summary.json").read_text())
    assert summary["policy"] == "random" and summary["episodes"] == 1
    row = json.loads((out / "episodes.jsonl").read_text().splitlines()[0])
    for key in (
        "scene", "episode_id", "target", "success", "spl", "dts", "steps", "path_length",
        "start_geodesic", "reasoner_calls", "degraded", "failure",
    ):  # fmt: skip
        assert key in row
    assert "SR" in capsys.readouterr().out
    settings = json.loads((out / "run.json").read_text())  # the settings, grouped
    assert settings["policy"] == "random" and settings["source"]["max_episodes"] == 1
    assert settings["sensor"] == {"semantic": "gt", "width": 160, "height": 120}
    assert settings["reasoner"]["api_key"] is None and settings["outputs"]["out_dir"] == str(out)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--houses", "/nonexistent/houses"], "--houses: /nonexistent/houses does not exist"),
        (["--houses", str(HOUSES), "--workers", "0"], "--workers must be >= 1"),
        (["--gibson-maps", str(HOUSES)], "go together"),
        (["--houses", str(HOUSES), "--resolution", "big"], "--resolution"),
    ],
)
def test_cli_usage_errors_name_the_flag(tmp_path, capsys, argv, message):
    with pytest.raises(SystemExit) as exc:
        eval_main([*argv, "--out", str(tmp_path / "o")])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


def test_ctrl_c_keeps_finished_episodes_and_writes_the_summary(tmp_path, monkeypatch):
    from nav_agent.eval import harness

    real = harness.WorkerContext.run_job
    calls = {"n": 0}

    def interrupted_after_one(self, job):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return real(self, job)

    monkeypatch.setattr(harness.WorkerContext, "run_job", interrupted_after_one)
    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        run_evaluation(spec(out, max_episodes=2))
    assert len(read_records(out / "episodes.jsonl")) == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] and not summary["complete"] and summary["episodes"] == 1
    monkeypatch.setattr(harness.WorkerContext, "run_job", real)
    resumed = run_evaluation(spec(out, max_episodes=2))
    assert resumed["episodes"] == 2 and resumed["complete"]


def test_compare_runs_every_policy_on_the_same_episodes(tmp_path, capsys):
    from nav_agent.eval.cli import compare_main

    out = tmp_path / "cmp"
    argv = ["--houses", str(HOUSES), "--episodes-per-house", "1", "--max-episodes", "2"]
    assert compare_main([*argv, "--policies", "nearest,random", "--out", str(out), "--quiet"]) == 0
    ids = {
        policy: [r["episode_id"] for r in comparable(out / policy / "episodes.jsonl")]
        for policy in ("nearest", "random")
    }
    assert ids["nearest"] == ids["random"] and len(ids["nearest"]) == 2
    table = (out / "comparison.md").read_text()
    assert "| nearest | 2 |" in table and "| random | 2 |" in table
    assert "semantic labels: ground truth" in table
    doc = json.loads((out / "comparison.json").read_text())
    assert set(doc) == {"nearest", "random", "paired"}
    assert [(r["policy_a"], r["policy_b"], r["metric"], r["n"]) for r in doc["paired"]] == [
        ("nearest", "random", "sr", 2),
        ("nearest", "random", "spl", 2),
    ]
    assert "| nearest | random | SPL | 2 |" in table
    assert (out / "per_category.png").exists()


class WrappedEnv:
    """Only the Environment protocol of the simulator (not an ObjectNavEnv)."""

    def __init__(self, env) -> None:
        self._env = env
        self.sensor_spec = env.sensor_spec

    def reset(self):
        return self._env.reset()

    def step(self, action: int):
        return self._env.step(action)


def test_a_worker_runs_any_environment_of_the_protocol(tmp_path):
    from nav_agent.eval.harness import WorkerContext

    run = spec(tmp_path / "w", max_episodes=1)
    plain = WorkerContext(run)
    wrapped = WorkerContext(
        run, make_env=lambda scene, ep: WrappedEnv(plain.simulator_env(scene, ep))
    )
    (key,) = plain.episodes
    a, b = plain.run_job(key), wrapped.run_job(key)
    a["record"].pop("wall_s"), b["record"].pop("wall_s")
    assert a == b and a["job"] == list(key)


def test_reasoner_info_comes_through_the_client(tmp_path):
    from nav_agent.eval import harness
    from nav_agent.eval.local_service import free_port

    class FakeClient:
        def info(self):
            return {"model": "fake-lm", "backend": "fake"}

    run = RunSpec(
        policy="hro",
        source=SourceSettings(houses=HOUSES, episodes_per_house=1, max_episodes=1),
        outputs=OutputSettings(out_dir=tmp_path / "i", quiet=True),
    )
    context = harness.WorkerContext(run)
    assert harness.reasoner_info(run, context)["backend"] == "in-process"  # no LM loaded yet
    context.client = FakeClient()
    assert harness.reasoner_info(run, context) == {"model": "fake-lm", "backend": "fake"}
    gone = dataclasses.replace(
        run, reasoner=harness.ReasonerSettings(url=f"http://127.0.0.1:{free_port()}")
    )
    assert harness.reasoner_info(gone, None) == harness.UNREACHABLE_INFO
    nearest = dataclasses.replace(run, policy="nearest")
    assert harness.reasoner_info(nearest, context) == {"model": "none", "backend": "none"}


def test_cli_refuses_to_mix_runs_with_other_settings(tmp_path, capsys):
    """A re-run into an existing --out resumes only with the same result settings; otherwise
    it stops before touching the folder and names every differing setting."""
    out = tmp_path / "run"
    base = ["--houses", str(HOUSES), "--episodes-per-house", "1", "--out", str(out), "--quiet"]
    first = [*base, "--policy", "random", "--max-steps", "3", "--max-episodes", "1"]
    assert eval_main(first) == 0
    records = (out / "episodes.jsonl").read_text()
    capsys.readouterr()
    changed = [
        *base, "--policy", "nearest", "--seed", "7", "--max-steps", "4",
        "--semantic", "noisy", "--max-episodes", "1",
    ]  # fmt: skip
    assert eval_main(changed) == 2
    err = capsys.readouterr().err
    assert "other settings" in err
    for named in (
        "policy: stored 'random', now 'nearest'",
        "seed: stored 0, now 7",
        "max_steps: stored 3, now 4",
        "semantic: stored 'gt', now 'noisy'",
    ):
        assert named in err
    assert "episodes_per_house" not in err and "max_episodes" not in err  # the same ones
    assert (out / "episodes.jsonl").read_text() == records  # nothing run, nothing appended
    # an LM policy: the reasoner settings count too (refused before any model is loaded)
    assert eval_main([*first[:-4], "--policy", "hro", "--scoring", "room_mean"]) == 2
    err = capsys.readouterr().err
    assert "policy: stored 'random', now 'hro'" in err and "reasoner_scoring" in err
    assert eval_main([*base, "--policy", "random", "--episodes-per-house", "2"]) == 2
    assert "episodes_per_house: stored 1, now 2" in capsys.readouterr().err
    # the same settings resume; --max-episodes only takes a longer prefix of the same list
    assert eval_main([*first[:-1], "2"]) == 0
    lines = (out / "episodes.jsonl").read_text().splitlines()
    assert len(lines) == 2 and lines[0] == records.strip()


def test_the_call_in_effect_is_a_result_setting_of_the_room_policies(tmp_path):
    """hro-rooms' same-room / new-room call decides its records whether given or default, so
    a run started under another default is not resumed under this one."""
    from nav_agent.eval.run_settings import result_settings

    rooms = dataclasses.replace(spec(tmp_path), policy="hro-rooms")
    assert result_settings(rooms)["policy_beyond_call"] == "calibrated"
    width = dataclasses.replace(rooms, agent_overrides={"policy.beyond_call": "width"})
    assert result_settings(width)["policy_beyond_call"] == "width"
    for other in ("nearest", "oracle-beyond"):  # no call to make
        assert "policy_beyond_call" not in result_settings(dataclasses.replace(rooms, policy=other))


def test_the_packaged_fits_are_a_result_setting_of_the_reasoner_policies(tmp_path):
    """A fit shipped again changes the records: a run under the old one is not resumed."""
    from nav_agent.eval.run_settings import differences, result_settings
    from room_reasoner.domain.calibration import shipped_fits_digest

    hro = result_settings(dataclasses.replace(spec(tmp_path), policy="hro"))
    assert hro["reasoner_fits"] == shipped_fits_digest()
    assert differences({**hro, "reasoner_fits": "0" * 16}, hro) == [
        f"reasoner_fits: stored {'0' * 16!r}, now {shipped_fits_digest()!r}"
    ]
    assert "reasoner_fits" not in result_settings(
        dataclasses.replace(spec(tmp_path), policy="nearest")
    )


def test_the_views_in_effect_are_result_settings_of_the_policies_that_use_them(tmp_path):
    from nav_agent.eval.run_settings import result_settings

    hro = dataclasses.replace(spec(tmp_path), policy="hro")
    assert result_settings(hro)["policy_window_view"] == "partial"
    whole = dataclasses.replace(hro, agent_overrides={"policy.window_view": "whole"})
    assert result_settings(whole)["policy_window_view"] == "whole"
    rooms = dataclasses.replace(hro, policy="hro-rooms")
    assert result_settings(rooms)["policy_region_views"] == "partial-while-open"
    assert "policy_window_view" not in result_settings(rooms)
    for other in ("nearest", "object", "rt", "oracle-room"):
        settings = result_settings(dataclasses.replace(hro, policy=other))
        assert "policy_window_view" not in settings and "policy_region_views" not in settings
