"""The server processes of the live vLLM check (scripts/check_vllm.py): started on free loopback
ports in their own process groups, polled until ready, stopped with the whole group."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx

LOOPBACK = "127.0.0.1"
# Seconds between readiness polls, and to wait for a server to exit after SIGTERM.
POLL_S = 1.0
STOP_GRACE_S = 20.0
# Lines of a server log shown when it fails.
LOG_TAIL_LINES = 40


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind((LOOPBACK, 0))
        return int(sock.getsockname()[1])


def _die_with_parent() -> None:
    """Child side of Popen: its own process group (so that stopping it reaches vLLM's engine
    process too) and SIGKILL when the check itself dies without cleaning up (Linux)."""
    os.setsid()
    with contextlib.suppress(Exception):
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG


@dataclass
class Server:
    name: str
    proc: subprocess.Popen
    log_path: Path
    url: str
    extra: dict[str, Any] = field(default_factory=dict)

    def tail(self) -> str:
        try:
            lines = self.log_path.read_text(errors="replace").splitlines()
        except OSError:
            return "(no log)"
        return "\n".join(lines[-LOG_TAIL_LINES:])

    def stop(self) -> None:
        """SIGTERM to the whole process group, SIGKILL after STOP_GRACE_S."""
        if self.proc.poll() is not None:
            self._kill_group(signal.SIGKILL)  # leftovers of an exited leader
            return
        self._kill_group(signal.SIGTERM)
        with contextlib.suppress(subprocess.TimeoutExpired):
            self.proc.wait(timeout=STOP_GRACE_S)
        self._kill_group(signal.SIGKILL)
        with contextlib.suppress(subprocess.TimeoutExpired):
            self.proc.wait(timeout=STOP_GRACE_S)

    def _kill_group(self, sig: signal.Signals) -> None:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(self.proc.pid, sig)


def start_server(
    name: str, cmd: list[str], env: dict[str, str], log_path: Path, url: str
) -> Server:
    log_path.parent.mkdir(parents=True, exist_ok=True)
    with log_path.open("wb") as log:
        proc = subprocess.Popen(
            cmd,
            stdout=log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            env=env,
            preexec_fn=_die_with_parent,
        )
    return Server(name, proc, log_path, url)


class SetupError(Exception):
    pass


def wait_ready(server: Server, path: str, timeout_s: float) -> float:
    """Poll GET url+path until 200; seconds taken. SetupError if the server exits or is slow."""
    start = time.monotonic()
    while time.monotonic() - start < timeout_s:
        if server.proc.poll() is not None:
            raise SetupError(
                f"{server.name} exited with code {server.proc.returncode} before it was ready; "
                f"log {server.log_path}:\n{server.tail()}"
            )
        try:
            if httpx.get(server.url + path, timeout=5).status_code == 200:
                return time.monotonic() - start
        except httpx.HTTPError:
            pass
        time.sleep(POLL_S)
    raise SetupError(
        f"{server.name} not ready after {timeout_s:.0f} s (GET {path}); log {server.log_path}:\n"
        f"{server.tail()}"
    )


@contextlib.contextmanager
def running(servers: list[Server], server: Server) -> Iterator[Server]:
    servers.append(server)
    try:
        yield server
    finally:
        server.stop()
        servers.remove(server)
