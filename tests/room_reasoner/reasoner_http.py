"""The HTTP test helpers of the reasoner's route tests: an app over a given backend, and the
check of the error envelope."""

from __future__ import annotations

from typing import Any

from fastapi.testclient import TestClient

from room_reasoner.config import Settings
from room_reasoner.http import create_app


def make_client(backend: Any, **settings: Any) -> TestClient:
    """A TestClient of the app over `backend` (backend "hf" settings plus `settings`), the
    model loaded before the first request."""
    app = create_app(Settings(backend="hf", **settings), backend=backend, load_in_background=False)
    return TestClient(app)


def assert_envelope(resp: Any, status: int, code: str | None = None) -> dict:
    """The response is the error envelope with `status`, a message and (if given) `code`."""
    assert resp.status_code == status, resp.text
    err = resp.json()["error"]
    assert err["status"] == status and isinstance(err["message"], str) and err["message"]
    if code:
        assert err["code"] == code
    return err
