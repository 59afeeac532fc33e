"""The load test's response accounting (scripts/load_test.py): what counts as a shed answer,
how long a client backs off, and the report of admitted latency and shed share."""

from __future__ import annotations

import importlib.util
import sys
from collections import Counter
from pathlib import Path

import httpx
import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "load_test.py"


@pytest.fixture(scope="module")
def load_test():
    spec = importlib.util.spec_from_file_location("load_test_script", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["load_test_script"] = module
    spec.loader.exec_module(module)
    return module


def error(status: int, code: str, retry_after: str | None = None) -> httpx.Response:
    headers = {"Retry-After": retry_after} if retry_after is not None else {}
    return httpx.Response(status, json={"error": {"code": code}}, headers=headers)


def test_response_kinds_and_which_are_overload_answers(load_test) -> None:
    assert load_test.response_kind(httpx.Response(200, json={})) == "200"
    assert load_test.response_kind(error(429, "overloaded")) == "429 overloaded"
    assert load_test.response_kind(error(503, "deadline_exceeded")) == "503 deadline_exceeded"
    assert load_test.response_kind(httpx.Response(500, text="boom")) == "500 ?"
    assert "503 deadline_exceeded" in load_test.SHED_KINDS
    assert "503 not_ready" not in load_test.SHED_KINDS  # a restart mid-run is a failure


def test_backoff_is_the_capped_retry_after_of_overload_answers_only(load_test) -> None:
    assert load_test.backoff_s(error(429, "overloaded", "3"), cap=10) == 3.0
    assert load_test.backoff_s(error(503, "deadline_exceeded", "60"), cap=10) == 10.0
    assert load_test.backoff_s(error(429, "overloaded", "soon"), cap=10) == 0.0
    assert load_test.backoff_s(httpx.Response(200, json={}), cap=10) == 0.0
    assert load_test.backoff_s(None, cap=10) == 0.0


def test_report_gives_admitted_percentiles_and_shed_share(load_test, capsys) -> None:
    codes = Counter({"200": 2, "429 overloaded": 6, "503 deadline_exceeded": 2})
    load_test.report("all", codes, [0.1, 0.3], wall=10.0)
    out = capsys.readouterr().out
    assert "10 requests in 10.0 s" in out and "admitted (200) p50 200 ms" in out
    assert "shed 429 60.0%, 503 20.0%" in out
