"""Shared fixtures of the deployment tests: one local Ray instance and the reasoner on Ray Serve."""

from __future__ import annotations

import os
import socket
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

# Ray binds a local instance to the host's network address unless this is off; keep every
# test's Ray traffic on the loopback interface. Read when ray is first imported.
os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
# CPUs of the test's local Ray instance: this project's 2-core CI machines.
TEST_RAY_CPUS = 2
# Reasoner replicas of the test's Ray Serve app and the CPUs each reserves (what is left of
# TEST_RAY_CPUS runs episode tasks).
TEST_REPLICAS = 2
TEST_CPUS_PER_REPLICA = 0.5
# Seconds the test waits for the Serve proxy to route to started replicas.
READY_TIMEOUT_S = 60.0


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "ray: starts a local Ray instance (a few seconds)")


def _stop_ray() -> None:
    """Stop Serve and the local Ray instance if they run (idempotent)."""
    import sys

    ray = sys.modules.get("ray")
    if ray is None or not ray.is_initialized():
        return
    from ray import serve

    serve.shutdown()
    ray.shutdown()


@pytest.hookimpl(trylast=True)
def pytest_runtest_teardown(item: pytest.Item, nextitem: pytest.Item | None) -> None:
    """Stop Ray after the last test of this folder, so that its processes do not sit on the
    2-core machine's memory and CPU through the rest of the suite."""
    here = Path(__file__).parent
    if here in Path(item.path).parents and (
        nextitem is None or here not in Path(nextitem.path).parents
    ):
        _stop_ray()


@pytest.fixture(scope="session")
def ray_executor() -> Iterator[Any]:
    """One local Ray instance for the whole session, started (and shut down) by RayExecutor."""
    from nav_agent.eval.ray_executor import RayExecutor

    executor = RayExecutor(None, num_cpus=TEST_RAY_CPUS)
    assert executor.owns_ray
    yield executor
    executor.close()
    _stop_ray()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="session")
def served(ray_executor: Any) -> Iterator[str]:
    """The reasoner app on Ray Serve (fake LM), behind a proxy on a free loopback port."""
    from fake_lm import fake_backend
    from ray import serve

    from room_reasoner.launch import ray_serve

    port = _free_port()
    serve.start(http_options={"host": "127.0.0.1", "port": port})
    app = ray_serve.reasoner_app(
        {"backend": "packaged"},
        replicas=TEST_REPLICAS,
        cpus_per_replica=TEST_CPUS_PER_REPLICA,
        backend_factory=fake_backend,
    )
    serve.run(app, name="hro-test", route_prefix="/")
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + READY_TIMEOUT_S
    while time.monotonic() < deadline:
        try:
            if httpx.get(f"{url}/readyz", timeout=5).status_code == 200:
                break
        except httpx.HTTPError:
            pass
        time.sleep(0.5)
    else:
        serve.shutdown()
        pytest.fail(f"the Ray Serve reasoner was not ready within {READY_TIMEOUT_S} s")
    try:
        yield url
    finally:
        _stop_ray()
