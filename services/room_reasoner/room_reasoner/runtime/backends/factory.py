"""The factory that builds the scoring backend of the Settings."""

from __future__ import annotations

import logging

from room_reasoner.config import DEFAULT_EMBEDDING_MODEL, REFERENCE_MODEL, Settings
from room_reasoner.errors import BackendConfigError
from room_reasoner.runtime.backends.base import ScoringBackend
from room_reasoner.runtime.backends.hf import HFBackend, in_local_hf_cache
from room_reasoner.runtime.backends.openai import OpenAIBackend
from room_reasoner.runtime.backends.packaged import PackagedBackend

log = logging.getLogger(__name__)


def build_backend(settings: Settings) -> ScoringBackend:
    """Backend for the settings (not loaded yet; call .load()).

    auto: GPT-2 when it is in the local HF cache (never downloads), else the packaged SmolLM2.
    hf: settings.model (default gpt2), from the local cache or downloaded.
    embedding: a packaged sentence-embedding model (settings.model names it, default
    DEFAULT_EMBEDDING_MODEL; runtime.backends.packaged_embeddings), or settings.model as a local
    folder of a sentence-transformers model with mean pooling.
    """
    threads = settings.resolved_torch_threads()
    batch = settings.max_batch_sentences
    if settings.backend_name == "auto":
        model = settings.model or REFERENCE_MODEL
        if in_local_hf_cache(model):
            log.info("backend auto: %s found in the local Hugging Face cache", model)
            return HFBackend(
                model,
                device=settings.device,
                max_batch=batch,
                local_files_only=True,
                torch_threads=threads,
            )
        log.info("backend auto: %s not in the local cache; using the packaged model", model)
        return PackagedBackend(
            settings.cache_dir, device=settings.device, max_batch=batch, torch_threads=threads
        )
    if settings.backend_name == "packaged":
        return PackagedBackend(
            settings.cache_dir, device=settings.device, max_batch=batch, torch_threads=threads
        )
    if settings.backend_name == "hf":
        model = settings.model or REFERENCE_MODEL
        return HFBackend(
            model,
            device=settings.device,
            max_batch=batch,
            local_files_only=not settings.allow_download or in_local_hf_cache(model),
            torch_threads=threads,
        )
    if settings.backend_name == "embedding":
        return _embedding_backend(settings, threads)
    if settings.backend_name == "openai":
        if not settings.model:
            raise BackendConfigError("backend openai needs --model (the served model name)")
        return OpenAIBackend(
            settings.openai_base_url,
            settings.model,
            api_key=settings.openai_api_key,
            timeout_s=settings.openai_timeout_s,
            retries=settings.openai_retries,
            retry_after_s=settings.retry_after_s,
        )
    raise BackendConfigError(f"unknown backend {settings.backend_name!r}")


def _embedding_backend(settings: Settings, threads: int) -> ScoringBackend:
    """A packaged sentence-embedding model by name (default DEFAULT_EMBEDDING_MODEL), or
    settings.model as a local model folder."""
    from pathlib import Path

    from room_reasoner.runtime.backends.embedding import EmbeddingBackend
    from room_reasoner.runtime.backends.packaged_embeddings import MODEL_NAMES

    name = settings.model or DEFAULT_EMBEDDING_MODEL
    if name in MODEL_NAMES:
        return EmbeddingBackend(
            None,
            model_name=name,
            cache_dir=settings.cache_dir,
            device=settings.device,
            torch_threads=threads,
        )
    folder = Path(name).expanduser()
    if not folder.is_dir():
        raise BackendConfigError(
            f"backend embedding: --model must be one of the packaged models {list(MODEL_NAMES)} "
            f"or a local model folder, got {settings.model!r}"
        )
    return EmbeddingBackend(folder, device=settings.device, torch_threads=threads)
