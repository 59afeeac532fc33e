"""In-process use of the reasoner (docs/ARCHITECTURE.md contract 3).

`InProcessReasoner(settings)` loads the model at construction and offers
`.room_distribution(body)` and `.affinity(body)` taking and returning exactly the JSON bodies
of the HTTP endpoints, with the same validation (a ReasonerError carrying `.status` and
`.message`) and the same cache.
"""

from __future__ import annotations

from typing import Any

from room_reasoner.backends.base import ScoringBackend
from room_reasoner.config import Settings
from room_reasoner.errors import ReasonerError
from room_reasoner.service import ReasonerService

__all__ = ["InProcessReasoner", "ReasonerError"]


class InProcessReasoner:
    def __init__(
        self, settings: Settings | None = None, *, backend: ScoringBackend | None = None
    ) -> None:
        self.service = ReasonerService(settings or Settings.from_env(), backend)
        self.service.start(background=False)

    def room_distribution(self, body: dict[str, Any]) -> dict[str, Any]:
        return self.service.room_distribution(body)

    def affinity(self, body: dict[str, Any]) -> dict[str, Any]:
        return self.service.affinity(body)

    def info(self) -> dict[str, Any]:
        return self.service.info()

    def close(self) -> None:
        self.service.close()

    def __enter__(self) -> InProcessReasoner:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
