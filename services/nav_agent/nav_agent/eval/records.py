"""One finished episode, as written to ``episodes.jsonl``, and the one key of an episode.

`EpisodeKey` (scene label, episode id) identifies an episode everywhere in the harness: the
job a worker runs, the record in the results file, the resume check.
"""

from __future__ import annotations

from dataclasses import MISSING, asdict, dataclass, fields
from typing import TYPE_CHECKING, Any, Literal, NamedTuple

if TYPE_CHECKING:
    from nav_agent.sim import Episode

Failure = Literal["success", "timeout", "wrong_stop", "collision_stuck"]
FAILURES: tuple[Failure, ...] = ("success", "timeout", "wrong_stop", "collision_stuck")


@dataclass(frozen=True)
class EpisodeRecord:
    scene: str
    episode_id: str
    target: str
    success: bool
    spl: float
    dts: float  # geodesic distance to success (m) when the episode ended; 0 on success
    steps: int
    path_length: float  # metres actually travelled
    start_geodesic: float  # metres, the SPL reference distance
    reasoner_calls: int
    degraded: bool  # the reasoner was unreachable for at least one decision
    failure: Failure
    collisions: int = 0
    stop_reason: str = ""  # the agent's reason to stop: "target", "no_frontiers" or "" (none)
    policy: str = ""
    wall_s: float = 0.0

    def __post_init__(self) -> None:
        if self.failure not in FAILURES:
            raise ValueError(f"failure must be one of {FAILURES}, got {self.failure!r}")
        if (self.failure == "success") != self.success:
            raise ValueError("failure is 'success' exactly when success is true")
        if not 0.0 <= self.spl <= 1.0:
            raise ValueError(f"spl must lie in [0, 1], got {self.spl}")

    @property
    def key(self) -> EpisodeKey:
        return EpisodeKey(self.scene, str(self.episode_id))

    def to_json(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_json(cls, raw: dict[str, Any]) -> EpisodeRecord:
        names = {f.name for f in fields(cls)}
        required = [f.name for f in fields(cls) if f.default is MISSING]
        missing = [name for name in required if name not in raw]
        if missing:
            raise ValueError(f"episode record lacks field(s): {', '.join(missing)}")
        return cls(**{k: v for k, v in raw.items() if k in names})


def scene_label(scene: str, floor_id: int) -> str:
    """The ``scene`` field of a record: the scene name, with ``:floor`` for floors above 0."""
    return scene if floor_id == 0 else f"{scene}:{floor_id}"


class EpisodeKey(NamedTuple):
    scene: str  # `scene_label`: the scene name, with ":floor" above floor 0
    episode_id: str


def episode_key(episode: Episode) -> EpisodeKey:
    """The key of an episode, equal to its record's `EpisodeRecord.key`."""
    return EpisodeKey(scene_label(episode.scene, episode.floor_id), str(episode.episode_id))


def classify_failure(*, success: bool, called_stop: bool, stuck: bool) -> Failure:
    """success > wrong_stop (stopped in the wrong place) > collision_stuck > timeout."""
    if success:
        return "success"
    if called_stop:
        return "wrong_stop"
    if stuck:
        return "collision_stuck"
    return "timeout"
