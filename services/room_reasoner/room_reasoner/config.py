"""Typed service settings, read from HRO_* environment variables or given directly."""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Literal, get_args

BackendName = Literal["auto", "hf", "packaged", "openai", "embedding"]
ScoringMode = Literal[
    "object_nb", "object_nb_prefix", "sentence_mean", "room_loglik", "room_mean", "calibrated"
]

BACKENDS: tuple[str, ...] = get_args(BackendName)
SCORING_MODES: tuple[str, ...] = get_args(ScoringMode)

# Default scoring mode: object_nb, per-object LM scores combined by naive Bayes with one fitted
# temperature (equations.object_nb_score). Chosen by the room-classifier study
# (bench/eval_room_classifiers.py, docs/results/2026-12-16-room-classifier-study) on its
# tuning rooms only
# (procthor-large train + procthor-dev train, mean top-1 over 4 set views) among candidates
# with <= 8 fitted numbers and a request time <= 1.25x the old default's; the old default
# `calibrated` (chosen on navigation results) stays selectable. The paper's setting is
# GPT-2 + sentence_mean (--backend hf --model gpt2 --scoring sentence_mean).
DEFAULT_SCORING: ScoringMode = "object_nb"
# Modes whose scores the embedding backend can produce (it has no token log-likelihoods).
EMBEDDING_SCORING_MODES: tuple[str, ...] = ("object_nb",)
# Modes that read each room's first token from the next-token distribution after one pass
# over the prefix (object_nb_prefix: object_nb's table from "A {o} is usually found in the"
# alone, docs/SERVICE.md); only the local torch backends can (a remote completions API
# returns prompt log-probabilities of the tokens sent, not a next-token distribution).
PREFIX_ONLY_SCORING_MODES: tuple[str, ...] = ("object_nb_prefix",)
PREFIX_ONLY_BACKENDS: tuple[str, ...] = ("auto", "hf", "packaged")
# Default backend: embedding with all-mpnet-base-v2 (offline, packaged), chosen by the
# real-room study (bench/eval_real_rooms.py, docs/results/2026-12-22-real-room-scoring/) on
# the real tuning buildings and the ProcTHOR agent tuning views, by the rule written before
# the run (PROTOCOL.md there): the best mean tuning top-1 among candidates that recall each of
# the 7 rooms at >= 0.40 on real tuning rooms. "auto" picks a causal LM (GPT-2 when cached,
# else the packaged SmolLM2), the paper's kind of model.
DEFAULT_BACKEND: BackendName = "embedding"
# The packaged sentence-embedding model of backend embedding when --model names none
# (runtime.backends.packaged_embeddings.MODEL_NAMES).
DEFAULT_EMBEDDING_MODEL = "all-mpnet-base-v2"
# The reference model of the paper; used by backend "auto" when it is in the local HF cache.
REFERENCE_MODEL = "gpt2"
# Seven room types of the paper (candidate set R).
DEFAULT_ROOMS: tuple[str, ...] = (
    "living room",
    "bedroom",
    "bathroom",
    "kitchen",
    "dining room",
    "office",
    "hallway",
)
# Six ObjectNav goal categories in benchmark order (docs/ARCHITECTURE.md contract 1).
DEFAULT_GOALS: tuple[str, ...] = ("chair", "sofa", "potted plant", "bed", "toilet", "tv")

# Number of per-frontier distributions kept in the LRU cache.
DEFAULT_CACHE_SIZE = 4096
# Most sentences scored in one forward pass (bounds memory: 256 x ~40 tokens is small).
DEFAULT_MAX_BATCH_SENTENCES = 256
# How long the micro-batcher waits for more requests after the first one (milliseconds).
DEFAULT_BATCH_WINDOW_MS = 2.0
# Most scoring jobs waiting for the model; beyond it requests get 429 + Retry-After.
DEFAULT_MAX_QUEUE = 64
# Queue-wait deadline (milliseconds): a scoring job not expected to start within it is refused
# with 429 + Retry-After, one still waiting at it is answered 503 unscored. Chosen from the
# load test (docs/SERVICE.md, "Limits"): a cold 4-frontier request takes ~0.5-1 s
# of forward pass on the shared 2-core CPU, so 2 s admits a queue of about 2-4 such requests
# and keeps an admitted request's answer within ~2 s plus its own batch.
DEFAULT_MAX_QUEUE_WAIT_MS = 2000.0
# Torch intra-op threads; 0 = half the CPUs (at least 1, at most 4): the rest is left to the
# HTTP server and to an agent on the same machine; oversubscribed threads slow small models.
DEFAULT_TORCH_THREADS = 0
MAX_DEFAULT_TORCH_THREADS = 4
# Remote (openai) backend: per-request timeout (s) and retries after a failed request.
DEFAULT_OPENAI_TIMEOUT_S = 10.0
DEFAULT_OPENAI_RETRIES = 2
# Seconds a client is told to wait (Retry-After) when the model is loading or the queue is full.
DEFAULT_RETRY_AFTER_S = 2
# Per-client rate limit (token bucket per client IP): sustained requests per second and the
# burst a client may save up; 0 rps disables it. An agent sends about one request per
# decision (a few per second at most), so 50/s only stops a runaway or hostile client.
DEFAULT_RATE_LIMIT_RPS = 50.0
DEFAULT_RATE_LIMIT_BURST = 100


def default_cache_dir() -> Path:
    """Where converted model copies live: $HRO_CACHE_DIR or ~/.cache/hro."""
    env = os.environ.get("HRO_CACHE_DIR")
    return Path(env).expanduser() if env else Path.home() / ".cache" / "hro"


class SettingsError(ValueError):
    """A setting has an invalid value; the message names the setting."""


@dataclass(frozen=True)
class Settings:
    # None: DEFAULT_BACKEND for the object_nb mode, "auto" (a causal LM) for the LM-only modes
    # (`backend_name`), so `--scoring calibrated` alone still gets a model that can score it.
    backend: BackendName | None = None
    # hf: model id or local folder (default gpt2); openai: served model name; packaged: unused.
    model: str | None = None
    scoring: ScoringMode = DEFAULT_SCORING
    device: str = "cpu"
    torch_threads: int = DEFAULT_TORCH_THREADS
    cache_size: int = DEFAULT_CACHE_SIZE
    max_batch_sentences: int = DEFAULT_MAX_BATCH_SENTENCES
    batch_window_ms: float = DEFAULT_BATCH_WINDOW_MS
    max_queue: int = DEFAULT_MAX_QUEUE
    max_queue_wait_ms: float = DEFAULT_MAX_QUEUE_WAIT_MS
    retry_after_s: int = DEFAULT_RETRY_AFTER_S
    cache_dir: Path = field(default_factory=default_cache_dir)
    openai_base_url: str = "http://127.0.0.1:8001"
    openai_api_key: str | None = field(default=None, repr=False)
    openai_timeout_s: float = DEFAULT_OPENAI_TIMEOUT_S
    openai_retries: int = DEFAULT_OPENAI_RETRIES
    # Allow downloading a hub model (only when the user names one with backend "hf").
    allow_download: bool = True
    # When set (HRO_API_KEY / --api-key), every endpoint except /healthz and /readyz needs
    # X-API-Key or Authorization: Bearer with this key (401 otherwise). Kept out of repr.
    api_key: str | None = field(default=None, repr=False)
    rate_limit_rps: float = DEFAULT_RATE_LIMIT_RPS
    rate_limit_burst: int = DEFAULT_RATE_LIMIT_BURST
    # Browser origins allowed by CORS (HRO_CORS_ORIGINS, comma-separated, `*` for any); unset:
    # no CORS headers at all.
    cors_origins: str | None = None
    # M(target) from the knowledge base where it has the target (the default); off
    # (HRO_KNOWLEDGE_BASE=off, `serve --no-knowledge-base`) derives M(target) with the LM for
    # every target (target_rooms_source "language_model"), to measure the LM alone.
    knowledge_base: bool = True
    # Embedding backend: add the label weights fitted on real homes to the room query (the
    # default; domain.calibration.LABEL_WEIGHTED); off (HRO_LABEL_WEIGHTS=off, `serve
    # --no-label-weights`) serves the zero-shot embedding scores with fitted offsets only.
    label_weights: bool = True
    # object_nb: keep the per-object score table on disk under cache_dir/score_tables (keyed
    # by backend, model, revision and template), so each object is scored once per model.
    score_tables: bool = True

    @property
    def backend_name(self) -> BackendName:
        """The backend that serves: the one set, else the default for the scoring mode."""
        if self.backend is not None:
            return self.backend
        return DEFAULT_BACKEND if self.scoring in EMBEDDING_SCORING_MODES else "auto"

    def __post_init__(self) -> None:
        if self.backend is not None and self.backend not in BACKENDS:
            raise SettingsError(f"backend must be one of {list(BACKENDS)}, got {self.backend!r}")
        if self.scoring not in SCORING_MODES:
            raise SettingsError(
                f"scoring must be one of {list(SCORING_MODES)}, got {self.scoring!r}"
            )
        if self.backend_name == "embedding" and self.scoring not in EMBEDDING_SCORING_MODES:
            raise SettingsError(
                f"backend embedding supports scoring {list(EMBEDDING_SCORING_MODES)} only "
                f"(no token log-likelihoods), got {self.scoring!r}"
            )
        if (
            self.scoring in PREFIX_ONLY_SCORING_MODES
            and self.backend_name not in PREFIX_ONLY_BACKENDS
        ):
            raise SettingsError(
                f"scoring {self.scoring!r} (prefix-only: one pass over each prompt's prefix, "
                f"the rooms' first tokens read from its next-token distribution) needs a local "
                f"torch backend {list(PREFIX_ONLY_BACKENDS)}, got backend {self.backend_name!r}; "
                "use scoring object_nb there"
            )
        for name in ("cache_size", "max_batch_sentences", "max_queue"):
            if getattr(self, name) < 1:
                raise SettingsError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.torch_threads < 0:
            raise SettingsError(f"torch_threads must be >= 0, got {self.torch_threads}")
        if self.rate_limit_rps < 0 or self.rate_limit_burst < 1:
            raise SettingsError(
                "rate_limit_rps must be >= 0 (0 = off) and rate_limit_burst >= 1, got "
                f"{self.rate_limit_rps}, {self.rate_limit_burst}"
            )
        if self.api_key is not None and not self.api_key.strip():
            raise SettingsError("api_key must not be empty (unset HRO_API_KEY to disable it)")
        if not 0 < self.max_queue_wait_ms < float("inf"):
            raise SettingsError(
                f"max_queue_wait_ms must be > 0 and finite, got {self.max_queue_wait_ms}"
            )
        if self.batch_window_ms < 0 or self.openai_timeout_s <= 0 or self.openai_retries < 0:
            raise SettingsError("batch_window_ms, openai_timeout_s, openai_retries out of range")

    def with_overrides(self, **kwargs: Any) -> Settings:
        """Copy with the given non-None fields replaced."""
        return replace(self, **{k: v for k, v in kwargs.items() if v is not None})

    def resolved_torch_threads(self) -> int:
        if self.torch_threads:
            return self.torch_threads
        return max(1, min(MAX_DEFAULT_TORCH_THREADS, (os.cpu_count() or 1) // 2))

    @classmethod
    def from_env(cls, environ: Mapping[str, str] | None = None) -> Settings:
        """Read HRO_<FIELD> variables (e.g. HRO_BACKEND, HRO_SCORING, HRO_OPENAI_BASE_URL)."""
        env = os.environ if environ is None else environ
        kwargs: dict[str, Any] = {}
        for f in fields(cls):
            raw = env.get(f"HRO_{f.name.upper()}")
            if raw is None:
                continue
            try:
                kwargs[f.name] = parse_setting(f.name, raw)
            except ValueError as exc:
                raise SettingsError(f"HRO_{f.name.upper()}={raw!r}: {exc}") from exc
        return cls(**kwargs)


# Text forms of a true boolean setting (any other text is false).
TRUE_WORDS = ("1", "true", "yes", "on")


def parse_setting(name: str, raw: str) -> Any:
    """The value of Settings field `name` from its text form (an HRO_* variable, a Ray Serve
    `key=value` argument): booleans from TRUE_WORDS, numbers, paths with ~ expanded, other
    text as is. Raises ValueError for a number that does not parse."""
    default = getattr(Settings(), name)
    if isinstance(default, bool):
        return raw.strip().lower() in TRUE_WORDS
    if isinstance(default, int | float):
        return type(default)(raw)
    if isinstance(default, Path):
        return Path(raw).expanduser()
    return raw
