"""Serve the room reasoner app with Ray Serve: N replicas over a Ray cluster.

Each replica runs the whole FastAPI app of ``room_reasoner.http.app.create_app`` (same routes,
validation, error envelope and metrics as ``hro-reasoner serve``) with its own model copy and
its own micro-batcher; Ray Serve's proxy spreads HTTP requests over the replicas, and lets up
to ``max_ongoing_requests`` requests into each replica at once so that the micro-batcher can
merge them into one forward pass. A replica counts as started only once its model is loaded
and warmed, and Ray Serve's periodic health check asks the app's own ``/readyz`` (a replica
that fails it is replaced).

Ray is an optional extra: ``pip install 'hro-room-reasoner[ray]'``.

Run it (on a cluster node, or with a local Ray instance when there is no cluster)::

    python -m room_reasoner.ray_serve --replicas 2 --backend packaged --port 8000
    python -m room_reasoner.ray_serve --address auto --replicas 4 --backend hf --model gpt2
    serve run room_reasoner.ray_serve:build_app replicas=2 backend=packaged

Settings given here (backend, model, scoring, ...) are sent to every replica, which reads the
rest from its own ``HRO_*`` environment (``Settings.from_env``), so each node uses its own
cache folder.
"""

from __future__ import annotations

import argparse
import asyncio
import sys
from collections.abc import Callable
from dataclasses import fields
from typing import Any

try:
    import ray
    from ray import serve
    from ray.serve import Application
except ImportError as exc:  # pragma: no cover - depends on the install
    raise ImportError(
        "room_reasoner.ray_serve needs Ray Serve: pip install 'hro-room-reasoner[ray]'"
    ) from exc

import httpx
from fastapi import FastAPI

from room_reasoner.config import (
    BACKENDS,
    SCORING_MODES,
    Settings,
    SettingsError,
    parse_setting,
)
from room_reasoner.http.app import create_app
from room_reasoner.runtime.backends.base import ScoringBackend

# Replicas when not given (two fit a 2-core machine with the packaged 135M model).
DEFAULT_REPLICAS = 2
# CPUs Ray reserves per replica (torch threads are set by the replica's Settings).
DEFAULT_CPUS_PER_REPLICA = 1.0
# Requests Ray Serve lets into one replica at a time. Matches the service's own scoring queue
# (config.DEFAULT_MAX_QUEUE) so concurrent requests reach the micro-batcher together.
DEFAULT_MAX_ONGOING_REQUESTS = 64
# Seconds between Ray Serve health checks of a replica, and how long one may take.
HEALTH_CHECK_PERIOD_S = 10.0
HEALTH_CHECK_TIMEOUT_S = 30.0
# Seconds a replica may take to shut down (finishes in-flight requests first).
GRACEFUL_SHUTDOWN_TIMEOUT_S = 20.0
DEFAULT_APP_NAME = "hro-reasoner"
DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8000
READY_PATH = "/readyz"

SETTINGS_FIELDS = frozenset(f.name for f in fields(Settings))


def replica_settings(overrides: dict[str, Any]) -> Settings:
    """The replica's settings: its own HRO_* environment with the deployment's overrides."""
    unknown = sorted(set(overrides) - SETTINGS_FIELDS)
    if unknown:
        raise SettingsError(
            f"unknown reasoner settings {unknown}; known: {sorted(SETTINGS_FIELDS)}"
        )
    return Settings.from_env().with_overrides(**overrides)


@serve.ingress()
class ReasonerDeployment:
    """One replica: the reasoner app with its model loaded before the replica takes traffic.

    ``backend_factory`` (optional, picklable) builds the scoring backend inside the replica;
    by default the backend comes from the settings (``backends.build_backend``).
    """

    async def __init__(  # type: ignore[misc]  # Ray Serve awaits an async __init__
        self,
        overrides: dict[str, Any],
        backend_factory: Callable[[], ScoringBackend] | None = None,
    ) -> None:
        settings = replica_settings(overrides)
        backend = backend_factory() if backend_factory is not None else None
        self._app: FastAPI = create_app(settings, backend=backend)
        service = self._app.state.service
        # Load and warm the model in a thread (not on the replica's event loop); a load error
        # fails the replica's start, which Ray Serve reports and retries.
        await asyncio.to_thread(service.start, background=False)
        self._probe = httpx.AsyncClient(
            transport=httpx.ASGITransport(app=self._app), base_url="http://replica"
        )

    def __serve_build_asgi_app__(self) -> FastAPI:
        return self._app

    async def check_health(self) -> None:
        """Ray Serve's health check: the app's own readiness endpoint must answer 200."""
        resp = await self._probe.get(READY_PATH)
        if resp.status_code != 200:
            raise RuntimeError(f"{READY_PATH} answered {resp.status_code}: {resp.text[:200]}")


def reasoner_app(
    overrides: dict[str, Any] | None = None,
    *,
    replicas: int = DEFAULT_REPLICAS,
    cpus_per_replica: float = DEFAULT_CPUS_PER_REPLICA,
    max_ongoing_requests: int = DEFAULT_MAX_ONGOING_REQUESTS,
    backend_factory: Callable[[], ScoringBackend] | None = None,
) -> Application:
    """The Ray Serve application (pass it to ``serve.run``)."""
    overrides = dict(overrides or {})
    replica_settings(overrides)  # fail here, in the driver, on a bad setting
    if replicas < 1:
        raise ValueError(f"replicas must be >= 1, got {replicas}")
    if cpus_per_replica <= 0:
        raise ValueError(f"cpus_per_replica must be > 0, got {cpus_per_replica}")
    if max_ongoing_requests < 1:
        raise ValueError(f"max_ongoing_requests must be >= 1, got {max_ongoing_requests}")
    deployment = serve.deployment(
        ReasonerDeployment,
        name="ReasonerDeployment",
        num_replicas=replicas,
        ray_actor_options={"num_cpus": cpus_per_replica},
        max_ongoing_requests=max_ongoing_requests,
        health_check_period_s=HEALTH_CHECK_PERIOD_S,
        health_check_timeout_s=HEALTH_CHECK_TIMEOUT_S,
        graceful_shutdown_timeout_s=GRACEFUL_SHUTDOWN_TIMEOUT_S,
    )
    return deployment.bind(overrides, backend_factory)


_RAY_ARGS = {"replicas": int, "max_ongoing_requests": int, "cpus_per_replica": float}


def build_app(args: dict[str, str]) -> Application:
    """Builder for ``serve run room_reasoner.ray_serve:build_app key=value ...``.

    Keys: replicas, cpus_per_replica, max_ongoing_requests, and any Settings field
    (backend, model, scoring, max_batch_sentences, openai_base_url, ...).
    """
    ray_args: dict[str, Any] = {}
    overrides: dict[str, Any] = {}
    for key, raw in args.items():
        try:
            if key in _RAY_ARGS:
                ray_args[key] = _RAY_ARGS[key](raw)
            elif key in SETTINGS_FIELDS:
                overrides[key] = parse_setting(key, str(raw))
            else:
                raise SettingsError(
                    f"unknown argument {key!r}; use {sorted(_RAY_ARGS)} or a Settings field"
                )
        except ValueError as exc:
            raise SettingsError(f"{key}={raw!r}: {exc}") from exc
    return reasoner_app(overrides, **ray_args)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m room_reasoner.ray_serve",
        description="Serve the HRO room reasoner with Ray Serve replicas.",
    )
    p.add_argument("--address", default=None, help="Ray cluster address (default: local Ray)")
    p.add_argument("--host", default=DEFAULT_HOST, help="HTTP proxy host (0.0.0.0: all)")
    p.add_argument("--port", type=int, default=DEFAULT_PORT)
    p.add_argument("--replicas", type=int, default=DEFAULT_REPLICAS)
    p.add_argument("--cpus-per-replica", type=float, default=DEFAULT_CPUS_PER_REPLICA)
    p.add_argument("--max-ongoing-requests", type=int, default=DEFAULT_MAX_ONGOING_REQUESTS)
    p.add_argument("--backend", choices=BACKENDS, default=None)
    p.add_argument("--model", default=None, help="hf model id/folder or served model name")
    p.add_argument("--scoring", choices=SCORING_MODES, default=None)
    p.add_argument("--openai-base-url", default=None, help="backend openai: engine URL")
    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    overrides = {
        k: v
        for k, v in {
            "backend": args.backend,
            "model": args.model,
            "scoring": args.scoring,
            "openai_base_url": args.openai_base_url,
        }.items()
        if v is not None
    }
    try:
        app = reasoner_app(
            overrides,
            replicas=args.replicas,
            cpus_per_replica=args.cpus_per_replica,
            max_ongoing_requests=args.max_ongoing_requests,
        )
    except (SettingsError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    ray.init(address=args.address)
    serve.start(http_options={"host": args.host, "port": args.port})
    print(f"serving {DEFAULT_APP_NAME} on http://{args.host}:{args.port} (Ctrl-C stops)")
    try:
        serve.run(app, name=DEFAULT_APP_NAME, route_prefix="/", blocking=True)
    except KeyboardInterrupt:
        serve.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
