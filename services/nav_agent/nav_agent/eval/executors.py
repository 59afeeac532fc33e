"""Where episodes run: in this process, in a pool of local processes, or (optional) on Ray.

An executor takes picklable jobs and a module-level job function and yields results as they
finish (order not guaranteed); the harness orders and records them. Each episode is seeded
by its own spec, so results do not depend on the executor or on the number of workers.
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any, Protocol, TypeVar

J = TypeVar("J")
R = TypeVar("R")


class Executor(Protocol):
    def run(self, fn: Callable[[Any], Any], jobs: Iterable[Any]) -> Iterator[Any]:
        """Yield ``fn(job)`` for each job, in completion order."""
        ...

    def close(self) -> None: ...


class SerialExecutor:
    """Runs jobs one after another in this process (needed for an in-process reasoner)."""

    def run(self, fn: Callable[[J], R], jobs: Iterable[J]) -> Iterator[R]:
        for job in jobs:
            yield fn(job)

    def close(self) -> None:
        return None


class ProcessExecutor:
    """A pool of ``workers`` spawned processes; ``initializer`` builds per-process state."""

    def __init__(
        self,
        workers: int,
        initializer: Callable[..., None] | None = None,
        initargs: tuple[Any, ...] = (),
    ) -> None:
        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self._pool = ProcessPoolExecutor(
            max_workers=workers,
            mp_context=mp.get_context("spawn"),
            initializer=initializer,
            initargs=initargs,
        )
        self._window = 2 * workers  # jobs in flight: keeps workers busy, bounds lost work

    def run(self, fn: Callable[[J], R], jobs: Iterable[J]) -> Iterator[R]:
        pending: set[Future[R]] = set()
        job_iter = iter(jobs)
        for job in job_iter:
            pending.add(self._pool.submit(fn, job))
            if len(pending) >= self._window:
                break
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                yield fut.result()
                nxt = next(job_iter, None)
                if nxt is not None:
                    pending.add(self._pool.submit(fn, nxt))

    def close(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)
