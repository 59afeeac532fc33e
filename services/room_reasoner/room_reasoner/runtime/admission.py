"""Admission by expected wait: the batcher's running estimate of its service rate, the
request's queue-wait deadline, and the Retry-After derived from them.

The batcher (runtime.batcher) admits a job only when the work ahead of it (sentences waiting,
plus what is left of the batch being scored) is expected to be done before the job's
deadline; otherwise it answers 429 at once, with a Retry-After of the expected wait. A job
admitted but still waiting at its deadline is answered 503 without being scored.

The deadline of a request is set once, when its endpoint starts (`request_deadline`), and
bounds the wait of the request's first batcher job (a contextvar: the endpoint, the reasoner
and `submit` run in the same thread). A request being served is not refused half-way: a
later job of it (an unknown target's LM-derived rooms after the frontiers' distributions)
gets the service's default budget from its own submission.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar

# Weight of one batch in the service-rate EWMA: about the last 1/alpha = 5 batches count,
# which under load here (a batch of 50-150 sentences takes 1-3 s on the shared 2-core CPU)
# is the last 5-15 s: fast enough to follow a change of load, slow enough to smooth the noise
# of single batches.
RATE_EWMA_ALPHA = 0.2
# Longest Retry-After the service sends for an expected-wait refusal (seconds): a client told
# to come back later than this would rather be told the service is unusable.
MAX_SHED_RETRY_AFTER_S = 30


class RequestBudget:
    """The current request's deadline (clock value) for its first job; `served` once that
    job was scored (then its later jobs use the batcher's default deadline)."""

    __slots__ = ("deadline", "served")

    def __init__(self, deadline: float) -> None:
        self.deadline = deadline
        self.served = False


_budget: ContextVar[RequestBudget | None] = ContextVar("hro_request_budget", default=None)


class ServiceRate:
    """Running estimate of the sentences scored per second of backend time: the ratio of the
    exponentially weighted means of a batch's sentences and of its duration (a ratio of means,
    so a few tiny, slow batches do not dominate as a mean of per-batch rates would).

    Not thread-safe by itself: the batcher updates and reads it under its lock."""

    def __init__(self, alpha: float = RATE_EWMA_ALPHA) -> None:
        if not 0 < alpha <= 1:
            raise ValueError(f"alpha must be in (0, 1], got {alpha}")
        self.alpha = alpha
        self._sentences = 0.0
        self._seconds = 0.0
        self.samples = 0

    def observe(self, sentences: int, seconds: float) -> None:
        """Record one batch of `sentences` that took `seconds` of backend time."""
        if sentences <= 0 or not math.isfinite(seconds) or seconds < 0:
            return
        if self.samples == 0:
            self._sentences, self._seconds = float(sentences), seconds
        else:
            a = self.alpha
            self._sentences = (1 - a) * self._sentences + a * sentences
            self._seconds = (1 - a) * self._seconds + a * seconds
        self.samples += 1

    @property
    def per_s(self) -> float | None:
        """Sentences per second; None before the first batch (then nothing is refused by
        expected wait, only by the queue bound)."""
        if self.samples == 0 or self._seconds <= 0:
            return None
        return self._sentences / self._seconds

    def seconds_for(self, sentences: float) -> float:
        """Expected backend time of `sentences` (0 while there is no estimate)."""
        rate = self.per_s
        return sentences / rate if rate else 0.0


def shed_retry_after_s(expected_wait_s: float) -> int:
    """Retry-After (whole seconds, 1..MAX_SHED_RETRY_AFTER_S) of an expected-wait refusal:
    the time the work queued now is expected to take, so a client coming back then finds
    that backlog served."""
    return max(1, min(MAX_SHED_RETRY_AFTER_S, math.ceil(expected_wait_s)))


@contextmanager
def request_deadline(deadline: float | None) -> Iterator[None]:
    """Within the block, the first batcher job of this thread must start by `deadline`
    (clock value; None = the batcher's own default from HRO_MAX_QUEUE_WAIT_MS)."""
    token = _budget.set(None if deadline is None else RequestBudget(deadline))
    try:
        yield
    finally:
        _budget.reset(token)


def current_budget() -> RequestBudget | None:
    """The budget set by the enclosing `request_deadline`, if any."""
    return _budget.get()
