"""Backend selection and the hf backend loading a local folder."""

from __future__ import annotations

import pytest

from room_reasoner.config import Settings
from room_reasoner.errors import BackendConfigError
from room_reasoner.inprocess import InProcessReasoner
from room_reasoner.runtime.backends import factory as backends
from room_reasoner.runtime.backends.factory import (
    HFBackend,
    OpenAIBackend,
    PackagedBackend,
    build_backend,
)


def test_auto_prefers_cached_gpt2_else_packaged(monkeypatch, tmp_path) -> None:
    monkeypatch.setattr(backends, "in_local_hf_cache", lambda model: True)
    chosen = build_backend(Settings(backend="auto", cache_dir=tmp_path))
    assert isinstance(chosen, HFBackend) and not isinstance(chosen, PackagedBackend)
    assert chosen.model_id == "gpt2" and chosen.local_files_only  # never downloads
    monkeypatch.setattr(backends, "in_local_hf_cache", lambda model: False)
    chosen = build_backend(Settings(backend="auto", cache_dir=tmp_path))
    assert isinstance(chosen, PackagedBackend) and chosen.cache_dir == tmp_path


def test_explicit_backends(monkeypatch) -> None:
    monkeypatch.setattr(backends, "in_local_hf_cache", lambda model: False)
    hf = build_backend(Settings(backend="hf", model="some/model"))
    assert isinstance(hf, HFBackend) and hf.model_id == "some/model"
    assert not hf.local_files_only  # the user named a hub model: download allowed
    remote = build_backend(Settings(backend="openai", model="m", openai_base_url="http://x:1/"))
    assert isinstance(remote, OpenAIBackend) and remote.base_url == "http://x:1"
    with pytest.raises(BackendConfigError, match="needs --model"):
        build_backend(Settings(backend="openai"))


def test_hf_backend_from_local_folder(tiny_gpt2, tmp_path) -> None:
    model, tokenizer = tiny_gpt2
    model.save_pretrained(tmp_path)
    tokenizer.save_pretrained(tmp_path)
    settings = Settings(backend="hf", model=str(tmp_path), torch_threads=1)
    reasoner = InProcessReasoner(settings)
    try:
        out = reasoner.affinity({"target": "bed", "frontiers": [{"objects": ["bed"]}]})
        assert out["backend"] == "hf" and out["model"] == str(tmp_path)
        assert reasoner.info()["ready"]
    finally:
        reasoner.close()


def test_hf_backend_missing_model_is_a_clear_error(tmp_path) -> None:
    backend = HFBackend(str(tmp_path / "nowhere"), local_files_only=True)
    with pytest.raises(BackendConfigError, match="cannot load Hugging Face model"):
        backend.load()
