"""The openai backend against a real (fake) engine on a loopback socket that goes slow and
then down: requests get 503 + Retry-After within the backend's timeout, never 500 and never
a hang, and the service recovers when the engine answers again. (tests/room_reasoner covers
the same with an in-memory transport; here the timeouts are real socket timeouts.)"""

from __future__ import annotations

import json
import re
import threading
import time
from collections.abc import Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest
from fastapi.testclient import TestClient

from room_reasoner.config import Settings
from room_reasoner.http import create_app
from room_reasoner.runtime.backends.openai import OpenAIBackend

# The backend's per-request timeout in this test (s) and the engine's slow-mode delay.
TIMEOUT_S = 0.3
SLOW_S = 1.5


class Engine:
    """State of the fake vLLM: answer normally, slowly, or fail with 503."""

    delay_s = 0.0
    status = 200


def vllm_choice(index: int, text: str) -> dict:
    """One echo+logprobs choice: word-level tokens, log-probability -0.1 per character."""
    spans = [(m.start(), m.end()) for m in re.finditer(r"\s*\S+", text)]
    lps = [None] + [-0.1 * (e - s) for s, e in spans[1:]]
    return {
        "index": index,
        "text": text,
        "logprobs": {"text_offset": [s for s, _ in spans], "token_logprobs": lps},
        "finish_reason": "length",
    }


class Handler(BaseHTTPRequestHandler):
    def do_POST(self) -> None:
        body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
        time.sleep(Engine.delay_s)
        if Engine.status != 200:
            self.send_response(Engine.status)
            self.end_headers()
            return
        data = {"choices": [vllm_choice(i, t) for i, t in enumerate(body["prompt"])]}
        payload = json.dumps(data).encode()
        try:
            self.send_response(200)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(payload)))
            self.end_headers()
            self.wfile.write(payload)
        except (BrokenPipeError, ConnectionResetError):  # the client timed out and left
            pass

    def log_message(self, *args: object) -> None:
        pass


@pytest.fixture
def engine_url() -> Iterator[str]:
    Engine.delay_s, Engine.status = 0.0, 200
    server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}"
    server.shutdown()
    server.server_close()


def test_slow_then_down_engine_gives_503_and_recovers(engine_url: str) -> None:
    settings = Settings(backend="openai", model="fake", retry_after_s=1, rate_limit_rps=0)
    backend = OpenAIBackend(
        engine_url, "fake", timeout_s=TIMEOUT_S, retries=1, retry_after_s=settings.retry_after_s
    )
    app = create_app(settings, backend=backend, load_in_background=False)
    with TestClient(app, raise_server_exceptions=False) as client:
        ok = client.post("/room-distribution", json={"frontiers": [{"objects": ["sofa"]}]})
        assert ok.status_code == 200, ok.text
        Engine.delay_s = SLOW_S
        start = time.monotonic()
        slow = client.post("/room-distribution", json={"frontiers": [{"objects": ["desk"]}]})
        took = time.monotonic() - start
        assert slow.status_code == 503 and slow.headers["Retry-After"] == "1", slow.text
        assert slow.json()["error"]["code"] == "backend_unavailable"
        assert "timed out" in slow.json()["error"]["message"].lower()
        assert took < 2 * (TIMEOUT_S + 0.5), "two attempts bounded by the timeout"
        Engine.delay_s, Engine.status = 0.0, 503
        down = client.post("/affinity", json={"target": "bed", "frontiers": [{"objects": ["x"]}]})
        assert down.status_code == 503 and "Traceback" not in down.text
        Engine.status = 200  # the engine is back: the same request now succeeds
        back = client.post("/room-distribution", json={"frontiers": [{"objects": ["desk"]}]})
        assert back.status_code == 200, back.text
        assert sum(back.json()["distributions"][0]) == pytest.approx(1.0)
