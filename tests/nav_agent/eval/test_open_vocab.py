"""Open-vocabulary targets: --targets, the target index, the KB switch flags."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from nav_agent.categories import load_categories
from nav_agent.eval.cli import eval_main, shared_reasoner, spec_from_args
from nav_agent.eval.cli_args import eval_parser
from nav_agent.eval.harness import OutputSettings, RunSpec, SourceSettings, load_source
from nav_agent.eval.harness import ReasonerSettings as RS
from nav_agent.eval.records import EpisodeRecord
from nav_agent.eval.summary import plot_per_category, summarise
from nav_agent.eval.targets import TargetError, parse_targets, target_indices
from nav_agent.sim import load_episodes, load_houses, save_episodes
from nav_agent.sim.episodes import generate_scene_episodes

HOUSES = Path(__file__).resolve().parents[3] / "services/nav_agent/nav_agent/data/houses"


def test_target_index_extends_habitats_six():
    table = load_categories()
    names = table.target_names
    assert names[:6] == table.goal_names  # 0..5 stay Habitat's objectgoal
    assert sorted(names) == sorted(table.names[1:]) and len(set(names)) == len(names)
    fridge = table.target_index("Fridge") if "fridge" in table.aliases else None
    k = table.target_index("refrigerator")
    assert k >= 6 and (fridge is None or fridge == k)
    assert table.resolve_target(k) == table.id_of("refrigerator")
    assert table.resolve_target("refrigerator") == table.id_of("refrigerator")
    assert table.resolve_target(3) == table.id_of("bed")
    with pytest.raises(ValueError, match="outside"):
        table.resolve_target(len(names))


def test_parse_targets_all_aliases_and_unknown():
    table = load_categories()
    assert parse_targets(None) is None
    assert parse_targets("all") == tuple(table.target_names)
    assert parse_targets("couch, refrigerator,couch") == ("sofa", "refrigerator")
    with pytest.raises(TargetError, match=r"'spaceship'.*'warp core'.*cannot label them"):
        parse_targets("spaceship,sink,warp core")
    with pytest.raises(TargetError, match="no category"):
        parse_targets(" , ")


def test_cli_error_names_a_target_outside_the_table(tmp_path, capsys):
    argv = ["--houses", str(HOUSES), "--targets", "sink,hoverboard", "--out", str(tmp_path)]
    with pytest.raises(SystemExit) as exc:
        eval_main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "'hoverboard'" in err and "semantic map cannot label it" in err
    assert "'sink'" not in err.split("Known categories")[0]
    assert not list(tmp_path.iterdir())  # nothing ran


def test_targets_need_houses(tmp_path, capsys):
    maps, eps = tmp_path / "maps.pbz2", tmp_path / "eps"
    maps.write_bytes(b""), eps.mkdir()
    argv = ["--gibson-maps", str(maps), "--gibson-episodes", str(eps), "--targets", "sink"]
    with pytest.raises(SystemExit):
        eval_main([*argv, "--out", str(tmp_path / "o")])
    assert "--targets needs --houses" in capsys.readouterr().err


def test_generator_makes_episodes_for_a_non_goal_category(tmp_path):
    scene = next(s for s in load_houses(HOUSES) if max(s.targets_present()) >= 6)
    present = scene.targets_present()
    extra = [g for g in present if g >= 6]
    assert scene.goals_present() == [g for g in present if g < 6]
    episodes = generate_scene_episodes(scene, per_goal=2, seed=0, goals=extra[:2])
    assert episodes and {e.goal for e in episodes} <= set(extra[:2])
    table = load_categories()
    for ep in episodes:
        assert ep.goal_name == table.target_names[ep.goal]
        assert ep.goal_name.replace(" ", "") in ep.episode_id.replace(" ", "")
        assert scene.distance_field(ep.goal).goal_region.any()
    path = save_episodes(tmp_path / "eps.json", episodes)
    back = load_episodes(path)  # object_category names the category, object_id its index
    assert [(e.episode_id, e.goal, e.goal_name) for e in back] == [
        (e.episode_id, e.goal, e.goal_name) for e in episodes
    ]
    # the six-goal default is unchanged: no episode for another category
    assert all(e.goal < 6 for e in generate_scene_episodes(scene, per_goal=1, seed=0))


def test_load_source_with_targets_and_per_category_summary(tmp_path):
    out = tmp_path / "run"
    spec = RunSpec(
        outputs=OutputSettings(out_dir=out, quiet=True),
        policy="nearest",
        source=SourceSettings(houses=HOUSES, targets=("refrigerator", "tv"), episodes_per_target=1),
    )
    scenes, episodes = load_source(spec)
    names = {e.goal_name for e in episodes}
    assert names <= {"refrigerator", "tv"} and "refrigerator" in names
    houses_with_fridge = sum(
        load_categories().target_index("refrigerator") in s.targets_present()
        for s in scenes.values()
    )
    assert sum(e.goal_name == "refrigerator" for e in episodes) == houses_with_fridge
    records = [
        EpisodeRecord(
            scene=e.scene, episode_id=e.episode_id, target=e.goal_name, success=True, spl=0.5,
            dts=0.0, steps=1, path_length=1.0, start_geodesic=1.0, reasoner_calls=0,
            degraded=False, failure="success", collisions=0, stop_reason="", policy="nearest",
            wall_s=0.0,
        )
        for e in episodes
    ]  # fmt: skip
    summary = summarise(records, policy="nearest", model="none", backend="none")
    assert set(summary["per_category"]) == names
    many = {c: {"n": 1, "sr": 0.5, "spl": 0.2} for c in load_categories().target_names}
    plot_per_category({"nearest": {"per_category": many}}, tmp_path / "all.png")
    assert (tmp_path / "all.png").stat().st_size > 0


def _args(*extra: str) -> argparse.Namespace:
    return eval_parser().parse_args(["--houses", str(HOUSES), "--out", "/tmp/x", *extra])


def test_no_knowledge_base_flag_reaches_the_reasoner_settings(monkeypatch):
    spec = spec_from_args(_args("--no-knowledge-base", "--backend", "packaged"), "hro")
    assert spec.reasoner.settings == {"backend": "packaged", "knowledge_base": False}
    from room_reasoner.config import Settings

    assert Settings().with_overrides(**spec.reasoner.settings).knowledge_base is False
    assert "knowledge_base" not in spec_from_args(_args(), "hro").reasoner.settings
    # a harness-started service gets the switch as `serve --no-knowledge-base`
    seen: list[list[str]] = []

    class FakeService:
        def __init__(self, log_path, extra):
            seen.append(extra)

        def __enter__(self):
            return "http://127.0.0.1:1"

        def __exit__(self, *exc):
            return None

    monkeypatch.setattr("nav_agent.eval.cli.LocalReasonerService", FakeService)
    from dataclasses import replace

    parallel = replace(spec, executor=replace(spec.executor, workers=2))
    with shared_reasoner(parallel, needs_lm=True) as started:
        assert started.reasoner.url == "http://127.0.0.1:1"
    assert seen == [["--backend", "packaged", "--no-knowledge-base"]]
    from room_reasoner.launch.cli import build_parser

    assert build_parser().parse_args(seen[0] and ["serve", *seen[0]]).no_knowledge_base


def test_no_knowledge_base_with_a_url_is_a_usage_error(tmp_path, capsys):
    argv = ["--houses", str(HOUSES), "--out", str(tmp_path / "o"), "--no-knowledge-base"]
    with pytest.raises(SystemExit):
        eval_main([*argv, "--reasoner-url", "http://127.0.0.1:9"])
    assert "hro-reasoner serve --no-knowledge-base" in capsys.readouterr().err


def test_settings_json_records_targets(tmp_path):
    spec = RunSpec(
        outputs=OutputSettings(out_dir=tmp_path),
        source=SourceSettings(houses=HOUSES, targets=("sink",)),
        reasoner=RS(settings={"knowledge_base": False}),
    )
    raw = spec.settings_json()
    assert raw["source"]["targets"] == ["sink"]
    assert raw["reasoner"]["settings"] == {"knowledge_base": False}
    assert target_indices(["sink"]) == [load_categories().target_index("sink")]


def test_compare_with_targets_writes_a_row_and_bars_per_category(tmp_path, capsys):
    from nav_agent.eval.cli import compare_main

    out = tmp_path / "cmp"
    argv = ["--houses", str(HOUSES), "--targets", "refrigerator,laptop", "--policies", "nearest"]
    assert compare_main([*argv, "--max-episodes", "2", "--quiet", "--out", str(out)]) == 0
    text = (out / "comparison.md").read_text()
    assert "Per category:" in text and "| refrigerator |" in text
    assert (out / "per_category.png").stat().st_size > 0
    stored = load_episodes(out / "episodes_spec.json")
    assert {e.goal_name for e in stored} == {"refrigerator", "laptop"}
