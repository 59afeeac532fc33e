"""The evaluation run: episodes from a source, a policy, an executor, results and summary.

``run_evaluation(RunSpec)`` is what ``hro-eval`` calls; ``hro-compare`` calls it once per
policy on the same episode list. Worker processes rebuild scenes and the agent from the
picklable ``RunSpec`` (``_worker_init``), so results do not depend on the worker count.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Container, Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from tqdm import tqdm

from nav_agent.agent import HROAgent
from nav_agent.config import AgentConfig, ReasonerClientConfig
from nav_agent.eval.episode_loop import run_episode
from nav_agent.eval.executors import Executor, ProcessExecutor, SerialExecutor
from nav_agent.eval.records import EpisodeRecord, scene_label
from nav_agent.eval.results_file import ResultsWriter, read_records
from nav_agent.eval.summary import summarise, write_summary
from nav_agent.policies import LM_POLICIES
from nav_agent.reasoner_client import HTTPReasonerClient, InProcessReasonerClient
from nav_agent.sim import (
    Episode,
    ObjectNavEnv,
    Scene,
    SceneError,
    SimConfig,
    generate_episodes,
    load_episodes,
    load_gibson,
    load_houses,
    save_episodes,
    scene_index,
    select_per_scene,
)
from nav_agent.sim.procthor import house_files

log = logging.getLogger(__name__)

EPISODES_SPEC = "episodes_spec.json"
RESULTS = "episodes.jsonl"
VIDEO_DIR = "videos"
# `--semantic noisy`: detector error rates (per detection; invent = phantoms per frame).
NOISY_SEMANTIC_RATES = {"drop_rate": 0.2, "confuse_rate": 0.1, "invent_rate": 0.2}
# Environment variable holding the reasoner's API key (the service reads the same one).
API_KEY_ENV = "HRO_API_KEY"


@dataclass(frozen=True)
class RunSpec:
    """Everything a worker needs to rebuild its scenes, env and agent (picklable)."""

    out_dir: Path
    policy: str = "hro"
    houses: Path | None = None
    episodes_per_house: int = 3
    seed: int = 0
    min_geodesic_m: float = 1.0  # generated episodes: shortest start-to-goal geodesic
    gibson_maps: Path | None = None
    gibson_episodes: Path | None = None
    max_episodes: int | None = None
    episodes_file: Path | None = None  # a stored episode list to use instead of generating
    reasoner_url: str | None = None  # None: in-process reasoner (LM policies only)
    reasoner_api_key: str | None = field(default=None, repr=False)  # never written to run.json
    reasoner_settings: dict[str, Any] = field(default_factory=dict)  # backend/model/scoring
    workers: int = 1
    ray_address: str | None = None  # "local" or a cluster address
    semantic: str = "gt"
    video: bool = False
    video_limit: int | None = None  # GIFs for the first N episodes of the list only
    width: int = 160
    height: int = 120
    max_steps: int = 500
    quiet: bool = False
    agent_overrides: dict[str, Any] = field(default_factory=dict)

    @property
    def uses_reasoner(self) -> bool:
        return self.policy in LM_POLICIES


# --------------------------------------------------------------------------- episodes
def load_source(
    spec: RunSpec, problems: list[str] | None = None
) -> tuple[dict[tuple[str, int], Scene], list[Episode]]:
    """Scenes and the ordered episode list; ProcTHOR episodes are generated once and stored.

    A house file that cannot be read or built is left out, its problem (naming the file)
    appended to `problems` and logged, and the other houses go on; SceneError only when no
    house is usable."""
    quiet = problems is None  # workers re-load the source: the run itself has logged it
    problems = [] if problems is None else problems
    if spec.gibson_maps is not None:
        assert spec.gibson_episodes is not None
        scenes, episodes = load_gibson(spec.gibson_maps, spec.gibson_episodes)
    else:
        assert spec.houses is not None
        scenes = _load_houses_reporting(spec.houses, problems, quiet)
        stored = spec.episodes_file or spec.out_dir / EPISODES_SPEC
        if stored.exists():
            episodes = load_episodes(stored)
        else:
            generated = _generate_reporting(scenes, spec, problems, quiet)
            episodes = select_per_scene(generated, spec.episodes_per_house, spec.seed)
            spec.out_dir.mkdir(parents=True, exist_ok=True)
            save_episodes(stored, episodes)
    if spec.max_episodes is not None:
        episodes = episodes[: spec.max_episodes]
    return scene_index(scenes), episodes


def _load_houses_reporting(path: Path, problems: list[str], quiet: bool) -> list[Scene]:
    """load_houses file by file: a corrupt or truncated file is reported, not fatal."""
    scenes: list[Scene] = []
    found: list[str] = []
    for file in house_files(path):
        try:
            scenes.extend(load_houses(file))
        except SceneError as exc:
            found.append(f"house file skipped: {exc}")
            if not quiet:
                log.error("house file skipped: %s", exc)
    problems.extend(found)
    if not scenes:
        raise SceneError(path, "no usable house: " + "; ".join(found))
    return scenes


def _generate_reporting(
    scenes: list[Scene], spec: RunSpec, problems: list[str], quiet: bool
) -> list[Episode]:
    """Episodes per scene; a scene whose geometry cannot be built (no navigable cell, bad
    layout) or that yields no episode is reported and left out."""
    out: list[Episode] = []
    for scene in scenes:
        try:
            found = generate_episodes(
                [scene], spec.episodes_per_house, spec.seed, min_geodesic_m=spec.min_geodesic_m
            )
        except SceneError as exc:
            problems.append(f"house skipped: {exc}")
            if not quiet:
                log.error("house skipped: %s", exc)
            continue
        if not found:
            report = getattr(scene, "report", None)
            skipped = len(getattr(report, "skipped", []) or [])
            message = (
                f"house skipped: {scene.source}: scene {scene.name!r} has no reachable goal "
                f"object ({skipped} objects skipped as unknown assets)"
            )
            problems.append(message)
            if not quiet:
                log.warning(message)
        out.extend(found)
    return out


# --------------------------------------------------------------------------- workers
@dataclass
class _WorkerState:
    spec: RunSpec
    scenes: dict[tuple[str, int], Scene]
    episodes: dict[tuple[str, int, str], Episode]
    agent: HROAgent | None = None
    in_process: Any = None  # the InProcessReasoner, when the LM runs in this process
    order: dict[tuple[str, int, str], int] = field(default_factory=dict)  # position in the list


_STATE: _WorkerState | None = None


def _agent_config(spec: RunSpec) -> AgentConfig:
    raw = AgentConfig().to_dict()
    if spec.semantic == "noisy":
        raw["noise"].update(NOISY_SEMANTIC_RATES)
    for dotted, value in spec.agent_overrides.items():  # "section.key" overrides win
        section, _, key = dotted.partition(".")
        raw[section][key] = value
    raw["policy"]["name"] = spec.policy
    return AgentConfig.from_dict(raw)


def _make_reasoner(spec: RunSpec) -> Any:
    if not spec.uses_reasoner:
        return None
    if spec.reasoner_url is not None:
        return HTTPReasonerClient(
            ReasonerClientConfig(base_url=spec.reasoner_url, api_key=spec.reasoner_api_key)
        )
    from room_reasoner.config import Settings
    from room_reasoner.inprocess import InProcessReasoner

    settings = Settings.from_env().with_overrides(**spec.reasoner_settings)
    return InProcessReasoner(settings)


def _worker_init(spec: RunSpec) -> None:
    global _STATE
    scenes, episodes = load_source(spec)
    index = {(ep.scene, ep.floor_id, str(ep.episode_id)): ep for ep in episodes}
    order = {key: i for i, key in enumerate(index)}
    _STATE = _WorkerState(spec=spec, scenes=scenes, episodes=index, order=order)


def _agent(state: _WorkerState, env: ObjectNavEnv) -> HROAgent:
    if state.agent is None:
        config = _agent_config(state.spec)
        reasoner = _make_reasoner(state.spec)
        if reasoner is not None and not isinstance(reasoner, HTTPReasonerClient):
            state.in_process = reasoner
            reasoner = InProcessReasonerClient(reasoner=reasoner)
        state.agent = HROAgent(config, reasoner, env.sensor_spec)
    return state.agent


def _run_job(job: tuple[str, int, str]) -> dict[str, Any]:
    """One episode in the worker; returns the record (or an error) as a JSON dict."""
    state = _STATE
    if state is None:
        raise RuntimeError("worker not initialised")
    spec = state.spec
    episode = state.episodes[job]
    scene = state.scenes[(episode.scene, episode.floor_id)]
    config = SimConfig(width=spec.width, height=spec.height, max_steps=spec.max_steps)
    env = ObjectNavEnv(scene, episode, config)
    video = None
    if spec.video and (spec.video_limit is None or state.order[job] < spec.video_limit):
        name = f"{episode.scene}_{episode.episode_id}".replace(":", "_").replace("/", "_")
        video = spec.out_dir / VIDEO_DIR / f"{name}.gif"
    try:
        record = run_episode(env, _agent(state, env), policy=spec.policy, video_path=video)
    except SceneError as exc:  # a broken episode is reported; the others go on
        return {"job": list(job), "error": str(exc)}
    return {"job": list(job), "record": record.to_json()}


# --------------------------------------------------------------------------- the run
def _executor(spec: RunSpec) -> Executor:
    if spec.ray_address is not None:
        from nav_agent.eval.ray_executor import RayExecutor

        address = None if spec.ray_address == "local" else spec.ray_address
        return RayExecutor(
            address,
            num_cpus=spec.workers if address is None else None,
            initializer=_worker_init,
            initargs=(spec,),
        )
    if spec.workers == 1:
        _worker_init(spec)
        return SerialExecutor()
    return ProcessExecutor(spec.workers, initializer=_worker_init, initargs=(spec,))


def _reasoner_info(spec: RunSpec) -> dict[str, str]:
    """Model and backend for the summary, from the service or the in-process reasoner."""
    if not spec.uses_reasoner:
        return {"model": "none", "backend": "none"}
    if spec.reasoner_url is not None:
        import httpx

        try:
            headers = {"X-API-Key": spec.reasoner_api_key} if spec.reasoner_api_key else {}
            url = f"{spec.reasoner_url.rstrip('/')}/info"
            info = httpx.get(url, timeout=10.0, headers=headers).json()
            return {"model": str(info.get("model")), "backend": str(info.get("backend"))}
        except (httpx.HTTPError, ValueError):
            return {"model": "unknown (reasoner unreachable)", "backend": "unknown"}
    state = _STATE
    if state is not None and state.in_process is not None:
        info = state.in_process.info()
        return {"model": str(info.get("model")), "backend": str(info.get("backend"))}
    previous = spec.out_dir / "summary.json"  # a resumed run with nothing left to do
    if previous.exists():
        try:
            old = json.loads(previous.read_text())
            return {"model": str(old["model"]), "backend": str(old["backend"])}
        except (ValueError, KeyError):
            pass
    return {"model": "unknown", "backend": "in-process"}


def _record_key(episode: Episode) -> tuple[str, str]:
    """The key its record will have (``EpisodeRecord.key``)."""
    return (scene_label(episode.scene, episode.floor_id), str(episode.episode_id))


def _pending_jobs(episodes: list[Episode], done: Container[tuple[str, str]]) -> Iterator[tuple]:
    for ep in episodes:
        if _record_key(ep) not in done:
            yield (ep.scene, ep.floor_id, str(ep.episode_id))


def run_evaluation(spec: RunSpec) -> dict[str, Any]:
    """Run (or resume) every episode of the spec; returns the summary dict."""
    spec.out_dir.mkdir(parents=True, exist_ok=True)
    problems: list[str] = []
    _, episodes = load_source(spec, problems)
    results_path = spec.out_dir / RESULTS
    keys = [_record_key(e) for e in episodes]
    wanted = set(keys)
    records: dict[tuple[str, str], EpisodeRecord] = {
        r.key: r for r in read_records(results_path) if r.key in wanted
    }
    errors: list[str] = list(problems)
    settings = asdict(spec)
    settings["reasoner_api_key"] = "(set)" if spec.reasoner_api_key else None  # no secrets
    (spec.out_dir / "run.json").write_text(json.dumps(_jsonable(settings), indent=2) + "\n")
    bar = tqdm(total=len(episodes), initial=len(records), disable=spec.quiet, unit="ep")
    _show(bar, records.values())
    executor = _executor(spec) if len(records) < len(episodes) else SerialExecutor()
    interrupted = False
    try:
        with ResultsWriter(results_path) as writer:
            for result in executor.run(_run_job, _pending_jobs(episodes, set(records))):
                if "error" in result:
                    errors.append(result["error"])
                    log.error("episode %s skipped: %s", result["job"], result["error"])
                    bar.update(1)
                    continue
                record = EpisodeRecord.from_json(result["record"])
                writer.append(record)
                records[record.key] = record
                bar.update(1)
                _show(bar, records.values())
    except KeyboardInterrupt:
        interrupted = True
        log.warning("interrupted: %d episodes kept in %s", len(records), results_path)
    finally:
        info = _reasoner_info(spec)
        executor.close()
        bar.close()
    ordered = [records[k] for k in keys if k in records]
    summary = summarise(
        ordered,
        policy=spec.policy,
        **info,
        semantic=spec.semantic,
        planned_episodes=len(episodes),
        skipped_episodes=errors,
        complete=len(ordered) == len(episodes),
        interrupted=interrupted,
    )
    write_summary(spec.out_dir, summary)
    if interrupted:
        raise KeyboardInterrupt
    return summary


def _show(bar: tqdm, records: Any) -> None:
    recs = list(records)
    if recs:
        sr = sum(r.success for r in recs) / len(recs)
        spl = sum(r.spl for r in recs) / len(recs)
        bar.set_postfix_str(f"SR {100 * sr:.1f}% SPL {100 * spl:.1f}%")


def _jsonable(value: Any) -> Any:
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    return value
