"""Micro-batching of concurrent scoring jobs into shared forward passes, with admission by
expected wait.

Callers (request threads) submit a list of prompts and block; one worker thread takes the
first waiting job, waits up to `window_ms` for more, merges them (identical prompts scored
once) up to `max_sentences`, runs one backend call and hands each caller its slice.

Admission (runtime.admission): each job has a deadline by which it must start (for a
request's first job the request's deadline, else `max_wait_ms` after it was submitted).
`submit` refuses a job whose expected start (the sentences ahead of it over the running
service-rate estimate, plus what is left of the batch being scored) lies beyond its deadline:
Overloaded, HTTP 429 with a Retry-After of the expected wait. A job that still waits past its
deadline is not scored: its caller gets DeadlineExceeded (503 + Retry-After). The queue stays
bounded: when `max_queue` jobs wait, `submit` raises QueueFull (429 + Retry-After).
"""

from __future__ import annotations

import logging
import math
import queue
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future
from dataclasses import dataclass, field

from room_reasoner.domain.prompts import Prompt, PromptScore
from room_reasoner.errors import DeadlineExceeded, NotReady, Overloaded, QueueFull
from room_reasoner.runtime.admission import ServiceRate, current_budget, shed_retry_after_s
from room_reasoner.runtime.metrics import Metrics

log = logging.getLogger(__name__)

ScoreFn = Callable[[Sequence[Prompt]], list[PromptScore]]


@dataclass
class _Job:
    prompts: list[Prompt]
    enqueued: float  # clock value when submitted
    deadline: float  # clock value by which it must start (inf: no deadline)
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
        max_wait_ms: float | None = None,
        metrics: Metrics | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        """`max_wait_ms`: default queue-wait deadline of a job (None: none, only the queue
        bound); `clock`: monotonic seconds (tests pass a fake one)."""
        self.score_fn = score_fn
        self.max_sentences = max_sentences
        self.window_s = window_ms / 1000.0
        self.retry_after_s = retry_after_s
        self.max_wait_s = None if max_wait_ms is None else max_wait_ms / 1000.0
        self.metrics = metrics
        self.rate = ServiceRate()
        self._clock = clock
        self._queue: queue.Queue[_Job | None] = queue.Queue(maxsize=max_queue)
        self._held: _Job | None = None  # a job taken that did not fit the previous batch
        self._lock = threading.Lock()  # guards rate, _waiting, _busy
        self._waiting = 0  # sentences of the jobs queued or held (not yet in a batch)
        self._busy: tuple[float, int] | None = None  # (start, sentences) of the batch running
        self.calls = 0  # backend calls made (tests and benchmarks read it)
        self._thread = threading.Thread(target=self._run, name="hro-batcher", daemon=True)
        self._stopped = False
        self._thread.start()

    # -- admission ----------------------------------------------------------------------------
    def expected_wait_s(self) -> float:
        """Expected time until a job submitted now would start (0 without an estimate)."""
        with self._lock:
            return self._expected_wait(self._clock())

    def _expected_wait(self, now: float) -> float:
        wait = self.rate.seconds_for(self._waiting)
        if self._busy is not None:
            start, sentences = self._busy
            wait += max(0.0, start + self.rate.seconds_for(sentences) - now)
        return wait

    def _deadline(self, now: float) -> float:
        budget = current_budget()
        if budget is not None and not budget.served:
            return budget.deadline
        return now + self.max_wait_s if self.max_wait_s is not None else math.inf

    def _shed(self, reason: str) -> None:
        if self.metrics:
            self.metrics.shed.labels(reason).inc()

    def _admit(self, job: _Job, now: float) -> None:
        """Queue `job`, or raise Overloaded / QueueFull (called with the lock held)."""
        wait = self._expected_wait(now)
        if self.metrics:
            self.metrics.expected_wait.set(wait)
        if now + wait > job.deadline:
            self._shed("expected_wait")
            raise Overloaded(
                f"expected queue wait {wait * 1000:.0f} ms exceeds the request's deadline "
                f"({max(0.0, job.deadline - now) * 1000:.0f} ms); retry later",
                retry_after_s=shed_retry_after_s(wait),
            )
        try:
            self._queue.put_nowait(job)
        except queue.Full:
            self._shed("queue_full")
            if self.metrics:
                self.metrics.queue_rejections.inc()
            raise QueueFull(
                f"the scoring queue is full ({self._queue.maxsize} jobs waiting); retry later",
                retry_after_s=self.retry_after_s,
            ) from None
        self._waiting += len(job.prompts)

    def submit(self, prompts: Sequence[Prompt]) -> list[PromptScore]:
        if not prompts:
            return []
        if self._stopped:  # shutting down: a retryable 503, not an internal error
            raise NotReady(
                "the service is shutting down; retry later", retry_after_s=self.retry_after_s
            )
        now = self._clock()
        job = _Job(list(prompts), enqueued=now, deadline=self._deadline(now))
        with self._lock:
            self._admit(job, now)
        if self.metrics:
            self.metrics.queue_depth.set(self._queue.qsize())
        scores = job.future.result()
        budget = current_budget()
        if budget is not None:
            budget.served = True
        return scores

    def stop(self) -> None:
        self._stopped = True
        self._queue.put(None)
        self._thread.join(timeout=5)

    # -- the worker ---------------------------------------------------------------------------
    def _take(self, job: _Job) -> bool:
        """Move `job` out of the waiting set into the batch being formed; False (its caller
        answered 503, nothing scored) when its deadline has passed."""
        now = self._clock()
        with self._lock:
            self._waiting -= len(job.prompts)
            late = now > job.deadline
            wait = self._expected_wait(now) if late else 0.0
        if late:
            self._shed("deadline")
            job.future.set_exception(
                DeadlineExceeded(
                    f"the request waited {(now - job.enqueued) * 1000:.0f} ms in the scoring "
                    "queue, past its deadline; it was not scored; retry later",
                    retry_after_s=shed_retry_after_s(wait),
                )
            )
            return False
        if self.metrics:
            self.metrics.queue_wait.observe(now - job.enqueued)
        return True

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
            if self._take(job):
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
            if not self._take(first):
                continue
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
        # The rate counts the jobs' sentences before de-duplication: the unit of the queue.
        sentences = sum(len(job.prompts) for job in jobs)
        start = self._clock()
        with self._lock:
            self._busy = (start, sentences)
        try:
            scores = self.score_fn(prompts)
        except BaseException as exc:  # every waiting caller gets the error
            with self._lock:
                self._busy = None
            for job in jobs:
                job.future.set_exception(exc)
            if not isinstance(exc, Exception):
                raise
            return
        elapsed = self._clock() - start
        with self._lock:
            self._busy = None
            self.rate.observe(sentences, elapsed)
            rate = self.rate.per_s
        self.calls += 1
        if self.metrics:
            self.metrics.forward_latency.observe(elapsed)
            self.metrics.batch_sentences.observe(len(prompts))
            self.metrics.batch_requests.observe(len(jobs))
            if rate is not None:
                self.metrics.service_rate.set(rate)
        for job in jobs:
            job.future.set_result([scores[unique[p]] for p in job.prompts])
