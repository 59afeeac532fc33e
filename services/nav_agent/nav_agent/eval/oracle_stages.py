"""The reasoner client of the stage oracles (`oracle-region-rooms`, `oracle-openings`,
`oracle-map-rooms`, `nav_agent.stage_oracles`): the truth from the scene, everything else from
the service.

`StageOracleClient` answers `region_rooms`, `room_beyond` and `cell_rooms` from the true room
polygons
(`OracleBeyondReasoner`, told the scene and episode by `begin_episode`), and passes every
other call (POST /affinity for M(target), /room-adjacency for the door prior, /info) to the
run's own reasoner client: the service at --reasoner-url or the in-process reasoner.
"""

from __future__ import annotations

from typing import Any

from nav_agent.contracts import ReasonerClient
from nav_agent.eval.oracle_beyond import OracleBeyondReasoner
from nav_agent.sim import Episode, Scene


class StageOracleClient:
    """The service client with the oracle's `region_rooms` / `room_beyond` beside it."""

    def __init__(self, service: ReasonerClient, oracle: OracleBeyondReasoner | None = None):
        self.service = service
        self.oracle = oracle or OracleBeyondReasoner()

    def begin_episode(self, scene: Scene, episode: Episode) -> None:
        self.oracle.begin_episode(scene, episode)

    def region_rooms(self, body: dict[str, Any]) -> dict[str, Any]:
        return self.oracle.region_rooms(body)

    def room_beyond(self, body: dict[str, Any]) -> dict[str, Any]:
        return self.oracle.room_beyond(body)

    def cell_rooms(self, body: dict[str, Any]) -> dict[str, Any]:
        return self.oracle.cell_rooms(body)

    def __getattr__(self, name: str) -> Any:  # affinity, room_adjacency, info, close, ...
        if name.startswith("__") or name in ("service", "oracle"):  # copy / unpickle
            raise AttributeError(name)
        return getattr(self.service, name)
