"""The Ray Serve deployment of the reasoner app, on the session's local Ray instance."""

from __future__ import annotations

import asyncio
import gc
import math
import socket
import time
import zlib
from collections.abc import Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import httpx
import pytest

from room_reasoner.backends.base import ScoringBackend
from room_reasoner.prompts import Prompt
from room_reasoner.scoring import PromptScore

pytestmark = pytest.mark.ray

ray_serve = pytest.importorskip("room_reasoner.ray_serve")

# Seconds the test waits for the proxy to route to started replicas.
READY_TIMEOUT_S = 60.0
BODY = {"frontiers": [{"objects": ["bed", "lamp"]}, {"objects": ["toilet", "sink"]}]}


class FakeBackend(ScoringBackend):
    """A tiny deterministic LM: scores depend only on the prompt's text (crc32, not hash(),
    so every replica process gives the same numbers)."""

    name = "fake"

    def __init__(self, fail_load: bool = False) -> None:
        self.fail_load = fail_load
        self.loaded = False

    @property
    def model_id(self) -> str:
        return "fake-lm"

    def load(self) -> None:
        if self.fail_load:
            raise RuntimeError("fake load failure")
        self.loaded = True

    def score(self, prompts: Sequence[Prompt]) -> list[PromptScore]:
        out = []
        for p in prompts:
            words = p.text.split()
            cont = p.continuation.split()
            total = -sum(1.0 + zlib.crc32(w.encode()) % 97 / 10.0 for w in words)
            cont_lp = -sum(1.0 + zlib.crc32((p.prefix + w).encode()) % 89 / 10.0 for w in cont)
            out.append(PromptScore(total, len(words), cont_lp, max(1, len(cont))))
        return out


def fake_backend() -> ScoringBackend:
    return FakeBackend()


def failing_backend() -> ScoringBackend:
    return FakeBackend(fail_load=True)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


async def _replica(factory: Any) -> Any:
    cls = ray_serve.ReasonerDeployment
    obj = object.__new__(cls)
    await cls.__init__(obj, {"backend": "packaged"}, factory)
    return obj


# Outside Ray nobody awaits the ingress wrapper's async __del__; that is expected here.
UNAWAITED_DEL = "ignore:coroutine .*__del__.* was never awaited:RuntimeWarning"


@pytest.mark.filterwarnings(UNAWAITED_DEL)
def test_replica_health_check_follows_readyz() -> None:
    async def scenario() -> None:
        replica = await _replica(fake_backend)
        await replica.check_health()  # loaded and warmed in the constructor
        replica._app.state.service._ready.clear()  # e.g. the engine went away
        with pytest.raises(RuntimeError, match="/readyz answered 503"):
            await replica.check_health()
        await replica._probe.aclose()
        replica._app.state.service.close()

    asyncio.run(scenario())
    gc.collect()  # collect the replica here, under this test's warning filter


@pytest.mark.filterwarnings(UNAWAITED_DEL)
def test_replica_start_fails_when_the_model_cannot_load() -> None:
    with pytest.raises(RuntimeError, match="fake load failure"):
        asyncio.run(_replica(failing_backend))
    gc.collect()


def test_bad_settings_fail_in_the_driver() -> None:
    with pytest.raises(ValueError, match="unknown reasoner settings"):
        ray_serve.reasoner_app({"bakend": "hf"})
    with pytest.raises(ValueError, match="backend must be one of"):
        ray_serve.reasoner_app({"backend": "nope"})
    with pytest.raises(ValueError, match="replicas"):
        ray_serve.reasoner_app({}, replicas=0)
    with pytest.raises(ValueError, match="unknown argument"):
        ray_serve.build_app({"replica": "2"})
    with pytest.raises(ValueError, match="max_batch_sentences"):
        ray_serve.build_app({"max_batch_sentences": "many"})


@pytest.fixture(scope="module")
def served(ray_executor: Any) -> Iterator[str]:
    from ray import serve

    port = _free_port()
    serve.start(http_options={"host": "127.0.0.1", "port": port})
    app = ray_serve.reasoner_app(
        {"backend": "packaged"}, replicas=2, cpus_per_replica=0.5, backend_factory=fake_backend
    )
    serve.run(app, name="hro-test", route_prefix="/")
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + READY_TIMEOUT_S
    while time.monotonic() < deadline:
        try:
            if httpx.get(f"{url}/readyz", timeout=5).status_code == 200:
                break
        except httpx.HTTPError:
            pass
        time.sleep(0.5)
    try:
        yield url
    finally:
        serve.shutdown()


def test_two_replicas_run(served: str) -> None:
    from ray import serve

    status = serve.status().applications["hro-test"]
    assert status.status == "RUNNING"
    replicas = status.deployments["ReasonerDeployment"].replica_states
    assert replicas.get("RUNNING") == 2, replicas


def test_served_app_answers_like_the_service(served: str) -> None:
    assert httpx.get(f"{served}/readyz", timeout=10).json() == {"status": "ready"}
    info = httpx.get(f"{served}/info", timeout=10).json()
    assert (info["backend"], info["model"]) == ("fake", "fake-lm")
    resp = httpx.post(f"{served}/room-distribution", json=BODY, timeout=30)
    assert resp.status_code == 200, resp.text
    dists = resp.json()["distributions"]
    assert len(dists) == 2 and all(math.isclose(sum(d), 1.0, abs_tol=1e-6) for d in dists)
    # The app's own validation and error envelope pass through Ray Serve unchanged.
    bad = httpx.post(f"{served}/room-distribution", json={"frontiers": []}, timeout=10)
    assert bad.status_code == 422
    assert bad.json()["error"]["code"] == "validation_error"


def test_concurrent_requests_get_the_same_answer_from_any_replica(served: str) -> None:
    def ask(i: int) -> list[list[float]]:
        body = {"frontiers": [{"objects": ["sofa", "tv", f"plant {i % 4}"]}]}
        resp = httpx.post(f"{served}/room-distribution", json=body, timeout=30)
        assert resp.status_code == 200, resp.text
        return resp.json()["distributions"]

    with ThreadPoolExecutor(max_workers=8) as pool:
        answers = list(pool.map(ask, range(32)))
    for i, answer in enumerate(answers):
        assert answer == answers[i % 4]
    assert answers[0] != answers[1]  # the object list matters
