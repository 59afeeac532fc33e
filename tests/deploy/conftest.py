"""Shared fixtures of the deployment tests: the repository root and one local Ray instance."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

REPO = Path(__file__).resolve().parents[2]

# Ray binds a local instance to the host's network address unless this is off; keep every
# test's Ray traffic on the loopback interface. Read when ray is first imported.
os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
# CPUs of the test's local Ray instance: this project's 2-core CI machines.
TEST_RAY_CPUS = 2


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "ray: starts a local Ray instance (a few seconds)")


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO


@pytest.fixture(scope="session")
def ray_executor() -> Iterator[Any]:
    """One local Ray instance for the whole session, started (and shut down) by RayExecutor."""
    from nav_agent.eval.ray_executor import RayExecutor

    executor = RayExecutor(None, num_cpus=TEST_RAY_CPUS)
    assert executor.owns_ray
    yield executor
    executor.close()
