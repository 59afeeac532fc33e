"""A reasoner service with the fake deterministic backend (no model load), for fault tests
that start, kill and restart a real server process on loopback.

    python tests/reliability/scripts/fake_reasoner.py PORT [--delay-s S]

Prints one line `REQUEST <method> <path>` per request (flushed), then serves until killed.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import uvicorn
from reliability_support import FakeBackend
from starlette.types import Receive, Scope, Send

from room_reasoner.config import Settings
from room_reasoner.domain.prompts import Prompt, PromptScore
from room_reasoner.http import create_app


class SlowFakeBackend(FakeBackend):
    """The fake backend, taking `delay_s` per scoring call (a model's forward pass)."""

    def __init__(self, delay_s: float) -> None:
        super().__init__()
        self.delay_s = delay_s

    def score(self, prompts: Sequence[Prompt]) -> list[PromptScore]:
        time.sleep(self.delay_s)
        return super().score(prompts)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("port", type=int)
    parser.add_argument("--delay-s", type=float, default=0.0)
    args = parser.parse_args()
    settings = Settings.from_env().with_overrides(backend="hf")
    app = create_app(settings, backend=SlowFakeBackend(args.delay_s), load_in_background=False)

    async def logged(scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] == "http":
            print(f"REQUEST {scope['method']} {scope['path']}", flush=True)
        await app(scope, receive, send)

    uvicorn.run(logged, host="127.0.0.1", port=args.port, log_level="warning")


if __name__ == "__main__":
    main()
