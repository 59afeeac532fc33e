"""Admission by expected wait (runtime.admission, runtime.batcher): the service-rate
estimate, 429 for a job not expected to start by its deadline, 503 unscored for one still
waiting at it, and the metrics; a fake clock and a fake scorer, so the numbers are exact."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ThreadPoolExecutor

import pytest

from room_reasoner.domain.prompts import Prompt, PromptScore, room_prompt
from room_reasoner.errors import DeadlineExceeded, Overloaded
from room_reasoner.runtime.admission import (
    MAX_SHED_RETRY_AFTER_S,
    ServiceRate,
    request_deadline,
    shed_retry_after_s,
)
from room_reasoner.runtime.batcher import MicroBatcher
from room_reasoner.runtime.metrics import Metrics

SECONDS_PER_SENTENCE = 0.01  # the fake scorer's speed: 100 sentences per (fake) second


class FakeClock:
    def __init__(self) -> None:
        self.t = 1000.0
        self._lock = threading.Lock()

    def __call__(self) -> float:
        with self._lock:
            return self.t

    def advance(self, seconds: float) -> None:
        with self._lock:
            self.t += seconds


class FakeScorer:
    """Scores instantly in real time but advances the fake clock by SECONDS_PER_SENTENCE per
    prompt; when `gate` is cleared, a call waits for it (the batch stays in flight)."""

    def __init__(self, clock: FakeClock) -> None:
        self.clock = clock
        self.per_sentence = SECONDS_PER_SENTENCE
        self.gate = threading.Event()
        self.gate.set()
        self.started = threading.Event()
        self.seen: list[list[str]] = []

    def __call__(self, prompts: Sequence[Prompt]) -> list[PromptScore]:
        self.seen.append([p.text for p in prompts])
        self.started.set()
        assert self.gate.wait(10), "test gate never opened"
        self.clock.advance(self.per_sentence * len(prompts))
        return [PromptScore(-1.0, 3, -1.0, 1) for _ in prompts]


def prompts(tag: str, n: int) -> list[Prompt]:
    return [room_prompt((f"{tag}{i}",), "kitchen") for i in range(n)]


def wait_until(cond: Callable[[], bool], what: str) -> None:
    end = time.monotonic() + 5
    while not cond():
        assert time.monotonic() < end, f"timed out waiting for {what}"
        time.sleep(0.002)


def sample(metrics: Metrics, name: str, **labels: str) -> float:
    value = metrics.registry.get_sample_value(name, labels or None)
    return 0.0 if value is None else value


def test_service_rate_is_a_ratio_of_ewmas() -> None:
    rate = ServiceRate(alpha=0.5)
    assert rate.per_s is None and rate.seconds_for(100) == 0.0
    rate.observe(100, 1.0)
    assert rate.per_s == pytest.approx(100.0)
    rate.observe(10, 1.0)  # means (55 sentences, 1 s), not the mean of rates (55/s either way)
    rate.observe(10, 0.0)  # an instant batch does not divide by zero
    assert rate.per_s == pytest.approx(32.5 / 0.5)
    assert rate.seconds_for(65) == pytest.approx(1.0)
    rate.observe(0, 5.0)  # an empty batch is ignored
    assert rate.samples == 3
    with pytest.raises(ValueError):
        ServiceRate(alpha=0)


def test_retry_after_of_a_refusal_is_whole_seconds_within_bounds() -> None:
    assert shed_retry_after_s(0.0) == 1
    assert shed_retry_after_s(1.2) == 2
    assert shed_retry_after_s(1e9) == MAX_SHED_RETRY_AFTER_S


def test_without_an_estimate_only_the_deadline_itself_refuses() -> None:
    clock = FakeClock()
    batcher = MicroBatcher(
        FakeScorer(clock), max_sentences=64, window_ms=0, max_queue=8, retry_after_s=1,
        max_wait_ms=1, clock=clock,
    )  # fmt: skip
    try:
        assert batcher.rate.per_s is None and batcher.expected_wait_s() == 0.0
        assert len(batcher.submit(prompts("a", 50))) == 50  # would take 0.5 s > 1 ms: admitted
        assert batcher.rate.per_s == pytest.approx(100.0)
        with request_deadline(clock() - 0.001), pytest.raises(Overloaded):
            batcher.submit(prompts("b", 1))  # its deadline has already passed
    finally:
        batcher.stop()


def test_refuses_by_expected_wait_and_answers_503_past_the_deadline() -> None:
    clock = FakeClock()
    scorer = FakeScorer(clock)
    metrics = Metrics()
    batcher = MicroBatcher(
        scorer, max_sentences=256, window_ms=0, max_queue=16, retry_after_s=1,
        max_wait_ms=1000, metrics=metrics, clock=clock,
    )  # fmt: skip
    pool = ThreadPoolExecutor(3)
    try:
        batcher.submit(prompts("seed", 10))  # 10 sentences in 0.1 s: 100 sentences/s
        assert sample(metrics, "hro_service_rate_sentences_per_second") == pytest.approx(100.0)
        scorer.gate.clear()
        scorer.started.clear()
        a = pool.submit(batcher.submit, prompts("a", 50))  # in flight: 0.5 s of work
        assert scorer.started.wait(5)
        wait_until(lambda: batcher.expected_wait_s() > 0, "the batch in flight")
        assert batcher.expected_wait_s() == pytest.approx(0.5)
        b = pool.submit(batcher.submit, prompts("b", 40))  # expected start 0.5 s: admitted
        wait_until(lambda: batcher.expected_wait_s() > 0.5 + 1e-9, "b queued")
        c = pool.submit(batcher.submit, prompts("c", 30))  # expected start 0.9 s: admitted
        wait_until(lambda: batcher.expected_wait_s() > 0.9 + 1e-9, "c queued")
        assert batcher.expected_wait_s() == pytest.approx(1.2)

        with pytest.raises(Overloaded) as refused:  # expected start 1.2 s > 1 s
            batcher.submit(prompts("d", 1))
        assert refused.value.status == 429 and refused.value.code == "overloaded"
        assert refused.value.retry_after_s == 2  # ceil(1.2 s): the backlog's expected time
        with request_deadline(clock() + 0.2), pytest.raises(Overloaded):
            batcher.submit(prompts("e", 1))  # a shorter client deadline
        assert sample(metrics, "hro_shed_total", reason="expected_wait") == 2

        clock.advance(2.0)  # b and c are now past their deadlines (submit + 1 s)
        scorer.gate.set()
        assert len(a.result(5)) == 50
        for late in (b, c):
            with pytest.raises(DeadlineExceeded) as info:
                late.result(5)
            assert info.value.status == 503 and info.value.retry_after_s is not None
        assert [len(s) for s in scorer.seen] == [10, 50]  # b and c were never scored
        assert sample(metrics, "hro_shed_total", reason="deadline") == 2
        assert sample(metrics, "hro_queue_wait_seconds_count") == 2  # seed and a started
        assert sample(metrics, "hro_queue_wait_seconds_bucket", le="0.001") == 2
    finally:
        scorer.gate.set()
        pool.shutdown()
        batcher.stop()


def test_the_rate_follows_a_slower_backend() -> None:
    clock = FakeClock()
    scorer = FakeScorer(clock)
    batcher = MicroBatcher(
        scorer, max_sentences=256, window_ms=0, max_queue=4, retry_after_s=1,
        max_wait_ms=1000, clock=clock,
    )  # fmt: skip
    try:
        batcher.submit(prompts("x", 20))
        fast = batcher.rate.per_s
        scorer.per_sentence = 0.04  # four times slower
        for k in range(10):
            batcher.submit(prompts(f"s{k}", 20))
        assert fast == pytest.approx(100.0)
        assert batcher.rate.per_s == pytest.approx(25.0, rel=0.15)  # 0.8^10 of the old left
    finally:
        batcher.stop()


def test_jobs_of_one_request_share_its_deadline_across_threads() -> None:
    """The deadline is per thread (contextvar): another request's jobs keep their own."""
    clock = FakeClock()
    batcher = MicroBatcher(
        FakeScorer(clock), max_sentences=64, window_ms=0, max_queue=8, retry_after_s=1,
        max_wait_ms=1000, clock=clock,
    )  # fmt: skip
    try:
        done: Future[int] = Future()
        with request_deadline(clock() - 1.0):
            worker = threading.Thread(
                target=lambda: done.set_result(len(batcher.submit(prompts("t", 3))))
            )
            worker.start()
            worker.join(5)
            with pytest.raises(Overloaded):
                batcher.submit(prompts("u", 3))
        assert done.result(5) == 3
    finally:
        batcher.stop()


def test_a_request_being_served_is_not_refused_half_way() -> None:
    """The request's deadline bounds its first job; a later job of the same request (e.g. an
    unknown target's rooms) gets the default budget from its own submission."""
    clock = FakeClock()
    batcher = MicroBatcher(
        FakeScorer(clock), max_sentences=64, window_ms=0, max_queue=8, retry_after_s=1,
        max_wait_ms=1000, clock=clock,
    )  # fmt: skip
    try:
        with request_deadline(clock() + 0.1):
            batcher.submit(prompts("first", 50))  # starts in time, takes 0.5 s
            assert len(batcher.submit(prompts("then", 5))) == 5  # past 0.1 s: still served
        with request_deadline(clock() - 0.1), pytest.raises(Overloaded):
            batcher.submit(prompts("next", 5))  # a new request past its deadline: refused
    finally:
        batcher.stop()
