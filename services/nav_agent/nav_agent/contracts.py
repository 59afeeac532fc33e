"""The contracts between the environment, the agent and the reasoner, as code.

docs/ARCHITECTURE.md describes them in prose; the simulator (`nav_agent.sim`), the agent
(`nav_agent.agent`) and the harness (`nav_agent.eval`) import them from here:

- the action ids (Habitat ObjectNav, contract 2), defined only here;
- `SensorSpec`, the camera an environment offers (the agent builds its intrinsics from it);
- `Observation` and the `Environment` protocol (`sensor_spec`, `reset`, `step`): the embedded
  simulator satisfies it, and so can a Habitat-Sim wrapper or a test fake;
- the `ReasonerClient` protocol (contract 3): `affinity(body)` and `info()`; the narrower
  `RoomDistributionClient` and `RoomAdjacencyClient` of the room graph.

Targets beyond Habitat's six (open vocabulary, ``hro-eval --targets``). Habitat's
``objectgoal`` index is defined for chair, sofa, potted plant, bed, toilet and tv only (0..5).
Any other category of the table (``nav_agent/data/categories.json``, the categories the map
can label) is given to the agent **by name**: ``HROAgent.reset(target="refrigerator")``
(names, aliases and ProcTHOR types resolve through `CategoryTable.canonical`). The harness
always passes the episode's target name this way, for the six as well. The embedded
simulator also puts the *target index* into ``obs["objectgoal"]``: 0..5 as Habitat, 6 and up
the other categories in `CategoryTable.target_names` order; an agent reset without a target
reads it from there. A Habitat env never produces an index above 5, so an agent driven by a
Habitat env gets an open-vocabulary target only through ``reset(target=name)``. The reasoner
receives the same name as ``target`` of /affinity (contract 3); its M(target) comes from the
knowledge base or, for a target it lacks, from the LM (``target_rooms_source``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from nav_agent.config import ConfigError

# Actions (Habitat ObjectNav ids): forward 0.25 m, turns and tilts 30 degrees.
STOP, MOVE_FORWARD, TURN_LEFT, TURN_RIGHT, LOOK_UP, LOOK_DOWN = range(6)
ACTION_NAMES = ("stop", "move_forward", "turn_left", "turn_right", "look_up", "look_down")

# The Habitat ObjectNav challenge camera: the defaults of SensorSpec.
HFOV_DEG = 79.0  # horizontal field of view
CAMERA_HEIGHT_M = 0.88  # camera above the floor
MIN_DEPTH_M = 0.5  # depth readings are clipped to [MIN_DEPTH_M, MAX_DEPTH_M]
MAX_DEPTH_M = 5.0

# An observation: "rgb" H x W x 3 uint8, "depth" H x W x 1 float32 metres, "semantic" H x W
# int32 category ids, "gps" (2,) float32 [forward, right] metres from the start, "compass" (1,)
# float32 CCW radians, "objectgoal" (1,) int64 goal index (docs/ARCHITECTURE.md, contract 2).
Observation = Mapping[str, npt.NDArray[Any]]


@dataclass(frozen=True)
class SensorSpec:
    """The depth/semantic camera: what the agent needs to build its camera intrinsics."""

    width: int
    height: int
    hfov_deg: float = HFOV_DEG
    camera_height_m: float = CAMERA_HEIGHT_M
    min_depth_m: float = MIN_DEPTH_M
    max_depth_m: float = MAX_DEPTH_M

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height <= 0:
            raise ConfigError(
                f"sensor_spec width/height must be positive, got {self.width}x{self.height}"
            )
        if not 0.0 < self.hfov_deg < 180.0:
            raise ConfigError(f"sensor_spec.hfov_deg must be in (0, 180), got {self.hfov_deg}")

    @property
    def focal_px(self) -> float:
        """Focal length in pixels (square pixels)."""
        return (self.width / 2.0) / math.tan(math.radians(self.hfov_deg) / 2.0)

    @classmethod
    def from_fields(cls, spec: object) -> SensorSpec:
        """A SensorSpec from a mapping or any object with these fields (e.g. the sensor
        description of another simulator); missing optional fields take the defaults."""
        names = [f.name for f in dataclasses.fields(cls)]
        if isinstance(spec, Mapping):
            values = {n: spec[n] for n in names if spec.get(n) is not None}
        else:
            values = {n: getattr(spec, n) for n in names if getattr(spec, n, None) is not None}
        for required in ("width", "height"):
            if required not in values:
                raise ConfigError(f"sensor_spec.{required} is missing")
        return cls(**values)


class Environment(Protocol):
    """An ObjectNav episode (contract 2): `reset()` -> first observation, `step(action)` ->
    (observation, done, info); `info["metrics"]` holds the episode metrics once done."""

    @property
    def sensor_spec(self) -> SensorSpec: ...

    def reset(self) -> Observation: ...

    def step(self, action: int) -> tuple[Observation, bool, dict[str, Any]]: ...


class ReasonerClient(Protocol):
    """The room reasoner as the agent and the harness use it (contract 3), over HTTP or
    in-process: JSON bodies in, JSON bodies out; failures raise `ReasonerError`."""

    def affinity(self, body: dict[str, Any]) -> dict[str, Any]:
        """POST /affinity."""
        ...

    def info(self) -> dict[str, Any]:
        """GET /info (model, backend, scoring, ...)."""
        ...


class RoomDistributionClient(Protocol):
    """The reasoner's POST /room-distribution (contract 3), over HTTP or in-process: P(room |
    objects) for each entry of `frontiers` (any object lists: a frontier's window, a map
    region's objects); failures raise `ReasonerError`."""

    def room_distribution(self, body: dict[str, Any]) -> dict[str, Any]:
        """POST /room-distribution."""
        ...


class RoomAdjacencyClient(Protocol):
    """The reasoner's POST /room-adjacency (contract 3), over HTTP or in-process: for each
    entry of `from_rooms` (room labels of the room list, optional `rooms` override and
    `seen_rooms`), P(room on the other side of a door or opening | from room); the answer's
    `rooms`, `distributions` (one per from room), `model` and `scoring`. Failures raise
    `ReasonerError`."""

    def room_adjacency(self, body: dict[str, Any]) -> dict[str, Any]:
        """POST /room-adjacency."""
        ...


def goal_index(obs: Observation) -> int:
    """The episode's target index from `obs["objectgoal"]` (0..5 Habitat's goals; 6 and up
    only from the embedded simulator, see the module docstring)."""
    return int(np.asarray(obs["objectgoal"]).reshape(-1)[0])
