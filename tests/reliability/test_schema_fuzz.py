"""Schema fuzzing of the reasoner API from its own OpenAPI spec with schemathesis, in-process
(ASGI transport) against the app with a fake deterministic backend: no 5xx, and every
response's status code, content type, headers and body conform to the spec."""

from __future__ import annotations

import schemathesis
from hypothesis import HealthCheck, settings
from reliability_support import FakeBackend
from starlette.types import ASGIApp, Receive, Scope, Send

from room_reasoner.config import Settings
from room_reasoner.http import create_app
from room_reasoner.http.security import OPEN_PATHS
from room_reasoner.runtime.service import ReasonerService

# Generated requests per operation (bounded so the whole file runs in well under a minute).
MAX_EXAMPLES = 100
# Checks of every response: no 5xx; status, content type, headers and body as in the spec;
# and bodies the spec forbids are refused with a 4xx. (positive_data_acceptance is not
# used: the service also refuses what JSON Schema cannot say, e.g. a label that is only
# underscores, or two room names that normalise to the same one.)
CHECKS = [
    schemathesis.checks.not_a_server_error,
    schemathesis.checks.status_code_conformance,
    schemathesis.checks.content_type_conformance,
    schemathesis.checks.response_headers_conformance,
    schemathesis.checks.response_schema_conformance,
    schemathesis.checks.negative_data_rejection,
]
# Rate limit off: fuzzing sends far more than a client would.
SETTINGS = Settings(backend="hf", rate_limit_rps=0)


def build_app(service_settings: Settings = SETTINGS) -> ASGIApp:
    """The app over a started service; lifespan events are acknowledged without running the
    app's own (which would close the service after the first call's client)."""
    service = ReasonerService(service_settings, FakeBackend())
    service.start(background=False)
    app = create_app(service_settings, service=service)

    async def without_lifespan(scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "lifespan":
            await app(scope, receive, send)
            return
        while True:
            message = await receive()
            if message["type"] == "lifespan.startup":
                await send({"type": "lifespan.startup.complete"})
            elif message["type"] == "lifespan.shutdown":
                await send({"type": "lifespan.shutdown.complete"})
                return

    return without_lifespan


schema = schemathesis.openapi.from_asgi("/openapi.json", build_app())
# Valid bodies (scored by the fake backend) and bodies the spec forbids (must get a 4xx).
schema.config.generation.update(
    modes=[schemathesis.GenerationMode.POSITIVE, schemathesis.GenerationMode.NEGATIVE]
)


@schema.parametrize()
@settings(
    max_examples=MAX_EXAMPLES,
    deadline=None,
    suppress_health_check=list(HealthCheck),
    derandomize=True,
)
def test_api_conforms_to_its_spec(case) -> None:
    case.call_and_validate(checks=CHECKS)


# The same app with an API key: authorised requests behave as above, and the same request
# without the key gets 401 (the probes stay open).
API_KEY = "fuzz-key"
KEYED_EXAMPLES = 20
keyed_schema = schemathesis.openapi.from_asgi(
    "/openapi.json",
    build_app(Settings(backend="hf", rate_limit_rps=0, api_key=API_KEY)),
    headers={"X-API-Key": API_KEY},  # for fetching the spec, which is protected too
)
keyed_schema.config.generation.update(
    modes=[schemathesis.GenerationMode.POSITIVE, schemathesis.GenerationMode.NEGATIVE]
)


@keyed_schema.parametrize()
@settings(
    max_examples=KEYED_EXAMPLES,
    deadline=None,
    suppress_health_check=list(HealthCheck),
    derandomize=True,
)
def test_api_with_a_key_conforms_and_refuses_missing_keys(case) -> None:
    bare = case.call()
    if case.path in OPEN_PATHS:
        assert bare.status_code != 401, bare.text
    else:
        assert bare.status_code == 401, (case.path, bare.status_code, bare.text)
        assert bare.json()["error"]["code"] == "unauthorized"
    case.call_and_validate(headers={"X-API-Key": API_KEY}, checks=CHECKS)
