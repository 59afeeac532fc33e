from __future__ import annotations

import threading
import time
from concurrent.futures import ThreadPoolExecutor

import pytest
from fastapi.testclient import TestClient

from room_reasoner.config import Settings
from room_reasoner.domain.prompts import PromptScore, room_prompt
from room_reasoner.errors import QueueFull
from room_reasoner.http import create_app
from room_reasoner.runtime.batcher import MicroBatcher
from room_reasoner.runtime.cache import LRUCache


def fake_score(prompts):
    return [PromptScore(-float(len(p.text)), 10, -1.0, 2) for p in prompts]


def test_concurrent_jobs_share_one_call() -> None:
    gate = threading.Event()
    calls: list[int] = []

    def score(prompts):
        gate.wait(5)  # hold the first call so the others queue up behind it
        calls.append(len(prompts))
        return fake_score(prompts)

    batcher = MicroBatcher(score, max_sentences=256, window_ms=50, max_queue=16, retry_after_s=1)
    try:
        jobs = [
            [room_prompt((f"o{i}",), "bedroom"), room_prompt(("same",), "bedroom")]
            for i in range(6)
        ]
        with ThreadPoolExecutor(6) as pool:
            futures = [pool.submit(batcher.submit, job) for job in jobs]
            threading.Event().wait(0.2)
            gate.set()
            results = [f.result(10) for f in futures]
        for job, res in zip(jobs, results, strict=True):
            assert res == fake_score(job)
        assert len(calls) < len(jobs)  # merged
        assert sum(calls) < 12  # the shared prompt was scored once per call
    finally:
        batcher.stop()


def test_full_queue_raises_queue_full() -> None:
    gate = threading.Event()

    def score(prompts):
        gate.wait(5)
        return fake_score(prompts)

    batcher = MicroBatcher(score, max_sentences=1, window_ms=0, max_queue=1, retry_after_s=3)
    try:
        pool = ThreadPoolExecutor(3)
        first = pool.submit(batcher.submit, [room_prompt(("a",), "x")])  # being scored
        threading.Event().wait(0.1)
        second = pool.submit(batcher.submit, [room_prompt(("b",), "x")])  # waits in queue
        threading.Event().wait(0.1)
        with pytest.raises(QueueFull) as info:
            batcher.submit([room_prompt(("c",), "x")])
        assert info.value.status == 429 and info.value.retry_after_s == 3
        gate.set()
        first.result(5), second.result(5)
        pool.shutdown()
    finally:
        gate.set()
        batcher.stop()


def test_errors_reach_every_caller() -> None:
    def boom(prompts):
        raise RuntimeError("model exploded")

    batcher = MicroBatcher(boom, max_sentences=8, window_ms=0, max_queue=4, retry_after_s=1)
    try:
        with pytest.raises(RuntimeError, match="exploded"):
            batcher.submit([room_prompt(("a",), "x")])
    finally:
        batcher.stop()


# Each of the two waits (the first request scored, then the second one queued) gets this long:
# with both under one 30 s budget, three test runs sharing 2 cores once used it up before the
# second request was queued.
QUEUE_FILL_TIMEOUT_S = 60.0
# The first job is held at the gate longer than both waits together: released earlier (it was
# 5 s), a loaded 2-core machine let the first job finish and the second leave the queue before
# the test saw it there.
GATE_TIMEOUT_S = 3 * QUEUE_FILL_TIMEOUT_S


def test_http_429_with_retry_after(tiny_backend) -> None:
    # The queue bound itself (429 queue_full): one LM job per request (room_loglik; object_nb
    # would split it into per-object jobs) and no admission deadline in the way.
    settings = Settings(
        backend="hf",
        scoring="room_loglik",
        max_queue=1,
        max_batch_sentences=7,
        batch_window_ms=0,
        max_queue_wait_ms=60_000,
    )
    app = create_app(settings, backend=tiny_backend, load_in_background=False)
    with TestClient(app) as client:
        engine = app.state.service.reasoner.classifier
        gate = threading.Event()
        original = engine.batcher.score_fn

        scoring = threading.Event()

        def slow(prompts):
            scoring.set()
            gate.wait(GATE_TIMEOUT_S)
            return original(prompts)

        engine.batcher.score_fn = slow
        pool = ThreadPoolExecutor(2)
        bodies = [{"frontiers": [{"objects": [f"x{i}"]}]} for i in range(3)]
        busy = [pool.submit(client.post, "/room-distribution", json=b) for b in bodies[:2]]
        # wait until one job is being scored (held at the gate) and the other fills the queue
        # (a fixed sleep raced with the thread pool's start on a slow machine)
        try:
            assert scoring.wait(QUEUE_FILL_TIMEOUT_S), "the first request was never scored"
            until = time.monotonic() + QUEUE_FILL_TIMEOUT_S
            while engine.batcher._queue.qsize() < 1 and time.monotonic() < until:
                time.sleep(0.01)
            assert engine.batcher._queue.qsize() == 1, "the second request never reached the queue"
            resp = client.post("/room-distribution", json=bodies[2])
        finally:
            gate.set()  # a failed wait must not leave the scoring thread at the gate
        assert resp.status_code == 429, resp.text
        assert resp.headers["Retry-After"] == str(settings.retry_after_s)
        assert resp.json()["error"]["code"] == "queue_full"
        assert all(f.result(10).status_code == 200 for f in busy)
        pool.shutdown()


def test_lru_cache_evicts_least_recent() -> None:
    cache: LRUCache[int] = LRUCache(2)
    cache.put("a", 1)
    cache.put("b", 2)
    assert cache.get("a") == 1
    cache.put("c", 3)
    assert cache.get("b") is None and cache.get("a") == 1 and cache.get("c") == 3
    assert cache.hits == 3 and cache.misses == 1
    with pytest.raises(ValueError):
        LRUCache(0)
