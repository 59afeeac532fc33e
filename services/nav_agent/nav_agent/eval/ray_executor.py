"""Run evaluation jobs as Ray tasks, on a local Ray instance or on an existing Ray cluster.

`RayExecutor` implements the `Executor` protocol of ``nav_agent.eval.executors``: ``run(fn,
jobs)`` yields ``fn(job)`` in completion order and ``close()`` releases what it started. It is
what ``hro-eval --ray [ADDRESS]`` uses. Ray is an optional extra (``pip install
'hro-nav-agent[ray]'``); importing this module does not import Ray.

Each job is one Ray task that asks for ``cpus_per_job`` CPUs, so Ray's scheduler spreads
episodes over every node of a cluster. Episodes are seeded by their own spec, so the records
do not depend on where or in which order they ran (tests/deploy checks this against
`SerialExecutor`).

On a cluster every node needs the same packages (``hro-nav-agent`` and what the job function
imports), for example by running the cluster from the HRO image or with a ``runtime_env``.
A local instance started here gets the driver's ``sys.path`` so that anything the driver can
import (also a module outside an installed package) can be imported by the workers too.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import re
import socket
import sys
import uuid
from collections.abc import Callable, Iterable, Iterator
from types import ModuleType, TracebackType
from typing import Any, TypeVar

J = TypeVar("J")
R = TypeVar("R")

# CPUs of a local Ray instance when num_cpus is not given: the 2-core machines this project
# develops and tests on. On a bigger machine pass num_cpus (hro-eval passes --workers).
LOCAL_NUM_CPUS = 2
# Object store of a local instance (bytes). Jobs and results are small records, so 100 MiB is
# ample and keeps Ray from reserving a third of the machine's memory.
LOCAL_OBJECT_STORE_BYTES = 100 * 1024 * 1024
# CPUs each job (one episode) reserves; episodes are single-threaded numpy + a software
# rasteriser.
DEFAULT_CPUS_PER_JOB = 1.0
# Jobs in flight per CPU of the cluster, as in ProcessExecutor: keeps every worker busy while
# bounding the work lost (and the jobs pulled from a lazy iterable) when the caller stops.
IN_FLIGHT_PER_CPU = 2
# Times Ray re-runs a job whose worker process or node died (a seeded episode gives the same
# record when re-run). Exceptions raised by the job itself are never retried.
TASK_MAX_RETRIES = 3
# Seconds to wait for a TCP connection to a cluster address before giving up (ray.init itself
# retries an unreachable address for minutes).
CONNECT_PROBE_TIMEOUT_S = 5.0
INSTALL_HINT = "Ray is not installed; install the extra: pip install 'hro-nav-agent[ray]'"

_END = object()
# Initializers already run in this (worker) process, keyed by the executor's token.
_initialized_tokens: set[str] = set()


class RayUnavailableError(RuntimeError):
    """Ray is not installed or the cluster at the given address cannot be reached."""


def _import_ray() -> ModuleType:
    try:
        import ray
    except ImportError as exc:
        raise RayUnavailableError(INSTALL_HINT) from exc
    return ray


def _call_job(
    fn: Callable[[Any], Any],
    job: Any,
    initializer: Callable[..., None] | None,
    initargs: tuple[Any, ...],
    token: str,
) -> Any:
    """Body of every Ray task: run the executor's initializer once per worker, then the job."""
    if initializer is not None and token not in _initialized_tokens:
        initializer(*initargs)
        _initialized_tokens.add(token)
    return fn(job)


def _probe_address(address: str) -> None:
    """Fail fast when a ``HOST:PORT`` or ``ray://HOST:PORT`` address does not accept TCP."""
    m = re.fullmatch(r"(?:ray://)?\[?([A-Za-z0-9_.:-]+?)\]?:(\d+)", address)
    if m is None:  # "auto" and other forms are left to ray.init
        return
    host, port = m.group(1), int(m.group(2))
    try:
        with socket.create_connection((host, port), timeout=CONNECT_PROBE_TIMEOUT_S):
            pass
    except OSError as exc:
        raise RayUnavailableError(
            f"cannot connect to the Ray cluster at {address!r}: {exc} "
            f"(start it with `ray start --head`, or leave out the address for local Ray)"
        ) from exc


def _driver_pythonpath() -> str:
    return os.pathsep.join(p for p in sys.path if p and os.path.isdir(p))


class RayExecutor:
    """Runs jobs as Ray tasks: ``address=None`` (or ``"local"``) starts a local instance
    (unless ``RAY_ADDRESS`` names a cluster, as for ``ray.init``).

    ``address`` is anything ``ray.init`` accepts: ``"auto"`` on a cluster node,
    ``"HOST:6379"``, or a Ray Client ``"ray://HOST:10001"``. If Ray is already initialised in
    this process that instance is used and left running by ``close()``. ``initializer`` runs
    once in each worker process before its first job (like ``ProcessExecutor``'s).
    """

    def __init__(
        self,
        address: str | None = None,
        *,
        num_cpus: int | None = None,
        cpus_per_job: float = DEFAULT_CPUS_PER_JOB,
        initializer: Callable[..., None] | None = None,
        initargs: tuple[Any, ...] = (),
        runtime_env: dict[str, Any] | None = None,
    ) -> None:
        if num_cpus is not None and num_cpus < 1:
            raise ValueError(f"num_cpus must be >= 1, got {num_cpus}")
        if cpus_per_job <= 0:
            raise ValueError(f"cpus_per_job must be > 0, got {cpus_per_job}")
        ray = _import_ray()
        self._ray = ray
        self._owns_ray = False
        if address is None and os.environ.get("RAY_ADDRESS"):
            address = os.environ["RAY_ADDRESS"]  # ray.init() would join that cluster anyway
        local = address is None or address == "local"
        if not ray.is_initialized():
            if local:
                env = dict(runtime_env or {})
                env_vars = dict(env.get("env_vars", {}))
                env_vars.setdefault("PYTHONPATH", _driver_pythonpath())
                env["env_vars"] = env_vars
                ray.init(
                    num_cpus=num_cpus or LOCAL_NUM_CPUS,
                    object_store_memory=LOCAL_OBJECT_STORE_BYTES,
                    include_dashboard=False,
                    runtime_env=env,
                )
            else:
                _probe_address(str(address))
                try:
                    ray.init(address=address, runtime_env=runtime_env)
                except (ConnectionError, RuntimeError, ValueError) as exc:
                    raise RayUnavailableError(
                        f"cannot connect to the Ray cluster at {address!r}: {exc}"
                    ) from exc
            self._owns_ray = True
        self._task = ray.remote(num_cpus=cpus_per_job, max_retries=TASK_MAX_RETRIES)(_call_job)
        cluster_cpus = float(ray.cluster_resources().get("CPU", 1.0))
        self.window = max(1, int(IN_FLIGHT_PER_CPU * cluster_cpus / cpus_per_job))
        self._initializer = initializer
        self._initargs = initargs
        self._token = uuid.uuid4().hex
        self._pending: list[Any] = []
        self._closed = False

    @property
    def owns_ray(self) -> bool:
        """True when this executor started (and ``close()`` shuts down) the Ray instance."""
        return self._owns_ray

    def run(self, fn: Callable[[J], R], jobs: Iterable[J]) -> Iterator[R]:
        """Yield ``fn(job)`` for each job in completion order; a job's exception is re-raised
        (as its own type) when its result is reached, and the jobs still queued are cancelled.
        """
        if self._closed:
            raise RuntimeError("RayExecutor is closed")
        ray = self._ray
        fn_ref = ray.put(fn)
        init_ref = ray.put(self._initializer)
        args_ref = ray.put(self._initargs)
        job_iter = iter(jobs)

        def submit(job: Any) -> None:
            ref = self._task.remote(fn_ref, job, init_ref, args_ref, self._token)
            self._pending.append(ref)

        try:
            for job in itertools.islice(job_iter, self.window):
                submit(job)
            while self._pending:
                done, self._pending = ray.wait(self._pending, num_returns=1)
                for ref in done:
                    result = ray.get(ref)
                    nxt = next(job_iter, _END)
                    if nxt is not _END:
                        submit(nxt)
                    yield result
        finally:
            self._cancel_pending()

    def _cancel_pending(self) -> None:
        for ref in self._pending:
            # A task that finished meanwhile cannot be cancelled; that is fine.
            with contextlib.suppress(Exception):
                self._ray.cancel(ref)
        self._pending = []

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._cancel_pending()
        if self._owns_ray and self._ray.is_initialized():
            self._ray.shutdown()

    def __enter__(self) -> RayExecutor:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
