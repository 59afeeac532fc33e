"""The README's quick start, run as written: the `hro-reasoner serve` command on a free port,
every `curl` as the HTTP request it sends (the README's, then the probes and metrics of
docs/SERVICE.md), the Python snippet; each answer must have the shape of the answer the
document shows after it (the keys it shows, the same JSON types and list lengths, the same
strings; numbers may differ). The blocks are the fenced blocks of those documents whose info
string carries `quickstart` (commands, Python) or `quickstart-answer`."""

from __future__ import annotations

import contextlib
import io
import json
import os
import shlex
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from doc_text import DOCS, README, Block, curl_request, fenced_blocks, shown

from nav_agent.eval.local_service import free_port

DOCUMENTED_URL = "http://127.0.0.1:8000"
READY_TIMEOUT_S = 300.0  # a first start converts the packaged GGUF model (~30-45 s)
BIN = Path(sys.executable).parent
QUICKSTART_DOCS = (README, DOCS / "SERVICE.md")  # in the order their curls are sent


def shape_problems(documented: Any, actual: Any, where: str = "$") -> list[str]:
    """How `actual` differs in shape from the `documented` answer (empty: it matches)."""
    if isinstance(documented, dict):
        if not isinstance(actual, dict):
            return [f"{where}: documented an object, got {type(actual).__name__}"]
        problems = []
        for key, value in documented.items():
            if key not in actual:
                problems.append(f"{where}.{key}: documented, missing from the answer")
            else:
                problems += shape_problems(value, actual[key], f"{where}.{key}")
        return problems
    if isinstance(documented, list):
        if not isinstance(actual, list) or len(actual) != len(documented):
            return [f"{where}: documented a list of {len(documented)}, got {actual!r:.80}"]
        return [
            p
            for i, d in enumerate(documented)
            for p in shape_problems(d, actual[i], f"{where}[{i}]")
        ]
    if isinstance(documented, bool) or documented is None or isinstance(documented, str):
        return (
            [] if documented == actual else [f"{where}: documented {documented!r}, got {actual!r}"]
        )
    if isinstance(documented, int | float):
        ok = isinstance(actual, int | float) and not isinstance(actual, bool)
        return [] if ok else [f"{where}: documented a number, got {actual!r}"]
    return [f"{where}: cannot compare {documented!r}"]


def metrics_problems(documented: str, actual: str) -> list[str]:
    """Every documented metric line (name and labels; the value may differ) is in `actual`."""
    series = {line.rsplit(" ", 1)[0] for line in actual.splitlines() if not line.startswith("#")}
    return [
        f"metric {line.rsplit(' ', 1)[0]!r} is not in /metrics"
        for line in documented.strip().splitlines()
        if line.rsplit(" ", 1)[0] not in series
    ]


def doc_quickstart_blocks(doc: Path) -> list[Block]:
    """The blocks of one document marked quickstart or quickstart-answer, in order."""
    return [
        b
        for b in fenced_blocks(doc.read_text())
        if {"quickstart", "quickstart-answer"} & set(b.info)
    ]


def quickstart_blocks() -> list[Block]:
    blocks = [b for doc in QUICKSTART_DOCS for b in doc_quickstart_blocks(doc)]
    for doc in QUICKSTART_DOCS:
        assert doc_quickstart_blocks(doc), f"{shown(doc)} has no fenced blocks marked quickstart"
    return blocks


def commands(block: Block) -> list[str]:
    """The shell commands of a block, backslash continuations joined."""
    return [c.strip() for c in block.text.replace("\\\n", " ").split("\n") if c.strip()]


def serve_command(port: int) -> list[str]:
    found = [
        c
        for b in quickstart_blocks()
        if b.language == "sh"
        for c in commands(b)
        if c.startswith("hro-reasoner serve")
    ]
    assert len(found) == 1, f"the quick start must start the service once, found {found}"
    argv = shlex.split(found[0])
    assert "--port" in argv and argv[argv.index("--port") + 1] == "8000", (
        "the README serves on 8000"
    )
    argv[argv.index("--port") + 1] = str(port)
    return [str(BIN / argv[0]), *argv[1:]]


@pytest.fixture(scope="module")
def service(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, Path]]:
    port = free_port()
    log_path = tmp_path_factory.mktemp("quickstart") / "serve.log"
    with log_path.open("wb") as log:
        proc = subprocess.Popen(
            serve_command(port), stdout=log, stderr=subprocess.STDOUT, env=os.environ
        )
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + READY_TIMEOUT_S
        while time.monotonic() < deadline:
            assert proc.poll() is None, f"the service exited: {log_path.read_text()[-2000:]}"
            with contextlib.suppress(httpx.HTTPError):
                if httpx.get(f"{url}/readyz", timeout=2.0).status_code == 200:
                    break
            time.sleep(0.5)
        else:
            pytest.fail(f"not ready in {READY_TIMEOUT_S} s: {log_path.read_text()[-2000:]}")
        yield url, log_path
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def run_curls(url: str) -> dict[str, tuple[Any, Any]]:
    """Send every curl of the quick start and check each answer against the block after it.
    Returns {path: (documented answer, answer)} of the JSON answers."""
    answers: dict[str, tuple[Any, Any]] = {}
    for doc in QUICKSTART_DOCS:
        answers |= run_doc_curls(url, doc)
    return answers


def run_doc_curls(url: str, doc: Path) -> dict[str, tuple[Any, Any]]:
    """`run_curls` for the blocks of one document (an answer follows its command there)."""
    blocks = doc_quickstart_blocks(doc)
    answers: dict[str, tuple[Any, Any]] = {}
    for i, block in enumerate(blocks):
        if block.language != "sh":
            continue
        for command in commands(block):
            if command.startswith("hro-reasoner serve"):
                continue
            method, doc_url, headers, body = curl_request(command)
            assert doc_url.startswith(DOCUMENTED_URL), f"{doc_url}: not the served address"
            path = doc_url[len(DOCUMENTED_URL) :]
            response = httpx.request(method, url + path, headers=headers, content=body, timeout=120)
            assert response.status_code == 200, f"{command}: {response.status_code} {response.text}"
            documented = blocks[i + 1] if i + 1 < len(blocks) else None
            assert documented is not None and "quickstart-answer" in documented.info, (
                f"{shown(doc)} line {block.line}: no quickstart-answer block after {command!r}"
            )
            if documented.language == "json":
                expected = json.loads(documented.text)
                problems = shape_problems(expected, response.json())
                answers[path] = (expected, response.json())
            else:
                problems = metrics_problems(documented.text, response.text)
            where = f"{shown(doc)} line {documented.line} ({path})"
            assert not problems, f"{where}:\n" + "\n".join(problems)
    return answers


@pytest.mark.slow
def test_quickstart_runs_as_written(service: tuple[str, Path]) -> None:
    url, log_path = service
    port = url.rsplit(":", 1)[1]
    assert f"API docs: http://127.0.0.1:{port}/docs" in log_path.read_text(), "serve logs /docs"
    answers = run_curls(url)
    by_endpoint = {path.rsplit("/", 1)[-1]: answer for path, answer in answers.items()}
    assert {"room-distribution", "affinity", "healthz", "readyz", "info"} <= set(by_endpoint)
    snippets = [b for b in quickstart_blocks() if b.language == "python"]
    assert len(snippets) == 1, "the quick start has one Python snippet"
    namespace: dict[str, Any] = {}
    with contextlib.redirect_stdout(io.StringIO()) as printed:
        exec(snippets[0].text.replace(DOCUMENTED_URL, url), namespace)
    assert printed.getvalue().strip(), "the snippet prints its answers"
    for name, endpoint in (
        ("distribution", "room-distribution"),
        ("affinity", "affinity"),
        ("info", "info"),
    ):
        problems = shape_problems(by_endpoint[endpoint][0], namespace[name])
        assert not problems, f"the snippet's {name} differs from the README's answer: {problems}"


def test_shape_check_catches_a_changed_answer() -> None:
    documented = {"rooms": ["a", "b"], "distributions": [[0.5, 0.5]], "evidence": [True]}
    assert not shape_problems(documented, {**documented, "distributions": [[0.4, 0.6]], "extra": 1})
    assert shape_problems(documented, {"rooms": ["a", "b"], "evidence": [True]})  # key gone
    assert shape_problems(documented, {**documented, "rooms": ["a"]})  # length
    assert shape_problems(documented, {**documented, "evidence": [False]})  # value of a flag
    assert shape_problems(documented, {**documented, "distributions": [["0.5", 0.5]]})  # type
    assert metrics_problems('hro_ready 1.0\nhro_x{a="b"} 2', 'hro_ready 0.0\nhro_x{a="b"} 5') == []
    assert metrics_problems("hro_gone 1.0", "hro_ready 1.0")


def test_every_quickstart_command_is_understood() -> None:
    """Each command line of a quickstart block is the service start or a curl the test sends."""
    for block in quickstart_blocks():
        if block.language == "sh":
            for command in commands(block):
                if not command.startswith("hro-reasoner serve"):
                    curl_request(command)  # raises on anything else
    with pytest.raises(ValueError):
        curl_request("curl --compressed http://127.0.0.1:8000/info")
