"""What one evaluation run needs, grouped by concern (all frozen and picklable: every worker
rebuilds its scenes, env and agent from the same `RunSpec`).

- `SourceSettings`: which episodes (ProcTHOR houses or Gibson maps), how many, how long;
- `ReasonerSettings`: a running service's URL and key, or the in-process reasoner's settings;
- `ExecutorSettings`: worker processes or Ray;
- `SensorSettings`: the camera size and the semantic labels (ground truth or noisy);
- `OutputSettings`: the output folder, videos, progress bar.

`RunSpec.settings_json()` is what ``run.json`` records (the API key only as "(set)").
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

from nav_agent.eval.targets import DEFAULT_EPISODES_PER_TARGET
from nav_agent.policies import LM_POLICIES

DEFAULT_EPISODES_PER_HOUSE = 3
DEFAULT_MIN_GEODESIC_M = 1.0  # generated episodes: the generator's lower bound (1 m to 30 m)
DEFAULT_MAX_STEPS = 500  # the benchmark's episode length
DEFAULT_RESOLUTION = (160, 120)  # sensor width x height: cheap to render and to map


@dataclass(frozen=True)
class SourceSettings:
    # ProcTHOR house .json, JSON list, .jsonl.gz or folder; several (a tuple): their scenes
    # are named "{source}.{house}" (harness.source_label) so equal house names do not collide
    houses: Path | tuple[Path, ...] | None = None
    episodes_per_house: int = DEFAULT_EPISODES_PER_HOUSE
    seed: int = 0  # episode generator seed
    min_geodesic_m: float = DEFAULT_MIN_GEODESIC_M  # generated: shortest start-to-goal geodesic
    gibson_maps: Path | None = None  # SemExp {split}_info.pbz2 map file ...
    gibson_episodes: Path | None = None  # ... and the folder of its episode files
    max_episodes: int | None = None
    episodes_file: Path | None = None  # a stored episode list to use instead of generating
    max_steps: int = DEFAULT_MAX_STEPS  # per episode
    # Open-vocabulary targets (eval/targets.py): None = the six-goal benchmark; else canonical
    # category names, each present one getting episodes_per_target episodes per house.
    targets: tuple[str, ...] | None = None
    episodes_per_target: int = DEFAULT_EPISODES_PER_TARGET

    def house_paths(self) -> list[Path]:
        """The house sources as a list (empty for Gibson)."""
        if self.houses is None:
            return []
        return list(self.houses) if isinstance(self.houses, tuple) else [self.houses]


@dataclass(frozen=True)
class ReasonerSettings:
    url: str | None = None  # None: the in-process reasoner (LM policies only)
    api_key: str | None = field(default=None, repr=False)  # never written to run.json
    settings: dict[str, Any] = field(default_factory=dict)  # in-process backend/model/scoring
    local_service: bool = False  # the URL is a service the harness started with `settings`


@dataclass(frozen=True)
class ExecutorSettings:
    workers: int = 1
    ray_address: str | None = None  # "local" or a cluster address


@dataclass(frozen=True)
class SensorSettings:
    semantic: Literal["gt", "noisy"] = "gt"
    width: int = DEFAULT_RESOLUTION[0]
    height: int = DEFAULT_RESOLUTION[1]


@dataclass(frozen=True)
class OutputSettings:
    out_dir: Path
    video: bool = False
    video_limit: int | None = None  # GIFs for the first N episodes of the list only
    quiet: bool = False  # no progress bar


@dataclass(frozen=True)
class RunSpec:
    """Everything a worker needs to rebuild its scenes, env and agent."""

    outputs: OutputSettings
    policy: str = "hro"
    source: SourceSettings = field(default_factory=SourceSettings)
    reasoner: ReasonerSettings = field(default_factory=ReasonerSettings)
    executor: ExecutorSettings = field(default_factory=ExecutorSettings)
    sensor: SensorSettings = field(default_factory=SensorSettings)
    agent_overrides: dict[str, Any] = field(default_factory=dict)  # "section.key": value

    @property
    def out_dir(self) -> Path:
        return self.outputs.out_dir

    @property
    def uses_reasoner(self) -> bool:
        return self.policy in LM_POLICIES

    def settings_json(self) -> dict[str, Any]:
        """The settings as JSON data (paths as strings, no secret)."""
        raw = asdict(self)
        raw["reasoner"]["api_key"] = "(set)" if self.reasoner.api_key else None
        out: dict[str, Any] = _jsonable(raw)
        return out


def _jsonable(value: Any) -> Any:
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    return value
