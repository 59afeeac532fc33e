"""ReasonerService: owns the backend, its (background) loading and readiness, and the
reasoner built over it. Shared by the HTTP app and InProcessReasoner (both hand it requests
they validated once), so both give the same answers."""

from __future__ import annotations

import logging
import threading
import time
from typing import Any

from room_reasoner.config import (
    DEFAULT_EMBEDDING_MODEL,
    DEFAULT_GOALS,
    DEFAULT_ROOMS,
    SCORING_MODES,
    Settings,
)
from room_reasoner.domain.calibration import room_calibration
from room_reasoner.domain.prompts import OBJECT_TEMPLATE, ROOM_TEMPLATE
from room_reasoner.domain.reasoner import Reasoner
from room_reasoner.domain.schemas import (
    API_VERSION,
    MAX_BODY_BYTES,
    MAX_FROM_ROOMS,
    MAX_FRONTIERS,
    MAX_GOALS,
    MAX_LABEL_CHARS,
    MAX_OBJECTS_PER_FRONTIER,
    MAX_ROOMS,
    MAX_SEEN_ROOMS,
    AffinityRequest,
    AffinityResponse,
    Frontier,
    RoomAdjacencyRequest,
    RoomAdjacencyResponse,
    RoomDistributionRequest,
    RoomDistributionResponse,
)
from room_reasoner.errors import BackendUnavailable, NotReady
from room_reasoner.runtime.admission import request_deadline
from room_reasoner.runtime.assemble import build_reasoner
from room_reasoner.runtime.backends.base import ScoringBackend
from room_reasoner.runtime.backends.factory import build_backend
from room_reasoner.runtime.metrics import Metrics

log = logging.getLogger(__name__)

# The request answered once at start-up, so the first client does not pay for lazy
# initialisation (and, in the calibrated mode, for the rooms' content-free scores).
WARMUP_REQUEST = RoomDistributionRequest(frontiers=[Frontier(objects=["bed"])])


class ReasonerService:
    def __init__(self, settings: Settings, backend: ScoringBackend | None = None) -> None:
        self.settings = settings
        self.metrics = Metrics()
        self._backend = backend
        self.reasoner: Reasoner | None = None
        self.load_error: str | None = None
        self._ready = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # -- lifecycle ------------------------------------------------------------------------
    @property
    def ready(self) -> bool:
        return self._ready.is_set()

    @property
    def backend(self) -> ScoringBackend | None:
        """The scoring backend (None until it is built at start-up)."""
        return self._backend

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
        reasoner = build_reasoner(self.settings, self._backend, metrics=self.metrics)
        reasoner.room_distribution(WARMUP_REQUEST)
        self.reasoner = reasoner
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
        if self.reasoner is not None:
            self.reasoner.close()
        if self._backend is not None:
            self._backend.close()

    def require_reasoner(self) -> Reasoner:
        """The loaded reasoner; NotReady (503 + Retry-After) while the model loads."""
        if self.reasoner is None or not self.ready:
            why = f" ({self.load_error})" if self.load_error else ""
            raise NotReady(
                f"the model is not loaded yet{why}; retry later",
                retry_after_s=self.settings.retry_after_s,
            )
        return self.reasoner

    # -- operations on validated requests ---------------------------------------------------
    def queue_deadline(self, deadline_ms: int | None, arrival: float | None = None) -> float:
        """Monotonic time by which a request's scoring jobs must start: `arrival` (now by
        default) plus the client's `X-Request-Deadline-Ms`, capped at HRO_MAX_QUEUE_WAIT_MS."""
        budget_ms = self.settings.max_queue_wait_ms
        if deadline_ms is not None:
            budget_ms = min(budget_ms, float(deadline_ms))
        start = time.monotonic() if arrival is None else arrival
        return start + budget_ms / 1000.0

    def room_distribution(
        self, req: RoomDistributionRequest, deadline_ms: int | None = None
    ) -> RoomDistributionResponse:
        deadline = self.queue_deadline(deadline_ms)
        reasoner = self.require_reasoner()
        with request_deadline(deadline):
            return reasoner.room_distribution(req)

    def affinity(self, req: AffinityRequest, deadline_ms: int | None = None) -> AffinityResponse:
        deadline = self.queue_deadline(deadline_ms)
        reasoner = self.require_reasoner()
        with request_deadline(deadline):
            return reasoner.affinity(req)

    def room_adjacency(
        self, req: RoomAdjacencyRequest, deadline_ms: int | None = None
    ) -> RoomAdjacencyResponse:
        deadline = self.queue_deadline(deadline_ms)
        reasoner = self.require_reasoner()
        with request_deadline(deadline):
            return reasoner.room_adjacency(req)

    def label_weights_served(self) -> bool:
        """Whether room queries get fitted label weights: setting label_weights on, the
        embedding backend, and a fit for its model (domain.calibration.room_calibration)."""
        if not (self.settings.label_weights and self.settings.backend_name == "embedding"):
            return False
        backend = self._backend
        model = backend.model_id if backend is not None else self.settings.model
        fit = room_calibration(model or DEFAULT_EMBEDDING_MODEL, True, DEFAULT_EMBEDDING_MODEL)
        return bool(fit.label_weights)

    def info(self) -> dict[str, Any]:
        backend = self._backend
        extra = backend.info() if backend is not None and self.ready else {}
        return {
            "api_version": API_VERSION,
            "backend": backend.name if backend else self.settings.backend_name,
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
            "knowledge_base": self.settings.knowledge_base,
            "label_weights": self.label_weights_served(),
            "partial_view_fit": self.reasoner is not None
            and self.reasoner.partial_view is not None,
            "ready": self.ready,
            "load_error": self.load_error,
            "limits": {
                "max_frontiers": MAX_FRONTIERS,
                "max_objects_per_frontier": MAX_OBJECTS_PER_FRONTIER,
                "max_label_chars": MAX_LABEL_CHARS,
                "max_rooms": MAX_ROOMS,
                "max_goals": MAX_GOALS,
                "max_from_rooms": MAX_FROM_ROOMS,
                "max_seen_rooms": MAX_SEEN_ROOMS,
                "max_body_bytes": MAX_BODY_BYTES,
                "max_queue": self.settings.max_queue,
                "max_queue_wait_ms": int(self.settings.max_queue_wait_ms),
            },
        }
