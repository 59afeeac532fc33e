"""Seconds spent per component in one agent step (read by the benchmarks and the harness)."""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager

PARTS = ("mapping", "frontiers", "rooms", "reasoner", "planning")


class StepTimings(dict[str, float]):
    """{part: seconds} of one step; `with timings.part("planning"): ...` adds to a part."""

    def __init__(self) -> None:
        super().__init__(dict.fromkeys(PARTS, 0.0))

    @contextmanager
    def part(self, name: str) -> Iterator[None]:
        start = time.perf_counter()
        try:
            yield
        finally:
            self[name] += time.perf_counter() - start
