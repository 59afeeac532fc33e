"""A client generated from openapi/openapi.json by openapi-python-client (a tool nobody here
wrote; its own environment .venv-openapi-client, made by `make setup`) works against a
running service: every operation, without and with the API key (X-API-Key on a plain
`Client`, Bearer on an `AuthenticatedClient`), with the deadline header; and a small caller
using a plain `Client` passes `mypy --strict`."""

from __future__ import annotations

import importlib
import importlib.util
import socket
import subprocess
import sys
import textwrap
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest
import uvicorn
from reliability_support import REPO, FakeBackend

from room_reasoner.config import Settings
from room_reasoner.http import create_app
from room_reasoner.runtime.service import ReasonerService

GENERATOR = REPO / ".venv-openapi-client" / "bin" / "openapi-python-client"
SPEC = REPO / "openapi" / "openapi.json"
PACKAGE = "hro_reasoner_client"
KEY = "generated-client-key"
CALLER = """
from hro_reasoner_client import Client
from hro_reasoner_client.api.scoring import affinity
from hro_reasoner_client.models import AffinityRequest, AffinityResponse, Frontier


def first_affinity(base_url: str, key: str) -> float:
    client = Client(base_url=base_url, headers={"X-API-Key": key})
    body = AffinityRequest(target="toilet", frontiers=[Frontier(objects=["sink"])])
    answer = affinity.sync(client=client, body=body, x_request_deadline_ms=5000)
    if not isinstance(answer, AffinityResponse):
        raise RuntimeError(f"no affinity: {answer!r}")
    return answer.affinities[0]
"""


@pytest.fixture(scope="module")
def generated(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Path, ModuleType]]:
    """The generated package, importable (its folder on sys.path while the module runs)."""
    if not GENERATOR.is_file():
        pytest.skip(f"{GENERATOR} missing: run `make setup` (installs openapi-python-client)")
    out = tmp_path_factory.mktemp("generated")
    config = out / "config.yaml"
    config.write_text(f"package_name_override: {PACKAGE}\nproject_name_override: hro-client\n")
    env = {"PATH": f"{GENERATOR.parent}:/usr/bin:/bin"}  # its post-hooks run its own ruff
    command = [str(GENERATOR), "generate", "--path", str(SPEC), "--meta", "none"]
    command += ["--output-path", str(out / PACKAGE), "--config", str(config)]
    done = subprocess.run(command, capture_output=True, text=True, env=env, timeout=120)
    assert done.returncode == 0 and (out / PACKAGE / "client.py").is_file(), done.stdout
    sys.path.insert(0, str(out))
    try:
        yield out, importlib.import_module(PACKAGE)
    finally:
        sys.path.remove(str(out))
        for name in [m for m in sys.modules if m == PACKAGE or m.startswith(PACKAGE + ".")]:
            del sys.modules[name]


@pytest.fixture(scope="module")
def base_url() -> Iterator[str]:
    """A real uvicorn server (the real app, a fake deterministic backend, an API key)."""
    settings = Settings(backend="hf", rate_limit_rps=0, api_key=KEY)
    service = ReasonerService(settings, FakeBackend())
    service.start(background=False)
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    config = uvicorn.Config(create_app(settings, service=service), port=port, log_level="warning")
    server = uvicorn.Server(config)
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not server.started:
        assert time.monotonic() < deadline and thread.is_alive(), "uvicorn did not start"
        time.sleep(0.05)
    yield f"http://127.0.0.1:{port}"
    server.should_exit = True
    thread.join(timeout=10)


def api(package: ModuleType, name: str) -> Any:
    return importlib.import_module(f"{PACKAGE}.api.{name}")


def test_every_operation_through_the_generated_client(generated, base_url) -> None:
    _, pkg = generated
    models = importlib.import_module(f"{PACKAGE}.models")
    room_distribution = api(pkg, "scoring.room_distribution")
    affinity = api(pkg, "scoring.affinity")
    room_adjacency = api(pkg, "scoring.room_adjacency")
    info, healthz = api(pkg, "service.info"), api(pkg, "operations.healthz")
    readyz, metrics = api(pkg, "operations.readyz"), api(pkg, "operations.metrics")
    frontiers = [models.Frontier(objects=["bed", "lamp"]), models.Frontier(objects=[])]
    rd_body = models.RoomDistributionRequest(frontiers=frontiers)
    af_body = models.AffinityRequest(target="bed", frontiers=frontiers)
    adj_body = models.RoomAdjacencyRequest(
        from_rooms=["kitchen", "Hallway"], seen_rooms=["kitchen"]
    )

    anonymous = pkg.Client(base_url=base_url)
    assert isinstance(healthz.sync(client=anonymous), models.HealthResponse)
    assert readyz.sync(client=anonymous).status == "ready"
    for call in (
        lambda c: room_distribution.sync_detailed(client=c, body=rd_body),
        lambda c: affinity.sync_detailed(client=c, body=af_body),
        lambda c: room_adjacency.sync_detailed(client=c, body=adj_body),
        lambda c: info.sync_detailed(client=c),
        lambda c: metrics.sync_detailed(client=c),
    ):
        refused = call(anonymous)
        assert refused.status_code == 401, refused.content
        assert isinstance(refused.parsed, models.ErrorResponse)
        assert refused.parsed.error.code == "unauthorized" and refused.parsed.error.details == []

    keyed = pkg.Client(base_url=base_url, headers={"X-API-Key": KEY})
    bearer = pkg.AuthenticatedClient(base_url=base_url, token=KEY)
    for client in (keyed, bearer):
        rd = room_distribution.sync(client=client, body=rd_body, x_request_deadline_ms=5000)
        assert isinstance(rd, models.RoomDistributionResponse), rd
        assert len(rd.distributions) == 2 and rd.evidence == [True, False]
        af = affinity.sync(client=client, body=af_body, x_request_deadline_ms=100)
        assert isinstance(af, models.AffinityResponse), af
        assert len(af.affinities) == 2 and af.target == "bed"
        adj = room_adjacency.sync(client=client, body=adj_body, x_request_deadline_ms=5000)
        assert isinstance(adj, models.RoomAdjacencyResponse), adj
        assert adj.from_rooms == ["kitchen", "hallway"] and adj.seen_rooms == ["kitchen"]
        assert len(adj.distributions) == 2 and len(adj.distributions[0]) == len(adj.rooms)
        unknown = models.RoomAdjacencyRequest(from_rooms=["garage"])
        refused_room = room_adjacency.sync_detailed(client=client, body=unknown)
        assert refused_room.status_code == 422 and isinstance(
            refused_room.parsed, models.ErrorResponse
        )
        assert "from_rooms[0] 'garage'" in refused_room.parsed.error.message
        served = info.sync(client=client)
        assert isinstance(served, models.InfoResponse) and served.ready
        text = metrics.sync(client=client)
        assert isinstance(text, str) and "hro_requests_total" in text
        # Out of the header's range: the typed 422 envelope names the header.
        bad = affinity.sync_detailed(client=client, body=af_body, x_request_deadline_ms=99)
        assert bad.status_code == 422 and isinstance(bad.parsed, models.ErrorResponse)
        assert "X-Request-Deadline-Ms" in bad.parsed.error.details[0].field


def test_a_caller_with_a_plain_client_passes_mypy_strict(generated, base_url) -> None:
    out, _ = generated
    caller = out / "caller.py"
    caller.write_text(textwrap.dedent(CALLER))
    # The generated package is followed for its types, its own errors not reported: its
    # client.py's `__exit__(*args)` does not type-check against the httpx pinned here (the
    # generator's template, not the spec; everything the caller touches is checked).
    command = [sys.executable, "-m", "mypy", "--strict", "--no-incremental"]
    command += ["--follow-imports=silent", str(caller)]
    done = subprocess.run(command, capture_output=True, text=True, cwd=out, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    sys.path.insert(0, str(out))
    try:
        spec = importlib.util.spec_from_file_location("caller", caller)
        assert spec and spec.loader
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        assert 0.0 <= module.first_affinity(base_url, KEY) <= 1.0
    finally:
        sys.path.remove(str(out))
