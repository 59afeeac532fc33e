"""Micro-batching of concurrent scoring jobs into shared forward passes.

Callers (request threads) submit a list of prompts and block; one worker thread takes the
first waiting job, waits up to `window_ms` for more, merges them (identical prompts scored
once) up to `max_sentences`, runs one backend call and hands each caller its slice. The queue
is bounded: when `max_queue` jobs wait, `submit` raises QueueFull (HTTP 429 + Retry-After).
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future
from dataclasses import dataclass, field

from room_reasoner.domain.prompts import Prompt, PromptScore
from room_reasoner.errors import NotReady, QueueFull
from room_reasoner.runtime.metrics import Metrics

log = logging.getLogger(__name__)

ScoreFn = Callable[[Sequence[Prompt]], list[PromptScore]]


@dataclass
class _Job:
    prompts: list[Prompt]
    future: Future[list[PromptScore]] = field(default_factory=Future)


class MicroBatcher:
    def __init__(
        self,
        score_fn: ScoreFn,
        *,
        max_sentences: int,
        window_ms: float,
        max_queue: int,
        retry_after_s: int,
        metrics: Metrics | None = None,
    ) -> None:
        self.score_fn = score_fn
        self.max_sentences = max_sentences
        self.window_s = window_ms / 1000.0
        self.retry_after_s = retry_after_s
        self.metrics = metrics
        self._queue: queue.Queue[_Job | None] = queue.Queue(maxsize=max_queue)
        self._held: _Job | None = None  # a job taken that did not fit the previous batch
        self.calls = 0  # backend calls made (tests and benchmarks read it)
        self._thread = threading.Thread(target=self._run, name="hro-batcher", daemon=True)
        self._stopped = False
        self._thread.start()

    def submit(self, prompts: Sequence[Prompt]) -> list[PromptScore]:
        if not prompts:
            return []
        if self._stopped:  # shutting down: a retryable 503, not an internal error
            raise NotReady(
                "the service is shutting down; retry later", retry_after_s=self.retry_after_s
            )
        job = _Job(list(prompts))
        try:
            self._queue.put_nowait(job)
        except queue.Full:
            if self.metrics:
                self.metrics.queue_rejections.inc()
            raise QueueFull(
                f"the scoring queue is full ({self._queue.maxsize} jobs waiting); retry later",
                retry_after_s=self.retry_after_s,
            ) from None
        if self.metrics:
            self.metrics.queue_depth.set(self._queue.qsize())
        return job.future.result()

    def stop(self) -> None:
        self._stopped = True
        self._queue.put(None)
        self._thread.join(timeout=5)

    def _collect(self, first: _Job) -> list[_Job]:
        jobs = [first]
        n = len(first.prompts)
        deadline = time.monotonic() + self.window_s
        while n < self.max_sentences:
            remaining = deadline - time.monotonic()
            try:
                job = (
                    self._queue.get(timeout=remaining)
                    if remaining > 0
                    else self._queue.get_nowait()
                )
            except queue.Empty:
                break
            if job is None:
                self._queue.put(None)  # keep the stop signal for the main loop
                break
            if n + len(job.prompts) > self.max_sentences:
                self._held = job
                break
            jobs.append(job)
            n += len(job.prompts)
        return jobs

    def _run(self) -> None:
        while True:
            first: _Job | None
            if self._held is not None:
                first, self._held = self._held, None
            else:
                first = self._queue.get()
            if first is None:
                return
            jobs = self._collect(first)
            if self.metrics:
                self.metrics.queue_depth.set(self._queue.qsize())
            self._execute(jobs)

    def _execute(self, jobs: list[_Job]) -> None:
        unique: dict[Prompt, int] = {}
        for job in jobs:
            for p in job.prompts:
                unique.setdefault(p, len(unique))
        prompts = list(unique)
        start = time.perf_counter()
        try:
            scores = self.score_fn(prompts)
        except BaseException as exc:  # every waiting caller gets the error
            for job in jobs:
                job.future.set_exception(exc)
            if not isinstance(exc, Exception):
                raise
            return
        self.calls += 1
        if self.metrics:
            self.metrics.forward_latency.observe(time.perf_counter() - start)
            self.metrics.batch_sentences.observe(len(prompts))
            self.metrics.batch_requests.observe(len(jobs))
        for job in jobs:
            job.future.set_result([scores[unique[p]] for p in job.prompts])
