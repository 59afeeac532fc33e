"""ReasonerService: owns the backend, its (background) loading and readiness, and the engine.
Shared by the HTTP app and InProcessReasoner so both give the same answers."""

from __future__ import annotations

import logging
import threading
import time
from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError

from room_reasoner.backends import build_backend
from room_reasoner.backends.base import ScoringBackend
from room_reasoner.config import DEFAULT_GOALS, DEFAULT_ROOMS, SCORING_MODES, Settings
from room_reasoner.engine import ReasonerEngine
from room_reasoner.errors import (
    BackendUnavailable,
    NotReady,
    RequestValidationFailed,
    format_validation_errors,
)
from room_reasoner.metrics import Metrics
from room_reasoner.prompts import OBJECT_TEMPLATE, ROOM_TEMPLATE
from room_reasoner.schemas import (
    API_VERSION,
    MAX_BODY_BYTES,
    MAX_FRONTIERS,
    MAX_GOALS,
    MAX_LABEL_CHARS,
    MAX_OBJECTS_PER_FRONTIER,
    MAX_ROOMS,
    AffinityRequest,
    RoomDistributionRequest,
)

log = logging.getLogger(__name__)

M = TypeVar("M", bound=BaseModel)


def parse_body(model: type[M], body: Any) -> M:
    """Validate a JSON body; errors become RequestValidationFailed (HTTP 422)."""
    if not isinstance(body, dict):
        raise RequestValidationFailed("invalid request: the body must be a JSON object")
    try:
        return model.model_validate(body)
    except ValidationError as exc:
        message, details = format_validation_errors(exc.errors(include_url=False))
        raise RequestValidationFailed(message, details=details) from None


class ReasonerService:
    def __init__(self, settings: Settings, backend: ScoringBackend | None = None) -> None:
        self.settings = settings
        self.metrics = Metrics()
        self._backend = backend
        self.engine: ReasonerEngine | None = None
        self.load_error: str | None = None
        self._ready = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # -- lifecycle ------------------------------------------------------------------------
    @property
    def ready(self) -> bool:
        return self._ready.is_set()

    def start(self, *, background: bool) -> None:
        if background:
            self._thread = threading.Thread(target=self._load_loop, name="hro-loader", daemon=True)
            self._thread.start()
        else:
            self._load_once()

    def _load_once(self) -> None:
        if self._backend is None:
            self._backend = build_backend(self.settings)
        log.info("loading backend %s, model %s", self._backend.name, self._backend.model_id)
        start = time.perf_counter()
        self._backend.load()
        engine = ReasonerEngine(self.settings, self._backend, metrics=self.metrics)
        engine.warmup()
        self.engine = engine
        self._ready.set()
        self.metrics.ready.set(1)
        log.info(
            "ready in %.1f s: backend=%s model=%s scoring=%s",
            time.perf_counter() - start,
            self._backend.name,
            self._backend.model_id,
            self.settings.scoring,
        )

    def _load_loop(self) -> None:
        while not self._stop.is_set():
            try:
                self._load_once()
                self.load_error = None
                return
            except BackendUnavailable as exc:  # remote engine down: try again later
                self.load_error = exc.message
                log.warning("%s; retrying in %s s", exc.message, self.settings.retry_after_s)
                self._stop.wait(self.settings.retry_after_s)
            except Exception as exc:  # configuration error: stays not ready, says why
                self.load_error = f"{type(exc).__name__}: {exc}"
                log.error("backend failed to load: %s", self.load_error)
                return

    def wait_ready(self, timeout: float | None = None) -> bool:
        return self._ready.wait(timeout)

    def close(self) -> None:
        self._stop.set()
        if self.engine is not None:
            self.engine.close()
        if self._backend is not None:
            self._backend.close()

    def require_engine(self) -> ReasonerEngine:
        if self.engine is None or not self.ready:
            why = f" ({self.load_error})" if self.load_error else ""
            raise NotReady(
                f"the model is not loaded yet{why}; retry later",
                retry_after_s=self.settings.retry_after_s,
            )
        return self.engine

    # -- operations on JSON bodies ---------------------------------------------------------
    def room_distribution(self, body: Any) -> dict[str, Any]:
        req = parse_body(RoomDistributionRequest, body)
        return self.require_engine().room_distribution(req).model_dump(mode="json")

    def affinity(self, body: Any) -> dict[str, Any]:
        req = parse_body(AffinityRequest, body)
        return self.require_engine().affinity(req).model_dump(mode="json")

    def info(self) -> dict[str, Any]:
        backend = self._backend
        extra = backend.info() if backend is not None and self.ready else {}
        return {
            "api_version": API_VERSION,
            "backend": backend.name if backend else self.settings.backend,
            "model": backend.model_id if backend else (self.settings.model or "(resolving)"),
            "revision": extra.get("revision"),
            "dtype": extra.get("dtype"),
            "device": extra.get("device"),
            "scoring": self.settings.scoring,
            "scoring_modes": list(SCORING_MODES),
            "prompt_template": ROOM_TEMPLATE,
            "object_template": OBJECT_TEMPLATE,
            "rooms": list(DEFAULT_ROOMS),
            "goals": list(DEFAULT_GOALS),
            "ready": self.ready,
            "load_error": self.load_error,
            "limits": {
                "max_frontiers": MAX_FRONTIERS,
                "max_objects_per_frontier": MAX_OBJECTS_PER_FRONTIER,
                "max_label_chars": MAX_LABEL_CHARS,
                "max_rooms": MAX_ROOMS,
                "max_goals": MAX_GOALS,
                "max_body_bytes": MAX_BODY_BYTES,
                "max_queue": self.settings.max_queue,
            },
        }
