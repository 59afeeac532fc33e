"""The packaged offline model: atomic conversion cache, and end-to-end runs with the real
SmolLM2 (slow: loaded once per session by the packaged_backend fixture)."""

from __future__ import annotations

import pytest
import torch
from fastapi.testclient import TestClient
from fp32_tolerance import model_tolerance

from room_reasoner.config import DEFAULT_ROOMS, Settings
from room_reasoner.domain.equations import lm_score
from room_reasoner.domain.prompts import room_prompt
from room_reasoner.http import create_app
from room_reasoner.runtime.backends import packaged
from room_reasoner.runtime.lm_scoring import score_prompts


class _FakeSaver:
    def __init__(self, fail: bool) -> None:
        self.fail = fail
        self.config = type("C", (), {})()

    def save_pretrained(self, folder) -> None:
        (folder / "model.safetensors").write_bytes(b"partial")
        if self.fail:
            raise OSError("disk full")


def test_conversion_is_atomic(tmp_path, monkeypatch) -> None:
    import transformers

    gguf = tmp_path / "pkg" / packaged.GGUF_FILE
    gguf.parent.mkdir()
    gguf.write_bytes(b"gguf")
    monkeypatch.setattr(packaged, "packaged_gguf_path", lambda: gguf)
    fail = {"value": True}
    monkeypatch.setattr(
        transformers.AutoModelForCausalLM,
        "from_pretrained",
        staticmethod(lambda *a, **k: _FakeSaver(fail["value"])),
    )
    monkeypatch.setattr(
        transformers.AutoTokenizer,
        "from_pretrained",
        staticmethod(lambda *a, **k: _FakeSaver(False)),
    )
    cache = tmp_path / "cache"
    with pytest.raises(OSError, match="disk full"):
        packaged.ensure_converted(cache)
    models = cache / "models"
    assert list(models.iterdir()) == []  # no half-written copy, no temp folder left
    fail["value"] = False
    target = packaged.ensure_converted(cache)
    assert target == packaged.converted_dir(cache)
    assert (target / packaged.COMPLETE_MARKER).is_file()
    # a second call reuses the copy without loading anything
    monkeypatch.setattr(transformers.AutoModelForCausalLM, "from_pretrained", None)
    assert packaged.ensure_converted(cache) == target


@pytest.mark.slow
def test_real_model_batched_loss_equals_hf_loss(packaged_backend) -> None:
    model, tokenizer = packaged_backend.model, packaged_backend.tokenizer
    prompts = [
        room_prompt(o, r)
        for o in [("bed", "lamp"), ("toilet", "sink", "bathtub")]
        for r in DEFAULT_ROOMS
    ]
    scores = score_prompts(model, tokenizer, prompts, max_batch=16)
    for prompt, score in zip(prompts[::3], scores[::3], strict=True):
        ids = tokenizer(prompt.text, return_tensors="pt").input_ids
        with torch.inference_mode():
            loss = float(model(input_ids=ids, labels=ids).loss)
        # fp32 rounding of two summation orders (fp32_tolerance): ~1.9e-4 here; on an AMD EPYC
        # the two differ by 1.4e-5 (an absolute 1e-5 failed there), a real bug by > 1e-2.
        tol = model_tolerance(model, -loss, seq_len=ids.shape[1])
        assert lm_score(score, "sentence_mean") == pytest.approx(-loss, abs=tol)


@pytest.mark.slow
def test_real_model_end_to_end(packaged_backend) -> None:
    app = create_app(
        Settings(backend="packaged"), backend=packaged_backend, load_in_background=False
    )
    with TestClient(app) as client:
        body = {
            "target": "toilet",
            "frontiers": [
                {"objects": ["toilet", "sink", "bathtub"]},
                {"objects": ["oven", "refrigerator", "microwave"]},
                {"objects": ["bed", "pillow", "dresser"]},
                {"objects": []},
            ],
        }
        data = client.post("/affinity", json=body).json()
        rooms = data["labels"]
        bathroom = data["distributions"][0]
        assert rooms[max(range(7), key=bathroom.__getitem__)] == "bathroom"
        kitchen = data["distributions"][1]
        assert rooms[max(range(7), key=kitchen.__getitem__)] == "kitchen"
        assert data["normalized"][0] == 1.0  # the bathroom frontier wins for a toilet
        # the paper's sentence-mean puts "dining room" first here; the default mode does not
        bed = client.post("/room-distribution", json={"frontiers": [{"objects": ["bed", "lamp"]}]})
        dist = bed.json()["distributions"][0]
        assert rooms[max(range(7), key=dist.__getitem__)] == "bedroom"
        assert data["model"] == "SmolLM2-135M-Instruct" and data["backend"] == "packaged"
        info = client.get("/info").json()
        assert info["model"] == "SmolLM2-135M-Instruct" and info["revision"]


@pytest.mark.slow
def test_cli_serves_offline_with_the_packaged_model(packaged_backend, tmp_path) -> None:
    """`python -m room_reasoner serve` starts with the packaged model and answers both
    endpoints (the fixture made sure the converted copy exists)."""
    import os
    import socket
    import subprocess
    import sys
    import time

    import httpx

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    env = {**os.environ, "HRO_TORCH_THREADS": "1", "HF_HUB_OFFLINE": "1"}
    cmd = [sys.executable, "-m", "room_reasoner", "serve", "--backend", "packaged"]
    proc = subprocess.Popen(
        [*cmd, "--port", str(port), "--log-level", "warning"],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=open(tmp_path / "serve.log", "w"),  # noqa: SIM115
    )
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline:
            try:
                if httpx.get(f"{base}/readyz", timeout=2).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            assert proc.poll() is None, (tmp_path / "serve.log").read_text()
            time.sleep(0.5)
        else:
            pytest.fail("server did not become ready: " + (tmp_path / "serve.log").read_text())
        frontiers = [{"objects": ["toilet", "sink", "bathtub"]}]
        rd = httpx.post(f"{base}/room-distribution", json={"frontiers": frontiers}, timeout=30)
        assert rd.status_code == 200 and rd.json()["backend"] == "packaged"
        aff = httpx.post(
            f"{base}/affinity", json={"target": "toilet", "frontiers": frontiers}, timeout=30
        )
        assert aff.status_code == 200 and aff.json()["target_rooms"] == ["bathroom"]
    finally:
        proc.terminate()
        proc.wait(10)
