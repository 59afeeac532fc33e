"""The openai backend against a fake vLLM /v1/completions (echo + logprobs, real shape)."""

from __future__ import annotations

import json
import time

import httpx
import pytest
from fastapi.testclient import TestClient

from room_reasoner.config import Settings
from room_reasoner.domain.prompts import room_prompt
from room_reasoner.errors import BackendConfigError, BackendUnavailable
from room_reasoner.http import create_app
from room_reasoner.runtime.backends.openai import OpenAIBackend


def fake_logprob(token: str) -> float:
    """Deterministic stand-in for a model: longer tokens are less likely."""
    return -0.25 * len(token) - 0.5


class FakeVLLM:
    """Answers like vLLM's OpenAI server for echo=true, logprobs=0, max_tokens=0."""

    def __init__(self, tokenizer) -> None:
        self.tokenizer = tokenizer
        self.mode = "ok"  # ok | down | timeout | llamacpp | error500
        self.requests: list[dict] = []

    def __call__(self, request: httpx.Request) -> httpx.Response:
        if self.mode == "down":
            raise httpx.ConnectError("connection refused", request=request)
        if self.mode == "timeout":
            raise httpx.ReadTimeout("timed out", request=request)
        if self.mode == "error500":
            return httpx.Response(500, json={"object": "error", "message": "engine dead"})
        body = json.loads(request.content)
        self.requests.append(body)
        assert request.url.path == "/v1/completions"
        assert body["echo"] is True and body["max_tokens"] == 0 and body["logprobs"] == 0
        choices = []
        for i, text in enumerate(body["prompt"]):
            enc = self.tokenizer(text, return_offsets_mapping=True)
            tokens = [text[s:e] for s, e in enc["offset_mapping"]]
            lps = [None] + [fake_logprob(t) for t in tokens[1:]]
            logprobs = {
                "text_offset": [s for s, _ in enc["offset_mapping"]],
                "token_logprobs": lps,
                "tokens": tokens,
                "top_logprobs": [None]
                + [{t: lp} for t, lp in zip(tokens[1:], lps[1:], strict=True)],
            }
            if self.mode == "llamacpp":  # generates text, no prompt logprobs
                logprobs = None
            choices.append(
                {
                    "index": i,
                    "text": text,
                    "logprobs": logprobs,
                    "finish_reason": "length",
                    "stop_reason": None,
                    "prompt_logprobs": None,
                }
            )
        return httpx.Response(
            200,
            json={
                "id": "cmpl-fake",
                "object": "text_completion",
                "created": 0,
                "model": body["model"],
                "choices": choices,
                "usage": {"prompt_tokens": 1, "total_tokens": 1, "completion_tokens": 0},
            },
        )


@pytest.fixture
def fake(tiny_gpt2) -> FakeVLLM:
    return FakeVLLM(tiny_gpt2[1])


def make_backend(fake: FakeVLLM, retries: int = 0) -> OpenAIBackend:
    return OpenAIBackend(
        "http://vllm.test:8000",
        "fake-model",
        retries=retries,
        retry_after_s=1,
        transport=httpx.MockTransport(fake),
    )


def test_scores_follow_the_returned_logprobs(fake, tiny_gpt2) -> None:
    backend = make_backend(fake)
    backend.load()
    prompt = room_prompt(("bed", "lamp"), "dining room")
    (score,) = backend.score([prompt])
    offsets = tiny_gpt2[1](prompt.text, return_offsets_mapping=True)["offset_mapping"]
    tokens = [prompt.text[s:e] for s, e in offsets]
    assert score.total_tokens == len(tokens) - 1
    assert score.total_logprob == pytest.approx(sum(fake_logprob(t) for t in tokens[1:]))
    cont = [t for (s, e), t in zip(offsets, tokens, strict=True) if e > len(prompt.prefix)]
    assert [t.strip() for t in cont] == ["dining", "room", "."]
    assert score.cont_logprob == pytest.approx(sum(fake_logprob(t) for t in cont))


def test_app_serves_through_the_remote_engine(fake) -> None:
    app = create_app(
        Settings(backend="openai", model="fake-model", retry_after_s=1),
        backend=make_backend(fake),
        load_in_background=False,
    )
    with TestClient(app) as client:
        data = client.post("/affinity", json={"target": "bed", "frontiers": [{"objects": ["bed"]}]})
        assert data.status_code == 200, data.text
        assert data.json()["backend"] == "openai" and data.json()["model"] == "fake-model"
        assert client.get("/info").json()["device"] == "remote"
        # the remote goes down: 503 with Retry-After, never 500
        for mode in ("down", "timeout", "error500"):
            fake.mode = mode
            resp = client.post("/room-distribution", json={"frontiers": [{"objects": [mode]}]})
            assert resp.status_code == 503, (mode, resp.text)
            assert resp.headers["Retry-After"] == "1"
            assert resp.json()["error"]["code"] == "backend_unavailable"
        fake.mode = "ok"
        resp = client.post("/room-distribution", json={"frontiers": [{"objects": ["sofa"]}]})
        assert resp.status_code == 200


def test_retries_then_gives_up(fake) -> None:
    backend = make_backend(fake, retries=2)
    fake.mode = "down"
    start = time.perf_counter()
    with pytest.raises(BackendUnavailable, match="after 3 attempts"):
        backend.score([room_prompt(("bed",), "bedroom")])
    assert time.perf_counter() - start >= 0.5  # backoff 0.2 s + 0.4 s


def test_engine_without_prompt_logprobs_is_refused_at_start(fake) -> None:
    fake.mode = "llamacpp"
    with pytest.raises(BackendConfigError, match=r"llama\.cpp server and Ollama"):
        make_backend(fake).load()


def test_unreachable_at_start_becomes_ready_when_engine_comes_up(fake) -> None:
    fake.mode = "down"
    app = create_app(
        Settings(backend="openai", model="fake-model", retry_after_s=1),
        backend=make_backend(fake),
    )
    with TestClient(app) as client:
        svc = app.state.service
        for _ in range(100):
            if svc.load_error:
                break
            time.sleep(0.02)
        resp = client.get("/readyz")
        assert resp.status_code == 503 and resp.headers["Retry-After"] == "1"
        assert "unavailable" in resp.json()["error"]["message"]
        fake.mode = "ok"
        assert svc.wait_ready(10)
        assert client.get("/readyz").status_code == 200


def test_remote_backend_does_not_load_torch() -> None:
    """The remote backend and the reasoner's domain work without torch (a fresh interpreter,
    so modules the test session already imported do not count)."""
    import subprocess
    import sys

    code = (
        "import sys, room_reasoner.runtime.backends.openai, room_reasoner.domain.reasoner; "
        "print('torch' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False", out.stderr
