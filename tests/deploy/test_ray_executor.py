"""RayExecutor gives the same results as SerialExecutor and behaves as an Executor should."""

from __future__ import annotations

import math
import os
import random
import subprocess
import sys
from typing import Any

import pytest

from nav_agent.eval.executors import SerialExecutor

pytestmark = pytest.mark.ray

_worker_state: dict[str, Any] = {}


def fake_episode(job: dict[str, Any]) -> dict[str, Any]:
    """A pure, seeded stand-in for one episode: a random walk towards a goal."""
    rng = random.Random(job["seed"])
    x = y = 0.0
    steps = 0
    while math.hypot(x - job["goal"][0], y - job["goal"][1]) > 1.0 and steps < 200:
        heading = rng.uniform(0.0, 2.0 * math.pi)
        x, y = x + math.cos(heading), y + math.sin(heading)
        steps += 1
    return {"episode_id": job["episode_id"], "steps": steps, "end": [round(x, 9), round(y, 9)]}


def jobs(n: int) -> list[dict[str, Any]]:
    return [{"episode_id": i, "seed": 1000 + i, "goal": [i % 3, 2 - i % 2]} for i in range(n)]


def fail_on_three(job: int) -> int:
    if job == 3:
        raise ValueError("episode 3 is broken")
    return job


def set_worker_state(value: str) -> None:
    _worker_state["value"] = value


def read_worker_state(job: int) -> tuple[int, str | None, int]:
    return job, _worker_state.get("value"), os.getpid()


def test_same_results_as_serial(ray_executor: Any) -> None:
    expected = list(SerialExecutor().run(fake_episode, jobs(12)))
    got = list(ray_executor.run(fake_episode, jobs(12)))
    assert len(got) == len(expected)
    key = lambda r: r["episode_id"]  # noqa: E731
    assert sorted(got, key=key) == sorted(expected, key=key)
    # The job function is not trivial: the episodes differ from each other.
    assert len({r["steps"] for r in got}) > 1


def test_pulls_jobs_lazily_within_its_window(ray_executor: Any) -> None:
    pulled: list[int] = []

    def lazy_jobs() -> Any:
        for i in range(50):
            pulled.append(i)
            yield i

    results = ray_executor.run(abs, lazy_jobs())
    first = next(results)
    # window jobs submitted up front, then one more per finished job.
    assert len(pulled) <= ray_executor.window + 1 < 50
    assert sorted([first, *results]) == list(range(50))


def test_job_exception_keeps_its_type(ray_executor: Any) -> None:
    with pytest.raises(ValueError, match="episode 3 is broken"):
        list(ray_executor.run(fail_on_three, range(6)))
    # The executor is still usable afterwards.
    assert sorted(ray_executor.run(fail_on_three, [0, 1, 2])) == [0, 1, 2]


def test_initializer_runs_in_each_worker_before_jobs(ray_executor: Any) -> None:
    from nav_agent.eval.ray_executor import RayExecutor

    executor = RayExecutor(None, initializer=set_worker_state, initargs=("ready",))
    try:
        assert not executor.owns_ray  # reuses the session's instance
        results = list(executor.run(read_worker_state, range(8)))
    finally:
        executor.close()
    assert sorted(r[0] for r in results) == list(range(8))
    assert {r[1] for r in results} == {"ready"}
    # Jobs ran in Ray worker processes, not in the test process.
    assert os.getpid() not in {r[2] for r in results}


def test_close_leaves_a_running_instance_it_did_not_start(ray_executor: Any) -> None:
    import ray

    from nav_agent.eval.ray_executor import RayExecutor

    executor = RayExecutor("local")
    executor.close()
    assert ray.is_initialized()
    with pytest.raises(RuntimeError, match="closed"):
        list(executor.run(abs, [1]))


def test_rejects_bad_arguments() -> None:
    from nav_agent.eval.ray_executor import RayExecutor

    with pytest.raises(ValueError, match="num_cpus"):
        RayExecutor(None, num_cpus=0)
    with pytest.raises(ValueError, match="cpus_per_job"):
        RayExecutor(None, cpus_per_job=0)


def test_missing_ray_gives_install_hint() -> None:
    # A fresh interpreter where importing ray fails.
    code = (
        "import sys; sys.modules['ray'] = None\n"
        "from nav_agent.eval.ray_executor import RayExecutor, RayUnavailableError\n"
        "try:\n    RayExecutor(None)\nexcept RayUnavailableError as e:\n    print(e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert "pip install 'hro-nav-agent[ray]'" in out.stdout, out.stderr


def test_unreachable_cluster_is_a_quick_clear_error() -> None:
    # A fresh interpreter (no Ray running there) asked to join a cluster that is not there;
    # ray.init alone would retry for minutes.
    code = (
        "from nav_agent.eval.ray_executor import RayExecutor, RayUnavailableError\n"
        "for address in ('127.0.0.1:1', 'ray://127.0.0.1:1'):\n"
        "    try:\n        RayExecutor(address)\n    except RayUnavailableError as e:\n"
        "        print('unavailable:', e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert "unavailable: cannot connect to the Ray cluster at '127.0.0.1:1'" in out.stdout, (
        out.stdout + out.stderr
    )
    assert "cluster at 'ray://127.0.0.1:1'" in out.stdout
