"""The evaluation run: episodes from a source, a policy, an executor, results and summary.

``run_evaluation(RunSpec)`` is what ``hro-eval`` calls; ``hro-compare`` calls it once per
policy on the same episode list. Each worker holds a `WorkerContext`, rebuilt from the
picklable ``RunSpec`` (so results do not depend on the worker count): the scenes and
episodes of the source, the reasoner client and the agent, and the env factory (the embedded
simulator by default; any `nav_agent.contracts.Environment` works). A serial run calls its
context directly; a process pool or Ray holds one context per worker process.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Callable, Container, Iterable, Iterator
from pathlib import Path
from typing import Any

from tqdm import tqdm

from nav_agent.agent import HROAgent
from nav_agent.config import AgentConfig, ConfigError, ReasonerClientConfig
from nav_agent.contracts import Environment, ReasonerClient
from nav_agent.eval.episode_loop import run_episode
from nav_agent.eval.executors import Executor, ProcessExecutor, SerialExecutor
from nav_agent.eval.oracle import ORACLE_INFO, OracleRoomReasoner, OracleUnavailable
from nav_agent.eval.oracle_beyond import BEYOND_INFO, OracleBeyondReasoner
from nav_agent.eval.oracle_stages import StageOracleClient
from nav_agent.eval.records import EpisodeKey, EpisodeRecord, episode_key
from nav_agent.eval.results_file import ResultsWriter, read_records
from nav_agent.eval.run_settings import check_and_store
from nav_agent.eval.run_spec import (
    ExecutorSettings,
    OutputSettings,
    ReasonerSettings,
    RunSpec,
    SensorSettings,
    SourceSettings,
)
from nav_agent.eval.summary import summarise, write_summary
from nav_agent.eval.targets import target_indices
from nav_agent.policies import ORACLE_POLICIES
from nav_agent.reasoner_client import HTTPReasonerClient, InProcessReasonerClient, ReasonerError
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
from nav_agent.sim.procthor import HOUSE_SUFFIXES, house_files
from nav_agent.stage_oracles import STAGE_ORACLES

__all__ = [
    "API_KEY_ENV",
    "EPISODES_SPEC",
    "NOISY_SEMANTIC_RATES",
    "RESULTS",
    "VIDEO_DIR",
    "ExecutorSettings",
    "OutputSettings",
    "ReasonerSettings",
    "RunSpec",
    "SensorSettings",
    "SourceSettings",
    "WorkerContext",
    "load_source",
    "run_evaluation",
]

log = logging.getLogger(__name__)

EPISODES_SPEC = "episodes_spec.json"
RESULTS = "episodes.jsonl"
VIDEO_DIR = "videos"
# `--semantic noisy`: detector error rates (per detection; invent = phantoms per frame).
NOISY_SEMANTIC_RATES = {"drop_rate": 0.2, "confuse_rate": 0.1, "invent_rate": 0.2}
# Environment variable holding the reasoner's API key (the service reads the same one).
API_KEY_ENV = "HRO_API_KEY"
UNREACHABLE_INFO = {"model": "unknown (reasoner unreachable)", "backend": "unknown"}

EnvFactory = Callable[[Scene, Episode], Environment]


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
    src = spec.source
    if src.gibson_maps is not None:
        if src.gibson_episodes is None:
            raise SceneError(src.gibson_maps, "Gibson maps need their episode folder too")
        scenes, episodes = load_gibson(src.gibson_maps, src.gibson_episodes)
    else:
        paths = src.house_paths()
        if not paths:
            raise SceneError(spec.out_dir, "the run has no episode source (houses or Gibson)")
        scenes = []
        for path in paths:
            found = _load_houses_reporting(path, problems, quiet)
            if len(paths) > 1:  # several sources: "{source}.{house}" keeps the names apart
                for scene in found:
                    scene.name = f"{source_label(path)}.{scene.name}"
            scenes.extend(found)
        names = [s.key for s in scenes]
        if len(set(names)) != len(names):
            dup = sorted({n for n in names if names.count(n) > 1})[:3]
            raise SceneError(paths[0], f"house names occur twice in --houses: {dup}")
        stored = src.episodes_file or spec.out_dir / EPISODES_SPEC
        if stored.exists():
            episodes = load_episodes(stored)
        else:
            generated = _generate_reporting(scenes, src, problems, quiet)
            if src.targets is None:
                episodes = select_per_scene(generated, src.episodes_per_house, src.seed)
            else:  # open vocabulary: episodes_per_target of every target present, kept
                episodes = generated
            spec.out_dir.mkdir(parents=True, exist_ok=True)
            save_episodes(stored, episodes)
    if src.max_episodes is not None:
        episodes = episodes[: src.max_episodes]
    return scene_index(scenes), episodes


def source_label(path: Path) -> str:
    """A house source's name in scene names: the folder's name, or for a file its folder and
    its name without the house suffix (procthor-dev/val.jsonl.gz -> procthor-dev-val)."""
    if path.is_dir():
        return path.name
    stem = path.name
    for suffix in sorted(HOUSE_SUFFIXES, key=len, reverse=True):
        if stem.endswith(suffix):
            stem = stem[: -len(suffix)]
            break
    return f"{path.parent.name}-{stem}"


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
    scenes: list[Scene], src: SourceSettings, problems: list[str], quiet: bool
) -> list[Episode]:
    """Episodes per scene; a scene whose geometry cannot be built (no navigable cell, bad
    layout) or that yields no episode is reported and left out."""
    out: list[Episode] = []
    goals = None if src.targets is None else target_indices(src.targets)
    per_goal = src.episodes_per_house if goals is None else src.episodes_per_target
    for scene in scenes:
        try:
            found = generate_episodes(
                [scene], per_goal, src.seed, goals=goals, min_geodesic_m=src.min_geodesic_m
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
                f"house skipped: {scene.source}: scene {scene.name!r} has no reachable "
                f"{'goal' if goals is None else 'target'} object ({skipped} objects skipped "
                "as unknown assets)"
            )
            problems.append(message)
            if not quiet:
                log.warning(message)
        out.extend(found)
    return out


# --------------------------------------------------------------------------- workers
def agent_config(spec: RunSpec) -> AgentConfig:
    """The agent's configuration for the run: defaults, `--semantic noisy`, the overrides."""
    raw = AgentConfig().to_dict()
    if spec.sensor.semantic == "noisy":
        raw["noise"].update(NOISY_SEMANTIC_RATES)
    for dotted, value in spec.agent_overrides.items():  # "section.key" overrides win
        section, _, key = dotted.partition(".")
        if not isinstance(raw.get(section), dict):
            raise ConfigError(f"config: unknown section {section!r} in override {dotted!r}")
        raw[section][key] = value
    raw["policy"]["name"] = spec.policy
    return AgentConfig.from_dict(raw)


def make_reasoner_client(spec: RunSpec) -> ReasonerClient | None:
    """The run's reasoner client: the service at the URL, else the LM in this process."""
    if not spec.uses_reasoner:
        return None
    if spec.policy == "oracle-beyond":  # the true room past each frontier, from the scene
        return OracleBeyondReasoner()
    if spec.policy in ORACLE_POLICIES:  # true room types from the scene, never the service
        return OracleRoomReasoner("objects" if spec.policy == "oracle-objects" else "window")
    if spec.policy in STAGE_ORACLES:  # the truth for one stage, the service for the rest
        return StageOracleClient(service_client(spec))
    return service_client(spec)


def service_client(spec: RunSpec) -> ReasonerClient:
    """A client of the room reasoner: the service at the URL, else the LM in this process."""
    r = spec.reasoner
    if r.url is not None:
        return HTTPReasonerClient(ReasonerClientConfig(base_url=r.url, api_key=r.api_key))
    from room_reasoner.config import Settings
    from room_reasoner.inprocess import InProcessReasoner

    settings = Settings.from_env().with_overrides(**r.settings)
    return InProcessReasonerClient(reasoner=InProcessReasoner(settings))


class WorkerContext:
    """One worker's scenes, episodes, reasoner client and agent (built at the first episode
    and reused), and the env factory."""

    def __init__(self, spec: RunSpec, make_env: EnvFactory | None = None) -> None:
        self.spec = spec
        self.scenes, episodes = load_source(spec)
        self.episodes = {episode_key(ep): ep for ep in episodes}
        self.order = {key: i for i, key in enumerate(self.episodes)}  # position in the list
        self.make_env: EnvFactory = make_env or self.simulator_env
        self.client: ReasonerClient | None = None
        self.agent: HROAgent | None = None

    def simulator_env(self, scene: Scene, episode: Episode) -> Environment:
        sensor, steps = self.spec.sensor, self.spec.source.max_steps
        config = SimConfig(width=sensor.width, height=sensor.height, max_steps=steps)
        return ObjectNavEnv(scene, episode, config)

    def _agent(self, env: Environment) -> HROAgent:
        if self.agent is None:
            self.client = make_reasoner_client(self.spec)
            self.agent = HROAgent(agent_config(self.spec), self.client, env.sensor_spec)
        return self.agent

    def _video_path(self, key: EpisodeKey, episode: Episode) -> Path | None:
        out = self.spec.outputs
        if not out.video or (out.video_limit is not None and self.order[key] >= out.video_limit):
            return None
        name = f"{episode.scene}_{episode.episode_id}".replace(":", "_").replace("/", "_")
        return out.out_dir / VIDEO_DIR / f"{name}.gif"

    def run_job(self, key: EpisodeKey) -> dict[str, Any]:
        """One episode; returns its record (or the error) as a JSON dict."""
        episode = self.episodes[key]
        scene = self.scenes[episode.key]
        env = self.make_env(scene, episode)
        video = self._video_path(key, episode)
        try:
            agent = self._agent(env)
            begin = getattr(self.client, "begin_episode", None)  # the oracle reads the scene
            if begin is not None:
                begin(scene, episode)
            record = run_episode(env, agent, episode, policy=self.spec.policy, video_path=video)
        except (SceneError, OracleUnavailable) as exc:  # reported; the other episodes go on
            return {"job": list(key), "error": str(exc)}
        return {"job": list(key), "record": record.to_json()}

    def reasoner_info(self) -> dict[str, str] | None:
        """Model and backend from this worker's client; None before the first LM episode."""
        if self.client is None:
            return None
        return _info_of(self.client)


# The context of this worker process, for process pools and Ray (which call module-level
# functions); a serial run holds its context itself and never sets it.
_pool_context: WorkerContext | None = None


def _init_pool_worker(spec: RunSpec) -> None:
    global _pool_context
    _pool_context = WorkerContext(spec)


def _run_pool_job(key: EpisodeKey) -> dict[str, Any]:
    if _pool_context is None:
        raise RuntimeError("worker not initialised")
    return _pool_context.run_job(key)


# --------------------------------------------------------------------------- the run
def _executor(spec: RunSpec) -> tuple[Executor, Callable[[EpisodeKey], Any], WorkerContext | None]:
    """The executor, the job function it runs and (for a serial run) the context."""
    ex = spec.executor
    if ex.ray_address is not None:
        from nav_agent.eval.ray_executor import RayExecutor

        address = None if ex.ray_address == "local" else ex.ray_address
        ray = RayExecutor(
            address,
            num_cpus=ex.workers if address is None else None,
            initializer=_init_pool_worker,
            initargs=(spec,),
        )
        return ray, _run_pool_job, None
    if ex.workers == 1:
        context = WorkerContext(spec)
        return SerialExecutor(), context.run_job, context
    pool = ProcessExecutor(ex.workers, initializer=_init_pool_worker, initargs=(spec,))
    return pool, _run_pool_job, None


def _info_of(client: ReasonerClient) -> dict[str, str]:
    try:
        info = client.info()
    except ReasonerError:
        return dict(UNREACHABLE_INFO)
    return {"model": str(info.get("model")), "backend": str(info.get("backend"))}


def reasoner_info(spec: RunSpec, context: WorkerContext | None) -> dict[str, str]:
    """Model and backend for the summary, through a reasoner client: the service's GET /info
    (a fresh client, not one in cooldown), or the in-process reasoner of a serial run."""
    if not spec.uses_reasoner:
        return {"model": "none", "backend": "none"}
    if spec.policy in ORACLE_POLICIES:
        return dict(BEYOND_INFO if spec.policy == "oracle-beyond" else ORACLE_INFO)
    r = spec.reasoner
    if r.url is not None:
        with HTTPReasonerClient(ReasonerClientConfig(base_url=r.url, api_key=r.api_key)) as c:
            return _info_of(c)
    info = context.reasoner_info() if context is not None else None
    if info is not None:
        return info
    previous = spec.out_dir / "summary.json"  # a resumed run with nothing left to do
    if previous.exists():
        try:
            old = json.loads(previous.read_text())
            return {"model": str(old["model"]), "backend": str(old["backend"])}
        except (ValueError, KeyError):
            pass
    return {"model": "unknown", "backend": "in-process"}


def _pending_jobs(episodes: Iterable[Episode], done: Container[EpisodeKey]) -> Iterator[EpisodeKey]:
    for ep in episodes:
        key = episode_key(ep)
        if key not in done:
            yield key


def run_evaluation(spec: RunSpec) -> dict[str, Any]:
    """Run (or resume) every episode of the spec; returns the summary dict."""
    spec.out_dir.mkdir(parents=True, exist_ok=True)
    check_and_store(spec)  # before the stored episode list of the folder is read
    problems: list[str] = []
    _, episodes = load_source(spec, problems)
    results_path = spec.out_dir / RESULTS
    keys = [episode_key(e) for e in episodes]
    wanted = set(keys)
    records: dict[EpisodeKey, EpisodeRecord] = {
        r.key: r for r in read_records(results_path) if r.key in wanted
    }
    errors: list[str] = list(problems)
    bar = tqdm(total=len(episodes), initial=len(records), disable=spec.outputs.quiet, unit="ep")
    _show(bar, records.values())
    context: WorkerContext | None = None
    executor: Executor = SerialExecutor()
    job: Callable[[EpisodeKey], Any] = _run_pool_job
    if len(records) < len(episodes):
        executor, job, context = _executor(spec)
    interrupted = False
    try:
        with ResultsWriter(results_path) as writer:
            for result in executor.run(job, _pending_jobs(episodes, set(records))):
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
        info = reasoner_info(spec, context)
        executor.close()
        bar.close()
    ordered = [records[k] for k in keys if k in records]
    summary = summarise(
        ordered,
        policy=spec.policy,
        **info,
        semantic=spec.sensor.semantic,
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
