"""The Ray Serve deployment of the reasoner app, on the session's local Ray instance."""

from __future__ import annotations

import asyncio
import gc
import math
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import httpx
import pytest
from fake_lm import failing_backend, fake_backend

pytest.importorskip("ray", reason="Ray (the [ray] extra) is not installed")
pytest.importorskip("ray.serve", reason="Ray Serve (the [ray] extra) is not installed")

from room_reasoner import ray_serve  # first-party: an import error must fail, not skip

pytestmark = pytest.mark.ray

BODY = {"frontiers": [{"objects": ["bed", "lamp"]}, {"objects": ["toilet", "sink"]}]}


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


def test_cli_rejects_bad_flags_before_starting_ray(capsys: pytest.CaptureFixture[str]) -> None:
    assert ray_serve.main(["--replicas", "0"]) == 2
    assert "replicas must be >= 1" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        ray_serve.main(["--backend", "gpt"])
    assert exc.value.code == 2
    assert "invalid choice: 'gpt'" in capsys.readouterr().err


def _merged_batches(metrics_text: str) -> float:
    """Batched backend calls that served more than one request (from /metrics)."""
    count = single = 0.0
    for line in metrics_text.splitlines():
        if line.startswith("hro_batch_requests_count"):
            count = float(line.split()[-1])
        elif line.startswith('hro_batch_requests_bucket{le="1.0"}'):
            single = float(line.split()[-1])
    return count - single


def test_replicas_micro_batch_concurrent_requests(served: str) -> None:
    def ask(i: int) -> int:
        # Distinct objects: every request misses the cache and reaches the batcher.
        body = {"frontiers": [{"objects": [f"crate {i}", f"box {i}"]}]}
        return httpx.post(f"{served}/room-distribution", json=body, timeout=60).status_code

    with ThreadPoolExecutor(max_workers=16) as pool:
        assert set(pool.map(ask, range(48))) == {200}
    # /metrics is answered by either replica; at least one merged requests into one call.
    merged = [_merged_batches(httpx.get(f"{served}/metrics", timeout=10).text) for _ in range(6)]
    assert max(merged) > 0, merged
