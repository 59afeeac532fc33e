"""scripts/check_vllm.py (`make check-vllm`) without vLLM: its comparison, its tolerance, and
every way out (match, mismatch, engine that exits, wrong dtype, time-out), each of which must
stop the servers it started. A fake engine (scripts/fake_vllm.py) takes vLLM's place; the
reasoner it checks is the real `hro-reasoner serve --backend openai` subprocess. The live
check itself needs .venv-vllm and runs as `make check-vllm`, not here."""

from __future__ import annotations

import copy
import importlib.util
import os
import signal
import socket
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
from reliability_support import REPO, SCRIPTS

from room_reasoner.config import Settings
from room_reasoner.inprocess import InProcessReasoner

# One scoring mode keeps the end-to-end runs short (one reasoner start each); calibrated is
# the default mode and the one with the widest tolerance, so the perturbation test is hardest.
MODE = "calibrated"
# Continuation tokens per label assumed by the fake runs (no real tokenizer is loaded).
FAKE_TOKENS = 3
# Time-out of the end-to-end runs that should finish (s) and of the one that should time out.
RUN_TIMEOUT_S = 240
SHORT_TIMEOUT_S = 4
# Seconds to wait for a stopped process to disappear.
GONE_TIMEOUT_S = 10.0


def _load_check() -> ModuleType:
    spec = importlib.util.spec_from_file_location("check_vllm", REPO / "scripts/check_vllm.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["check_vllm"] = module
    spec.loader.exec_module(module)
    return module


cv = _load_check()


@pytest.fixture
def fake_python(tmp_path: Path) -> Path:
    """An executable that takes vLLM's command line and runs the fake engine with it."""
    exe = tmp_path / "fake-vllm-python"
    exe.write_text(f'#!/bin/sh\nexec "{sys.executable}" "{SCRIPTS / "fake_vllm.py"}" "$@"\n')
    exe.chmod(0o755)
    return exe


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


@pytest.fixture
def fake_engine_url(fake_python: Path, tmp_path: Path) -> Iterator[str]:
    """A fake engine of our own (same numbers as the one the check starts)."""
    port = _free_port()
    cmd = [str(fake_python), "--served-model-name", cv.SERVED_MODEL_NAME, "--port", str(port)]
    url = f"http://127.0.0.1:{port}"
    server = cv.start_server("reference engine", cmd, dict(os.environ), tmp_path / "ref.log", url)
    try:
        cv.wait_ready(server, "/health", 60)
        yield url
    finally:
        server.stop()


def _openai_reference(url: str) -> dict[str, list[dict]]:
    settings = Settings(
        backend="openai", openai_base_url=url, model=cv.SERVED_MODEL_NAME, scoring=MODE
    )
    with InProcessReasoner(settings) as reasoner:
        return {
            MODE: [
                reasoner.room_distribution(c.body)
                if c.endpoint == "/room-distribution"
                else reasoner.affinity(c.body)
                for c in cv.CASES
            ]
        }


def _run(args: list[str]) -> int:
    """check_vllm.main with this process's signal handlers restored afterwards."""
    saved = {s: signal.getsignal(s) for s in (signal.SIGALRM, signal.SIGTERM, signal.SIGHUP)}
    try:
        return cv.main(args)
    finally:
        signal.alarm(0)
        for sig, handler in saved.items():
            signal.signal(sig, handler)


def _patch(monkeypatch: pytest.MonkeyPatch, tmp_path: Path, answers: dict) -> list[int]:
    """Reference answers and token counts without the packaged model; returns the list that
    collects the pid of every server the check starts."""
    info = {"model": cv.SERVED_MODEL_NAME, "dtype": "float32"}
    monkeypatch.setattr(cv, "reference_answers", lambda modes: (answers, tmp_path, info))
    names = [c.name for c in cv.CASES]
    monkeypatch.setattr(cv, "continuation_tokens", lambda _: dict.fromkeys(names, FAKE_TOKENS))
    started: list[int] = []
    real_start = cv.start_server

    def recording_start(*args: object, **kwargs: object):
        server = real_start(*args, **kwargs)
        started.append(server.proc.pid)
        return server

    monkeypatch.setattr(cv, "start_server", recording_start)
    return started


# Reference answers of the runs that stop before comparing (only the LM-fallback check reads
# them, before vLLM starts).
NOT_COMPARED = {MODE: [{"target_rooms_source": "language_model"}] * len(cv.CASES)}


def _args(fake_python: Path, tmp_path: Path, timeout: float = RUN_TIMEOUT_S) -> list[str]:
    return [
        "--vllm-python",
        str(fake_python),
        "--scoring",
        MODE,
        "--timeout",
        str(timeout),
        "--logs",
        str(tmp_path / "logs"),
    ]


def _gone(pid: int) -> bool:
    """True when the process no longer exists (or is a zombie waiting for its parent)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return True
    return state in ("Z", "X")


def _wait_gone(pids: list[int]) -> list[int]:
    deadline = time.monotonic() + GONE_TIMEOUT_S
    while time.monotonic() < deadline and not all(_gone(p) for p in pids):
        time.sleep(0.1)
    return [p for p in pids if not _gone(p)]


def _group_members(leaders: list[int]) -> list[int]:
    """Live processes whose process group is one of the leaders' (the servers' children)."""
    out = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            fields = (proc / "stat").read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if int(fields[2]) in leaders and fields[0] not in ("Z", "X"):
            out.append(int(proc.name))
    return out


def _no_servers_left(started: list[int]) -> None:
    """Every server the check started, and everything in its process group, is gone."""
    assert started, "the check started no server"
    assert _wait_gone(started) == []
    assert _group_members(started) == []


# --------------------------------------------------------------------------- the arithmetic
def test_softmax_halves_score_errors() -> None:
    """The docstring's bound: score errors of at most E move probabilities by at most E/2."""
    rng = np.random.default_rng(0)
    e = 0.01
    worst = 0.0
    for _ in range(2000):
        scores = rng.normal(0, 3, size=rng.integers(2, 9))
        noise = rng.uniform(-e, e, size=scores.shape)
        p = np.exp(scores - scores.max())
        q = np.exp(scores + noise - (scores + noise).max())
        worst = max(worst, float(np.abs(p / p.sum() - q / q.sum()).max()))
    # E/2 is a first-order bound; the second-order term is below E**2.
    assert worst <= e / 2 + e**2
    assert worst > e / 10  # the bound is not vacuous: random errors come close to it


def test_tolerance_per_mode() -> None:
    n = 4
    tol = cv.TOKEN_LOGPROB_TOL
    assert cv.prob_tolerance("sentence_mean", n) == pytest.approx(tol / 2)
    assert cv.prob_tolerance("room_mean", n) == pytest.approx(tol / 2)
    assert cv.prob_tolerance("room_loglik", n) == pytest.approx(n * tol / 2)
    assert cv.prob_tolerance("calibrated", n) == pytest.approx(n * tol)
    # object_nb: the per-token room rows summed over at most 12 objects at the fitted scale
    # bound it (2 * 12 * a tol), above the target row's 2 n tol for n = 4
    assert cv.prob_tolerance("object_nb", n) == pytest.approx(12 * cv.LM_OBJECT_NB.scale * tol)
    assert cv.prob_tolerance("object_nb", 40) == pytest.approx(40 * tol)
    assert set(cv.MODE_SCORE_FACTOR) == set(cv.OPENAI_SCORING_MODES)
    assert (
        "object_nb_prefix" in cv.SCORING_MODES and "object_nb_prefix" not in cv.OPENAI_SCORING_MODES
    )


def test_label_tokens_counts_the_longest_label() -> None:
    def tokenizer(text: str, add_special_tokens: bool = True) -> dict:
        assert not add_special_tokens
        return {"input_ids": text.split("-")}

    assert cv.label_tokens(tokenizer, ["a", "walk-in-closet", "b-c"]) == 3


def test_vllm_dtype_from_its_engine_line() -> None:
    line = (
        "INFO [core.py:133] Initializing a V1 LLM engine (v0.32.0) with config: model='m', "
        "dtype=torch.float32, max_seq_len=512"
    )
    assert cv.vllm_dtype(f"start\n{line}\n") == "float32"
    assert cv.vllm_dtype("no such line") is None


def test_cases_cover_what_the_check_promises() -> None:
    counts = {len(f["objects"]) for c in cv.CASES for f in c.body["frontiers"]}
    assert 0 in counts and max(counts) > 12
    assert {c.endpoint for c in cv.CASES} == {"/room-distribution", "/affinity"}
    labels = {lab for c in cv.CASES for lab in cv.case_labels(c)}
    assert any(" " in lab or "-" in lab for lab in labels)  # multi-token room and goal names
    assert {c.body.get("method", "room") for c in cv.CASES if c.endpoint == "/affinity"} == {
        "room",
        "object",
    }


def _answer(**over: object) -> dict:
    base = {
        "rooms": ["a", "b"],
        "distributions": [[0.25, 0.75], [0.5, 0.5]],
        "evidence": [True, False],
        "objects": [["bed"], []],
        "dropped": [[], []],
        "scoring": MODE,
        "backend": "openai",
    }
    return {**base, **over}


def test_compare_passes_equal_answers_and_names_each_difference() -> None:
    case = cv.Case(
        "c", "/room-distribution", {"frontiers": [{"objects": ["bed"]}, {"objects": []}]}
    )
    tol = 1e-3
    assert all(r.ok for r in cv.compare(MODE, case, _answer(), _answer(), tol))
    shifted = _answer(distributions=[[0.25 + 2 * tol, 0.75 - 2 * tol], [0.5, 0.5]])
    rows = cv.compare(MODE, case, _answer(), shifted, tol)
    assert not rows[0].ok and rows[1].ok
    assert "max |dp|" in rows[0].problems[0]
    rows = cv.compare(MODE, case, _answer(), _answer(objects=[["bed", "lamp"], []]), tol)
    assert any("objects" in p for p in rows[0].problems)
    rows = cv.compare(MODE, case, _answer(), _answer(backend="packaged"), tol)
    assert any("not openai" in p for p in rows[0].problems)


# --------------------------------------------------------------------------- the ways out
@pytest.mark.slow
def test_matching_engine_passes_and_a_perturbed_reference_fails(
    fake_python: Path,
    fake_engine_url: str,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    reference = _openai_reference(fake_engine_url)
    started = _patch(monkeypatch, tmp_path, reference)
    assert _run(_args(fake_python, tmp_path)) == 0
    out = capsys.readouterr().out
    assert "check-vllm: PASS" in out and "max |p_packaged - p_openai| = 0.00e+00" in out
    assert len(started) == 2  # the engine and one reasoner
    _no_servers_left(started)

    # One probability moved by twice the tolerance of its case (n = FAKE_TOKENS): caught.
    broken = copy.deepcopy(reference)
    dist = broken[MODE][0]["distributions"][1]
    step = 2 * cv.prob_tolerance(MODE, FAKE_TOKENS)
    dist[0] += step
    dist[1] -= step
    started = _patch(monkeypatch, tmp_path, broken)
    assert _run(_args(fake_python, tmp_path)) == 1
    captured = capsys.readouterr()
    assert "FAIL" in captured.out and "check-vllm: FAIL, 1 of" in captured.err
    _no_servers_left(started)


def test_timeout_stops_the_engine_and_its_children(
    fake_python: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    pids = tmp_path / "pids"
    monkeypatch.setenv("FAKE_VLLM_MODE", "hang")
    monkeypatch.setenv("FAKE_VLLM_PIDS", str(pids))
    started = _patch(monkeypatch, tmp_path, NOT_COMPARED)
    start = time.monotonic()
    assert _run(_args(fake_python, tmp_path, timeout=SHORT_TIMEOUT_S)) == 3
    assert time.monotonic() - start < SHORT_TIMEOUT_S + cv.STOP_GRACE_S
    err = capsys.readouterr().err
    assert f"TIMEOUT after {SHORT_TIMEOUT_S} s while waiting for vLLM" in err
    engine, child = (int(p) for p in pids.read_text().split())
    assert _wait_gone([engine, child]) == []
    _no_servers_left(started)


@pytest.mark.parametrize(
    "mode,expected",
    [("exit", "exited with code 1 before it was ready"), ("bfloat16", "expected float32")],
)
def test_engine_that_fails_or_runs_in_another_dtype_is_a_setup_error(
    mode: str,
    expected: str,
    fake_python: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.setenv("FAKE_VLLM_MODE", mode)
    started = _patch(monkeypatch, tmp_path, NOT_COMPARED)
    assert _run(_args(fake_python, tmp_path)) == 2
    err = capsys.readouterr().err
    assert expected in err
    if mode == "exit":
        assert "failing at start-up as asked" in err  # the engine's log tail is shown
    _no_servers_left(started)


def test_missing_vllm_environment_is_named(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    missing = tmp_path / "no-venv" / "bin" / "python"
    assert _run(["--vllm-python", str(missing), "--logs", str(tmp_path)]) == 2
    assert f"{missing} does not exist" in capsys.readouterr().err


def test_server_stop_reaches_the_whole_process_group(tmp_path: Path) -> None:
    pids = tmp_path / "pids"
    script = f"sleep 600 & echo $$ $! > {pids}; wait"
    server = cv.start_server(
        "shell", ["sh", "-c", script], dict(os.environ), tmp_path / "sh.log", "http://x"
    )
    deadline = time.monotonic() + GONE_TIMEOUT_S
    while not pids.exists() or len(pids.read_text().split()) < 2:
        assert time.monotonic() < deadline, "the shell did not start its child"
        time.sleep(0.05)
    leader, child = (int(p) for p in pids.read_text().split())
    server.stop()
    assert _wait_gone([leader, child]) == []
