"""Schema fuzzing of the reasoner API from its own OpenAPI spec with schemathesis, in-process
(ASGI transport) against the real app (create_app: the real routes, validation, middleware
and error handlers) over a fake deterministic scoring backend (the packaged LM would take
minutes for the ~2,500 requests): every default schemathesis check, including
positive_data_acceptance (every request the spec allows is answered 2xx) and
negative_data_rejection (every request it forbids is answered 4xx), at a fixed seed."""

from __future__ import annotations

import pytest
import schemathesis
from hypothesis import HealthCheck, seed, settings
from pydantic import TypeAdapter, ValidationError
from reliability_support import FakeBackend
from starlette.types import ASGIApp, Receive, Scope, Send

from room_reasoner.config import DEFAULT_ROOMS, Settings
from room_reasoner.domain.labels import normalize_label
from room_reasoner.domain.schemas import Label
from room_reasoner.http import create_app
from room_reasoner.http.security import OPEN_PATHS
from room_reasoner.runtime.service import ReasonerService

# Generated requests per operation and generation mode (positive, negative), besides the
# examples and the coverage phase's boundary cases.
MAX_EXAMPLES = 200
SEED = 20261222
# Requests sent per operation label (for the count check below).
CASES: dict[str, int] = {}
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


def distinct_after_normalisation(_ctx: object, body: object) -> bool:
    """The one rule the spec states in words only (JSON Schema cannot say it): the `rooms` /
    `goals` entries are distinct after normalisation (`uniqueItems` covers exact copies).
    Bodies breaking it are not generated; test_api_contract checks the 422 for them."""
    if not isinstance(body, dict):
        return True
    for key in ("rooms", "goals"):
        values = body.get(key)
        if isinstance(values, list) and all(isinstance(v, str) for v in values):
            names = [normalize_label(v) for v in values]
            if len(set(names)) != len(names):
                return False
    return True


_LABEL = TypeAdapter(Label)


def _is_label(value: object) -> bool:
    try:
        _LABEL.validate_python(value)
    except ValidationError:
        return False
    return True


def rooms_of_the_list(body: object) -> object:
    """The other rule stated in words only: /room-adjacency's `from_rooms` and `seen_rooms`
    entries are rooms of the room list (`rooms`, else the defaults). Each generated entry that
    is a valid label becomes a room of that list (the k-th entry the (k mod n)-th room): one
    valid label for another, so a body the spec allows stays allowed and one it forbids stays
    forbidden. test_room_adjacency_api checks the 422 for rooms outside the list."""
    if not isinstance(body, dict) or "from_rooms" not in body:
        return body
    rooms = body.get("rooms")
    choices = rooms if isinstance(rooms, list) and rooms else list(DEFAULT_ROOMS)
    for key in ("from_rooms", "seen_rooms"):
        values = body.get(key)
        if isinstance(values, list):
            body[key] = [
                choices[k % len(choices)] if _is_label(v) else v for k, v in enumerate(values)
            ]
    return body


def adjacency_rooms_of_the_list(_ctx: object, case: schemathesis.Case) -> schemathesis.Case:
    """`rooms_of_the_list` on every case's body (a case hook: the coverage phase's boundary
    cases and the examples pass through case hooks, not body hooks)."""
    case.body = rooms_of_the_list(case.body)
    return case


def fuzzed(app: ASGIApp, **kwargs: object) -> schemathesis.BaseSchema:
    """The app's served spec, generating valid requests (scored by the fake backend) and
    requests the spec forbids (each must get a 4xx)."""
    loaded = schemathesis.openapi.from_asgi("/openapi.json", app, **kwargs)
    loaded.config.generation.update(
        modes=[schemathesis.GenerationMode.POSITIVE, schemathesis.GenerationMode.NEGATIVE]
    )
    loaded.hook("filter_body")(distinct_after_normalisation)
    loaded.hook("map_case")(adjacency_rooms_of_the_list)
    return loaded


schema = fuzzed(build_app())


@schema.parametrize()
@seed(SEED)
@settings(
    max_examples=MAX_EXAMPLES,
    deadline=None,
    suppress_health_check=list(HealthCheck),
    database=None,
)
def test_api_conforms_to_its_spec(case) -> None:
    CASES[case.operation.label] = CASES.get(case.operation.label, 0) + 1
    case.call_and_validate()  # every check schemathesis enables by default


def test_each_scoring_operation_was_fuzzed_with_at_least_max_examples() -> None:
    """The POST operations (the only ones with inputs beyond the key) got their examples."""
    if not CASES:
        pytest.skip("run with test_api_conforms_to_its_spec (the counts come from it)")
    print("schemathesis requests per operation:", CASES)
    posts = {label: n for label, n in CASES.items() if label.startswith("POST")}
    assert len(posts) == 3 and min(posts.values()) >= MAX_EXAMPLES, CASES


# The same app with an API key: authorised requests behave as above, and the same request
# without the key gets 401 (the probes stay open).
API_KEY = "fuzz-key"
KEYED_EXAMPLES = 20
keyed_schema = fuzzed(
    build_app(Settings(backend="hf", rate_limit_rps=0, api_key=API_KEY)),
    headers={"X-API-Key": API_KEY},  # for fetching the spec, which is protected too
)


@keyed_schema.parametrize()
@seed(SEED)
@settings(
    max_examples=KEYED_EXAMPLES,
    deadline=None,
    suppress_health_check=list(HealthCheck),
    database=None,
)
def test_api_with_a_key_conforms_and_refuses_missing_keys(case) -> None:
    bare = case.call()
    if case.path in OPEN_PATHS:
        assert bare.status_code != 401, bare.text
    else:
        assert bare.status_code == 401, (case.path, bare.status_code, bare.text)
        assert bare.json()["error"]["code"] == "unauthorized"
    case.call_and_validate(headers={"X-API-Key": API_KEY})
