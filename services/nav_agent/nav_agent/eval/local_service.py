"""Start a room reasoner service on loopback for an evaluation run and stop it afterwards.

Used when several worker processes must share one reasoner (the service micro-batches their
requests) and the user gave no ``--reasoner-url``.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path
from types import TracebackType

import httpx

READY_TIMEOUT_S = 300.0  # first start converts the packaged GGUF model (~30 s here) and warms up
POLL_INTERVAL_S = 0.5


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


class LocalReasonerService:
    """``with LocalReasonerService(log_path) as url: ...`` runs ``python -m room_reasoner``."""

    def __init__(self, log_path: Path, extra_args: list[str] | None = None) -> None:
        self.log_path = log_path
        self.extra_args = extra_args or []
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self._proc: subprocess.Popen[bytes] | None = None

    def __enter__(self) -> str:
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        log = self.log_path.open("ab")
        cmd = [sys.executable, "-m", "room_reasoner", "serve", "--host", "127.0.0.1"]
        cmd += ["--port", str(self.port), *self.extra_args]
        self._proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=os.environ)
        log.close()
        deadline = time.monotonic() + READY_TIMEOUT_S
        while time.monotonic() < deadline:
            if self._proc.poll() is not None:
                raise RuntimeError(
                    f"the local reasoner exited with code {self._proc.returncode}; "
                    f"see {self.log_path}"
                )
            try:
                if httpx.get(f"{self.url}/readyz", timeout=2.0).status_code == 200:
                    return self.url
            except httpx.HTTPError:
                pass
            time.sleep(POLL_INTERVAL_S)
        self.stop()
        raise RuntimeError(
            f"the local reasoner was not ready within {READY_TIMEOUT_S:.0f} s; see {self.log_path}"
        )

    def stop(self) -> None:
        if self._proc is not None and self._proc.poll() is None:
            self._proc.terminate()
            try:
                self._proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self._proc.kill()
        self._proc = None

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()
