"""Faults around an evaluation: the reasoner killed and restarted mid-run, the evaluation
itself SIGKILLed and resumed, and broken house files (corrupt, truncated, missing assets, no
navigable cell) next to good ones. hro-eval and the reasoner run as real subprocesses."""

from __future__ import annotations

import copy
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import httpx
import pytest
from reliability_support import SCRIPTS

from nav_agent.eval.cli import eval_main
from nav_agent.eval.local_service import free_port
from nav_agent.sim.procthor import example_houses_path

HOUSES = example_houses_path()
GOOD = ["house_100.json", "procthor_klbr_house_8.json"]
# Waits of the subprocess tests (seconds): generous, the CI machine is shared.
START_TIMEOUT_S = 60.0
RUN_TIMEOUT_S = 150.0
POLL_S = 0.05


def hro_eval_cmd(out: Path, *args: str) -> list[str]:
    return [sys.executable, "-m", "nav_agent.eval.cli", "--out", str(out), "--quiet", *args]


def wait_for(cond: Callable[[], bool], timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return
        time.sleep(POLL_S)
    raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}")


def lines_of(path: Path) -> list[str]:
    return path.read_text().splitlines() if path.exists() else []


def records_of(path: Path) -> list[dict]:
    return [json.loads(line) for line in lines_of(path)]  # every line must be valid JSON


SLOW_FAKE_MAX_WAIT_MS = 60_000  # admission deadline of the fake service: above any delay_s


class FakeReasoner:
    """tests/reliability/scripts/fake_reasoner.py as a subprocess on a fixed port."""

    def __init__(self, port: int, log: Path, delay_s: float = 0.0) -> None:
        self.port, self.log, self.delay_s = port, log, delay_s
        self.proc: subprocess.Popen | None = None

    def start(self) -> FakeReasoner:
        with self.log.open("ab") as fh:
            self.proc = subprocess.Popen(
                [
                    sys.executable,
                    str(SCRIPTS / "fake_reasoner.py"),
                    str(self.port),
                    f"--delay-s={self.delay_s}",
                ],
                stdout=fh,
                stderr=subprocess.STDOUT,
                # A slow fake's forward passes (delay_s) would make admission control shed its
                # requests (expected wait above the 2 s default deadline: 429 overloaded)
                # before the client's read timeout; these tests are about the client's side.
                env={**os.environ, "HRO_MAX_QUEUE_WAIT_MS": str(SLOW_FAKE_MAX_WAIT_MS)},
            )
        wait_for(self._ready, START_TIMEOUT_S, "the fake reasoner")
        return self

    def _ready(self) -> bool:
        assert self.proc is not None and self.proc.poll() is None, self.log.read_text()
        try:
            return httpx.get(f"{self.url}/readyz", timeout=1.0).status_code == 200
        except httpx.HTTPError:
            return False

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def requests(self, path: str = "/v1/affinity") -> int:
        return sum(line.endswith(f" {path}") for line in lines_of(self.log))

    def kill(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
            self.proc.wait(timeout=10)


@pytest.mark.slow  # runs whole episodes
def test_reasoner_killed_mid_evaluation_then_back(tmp_path: Path) -> None:
    """The agent goes on degraded while the service is gone, uses it again once it is back,
    and every episode is in episodes.jsonl."""
    port = free_port()
    first = FakeReasoner(port, tmp_path / "first.log").start()
    second = FakeReasoner(port, tmp_path / "second.log")
    out = tmp_path / "run"
    cmd = hro_eval_cmd(
        out,
        *("--houses", str(HOUSES), "--policy", "hro", "--reasoner-url", first.url),
        # harder episodes (start >= 5 m from the goal) so the agent consults the reasoner
        *("--episodes-per-house", "3", "--max-steps", "150", "--min-geodesic", "5"),
    )
    run = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        wait_for(lambda: first.requests() >= 1, RUN_TIMEOUT_S, "a first /v1/affinity request")
        first.kill()
        # The client's retries (about 0.75 s) plus part of its 5 s cooldown pass degraded.
        time.sleep(3.0)
        assert run.poll() is None, "the evaluation ended before the reasoner came back"
        second.start()
        output, _ = run.communicate(timeout=RUN_TIMEOUT_S)
    finally:
        run.kill()
        first.kill()
        second.kill()
    assert run.returncode == 0, output
    records = records_of(out / "episodes.jsonl")
    spec = json.loads((out / "episodes_spec.json").read_text())
    planned = spec["episodes"] if isinstance(spec, dict) else spec
    assert len(records) == len(planned) == len({(r["scene"], r["episode_id"]) for r in records})
    degraded = [i for i, r in enumerate(records) if r["degraded"]]
    assert degraded, "no episode ran degraded while the reasoner was down"
    assert second.requests() >= 1, "the agent never used the restarted reasoner"
    later = records[degraded[0] + 1 :]
    assert any(not r["degraded"] and r["reasoner_calls"] > 0 for r in later), records


@pytest.mark.slow  # runs whole episodes
def test_sigkilled_evaluation_keeps_valid_lines_and_resumes(tmp_path: Path) -> None:
    out = tmp_path / "run"
    cmd = hro_eval_cmd(
        out,
        *("--houses", str(HOUSES), "--policy", "nearest"),
        *("--episodes-per-house", "2", "--max-steps", "60"),
    )
    results = out / "episodes.jsonl"
    run = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        wait_for(lambda: len(lines_of(results)) >= 2, RUN_TIMEOUT_S, "two finished episodes")
        run.send_signal(signal.SIGKILL)
        run.wait(timeout=10)
    finally:
        run.kill()
    before = records_of(results)  # every line written before the kill is a whole record
    planned = json.loads((out / "episodes_spec.json").read_text())
    planned = planned["episodes"] if isinstance(planned, dict) else planned
    assert 2 <= len(before) < len(planned)
    with results.open("ab") as fh:  # what a kill during a write could leave: a torn line
        fh.write(b'{"scene": "house_1')
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=RUN_TIMEOUT_S)
    assert done.returncode == 0, done.stdout + done.stderr
    after = records_of(results)
    keys = [(r["scene"], r["episode_id"]) for r in after]
    assert len(after) == len(planned) == len(set(keys))
    assert after[: len(before)] == before  # finished episodes were kept, not re-run
    summary = json.loads((out / "summary.json").read_text())
    assert summary["episodes"] == len(planned) and summary["complete"] is True


def _house(name: str) -> dict:
    return json.loads((HOUSES / name).read_text())


def _no_navigable_cell(house: dict) -> dict:
    """Rooms whose floors are 1 cm slivers: nothing the agent's body fits on."""
    out = copy.deepcopy(house)
    for room in out["rooms"]:
        x, z = room["floorPolygon"][0]["x"], room["floorPolygon"][0]["z"]
        room["floorPolygon"] = [
            {"x": x, "y": 0, "z": z},
            {"x": x + 0.01, "y": 0, "z": z},
            {"x": x, "y": 0, "z": z + 0.01},
        ]
    for key in ("walls", "doors", "windows", "objects"):
        out[key] = []
    return out


def _missing_assets(house: dict) -> dict:
    out = copy.deepcopy(house)
    for obj in out["objects"]:
        obj["assetId"] = "No_Such_Asset_42"
        obj.pop("objectType", None)
        obj.pop("children", None)
    return out


def _walls_off_the_floor(house: dict) -> dict:
    out = _no_navigable_cell(house)
    out["walls"] = _house(GOOD[0])["walls"]  # walls far outside the sliver floors
    return out


@pytest.mark.slow  # runs whole episodes
def test_broken_house_files_are_reported_and_the_others_run(tmp_path: Path, capsys) -> None:
    houses = tmp_path / "houses"
    houses.mkdir()
    for name in GOOD:
        (houses / name).write_text((HOUSES / name).read_text())
    text = (HOUSES / GOOD[1]).read_text()
    (houses / "truncated.json").write_text(text[: len(text) // 3])
    (houses / "corrupt.json").write_bytes(b"\x00\xff not json at all")
    (houses / "no_navigable.json").write_text(json.dumps(_no_navigable_cell(_house(GOOD[0]))))
    (houses / "missing_assets.json").write_text(json.dumps(_missing_assets(_house(GOOD[0]))))
    (houses / "walls_off.json").write_text(json.dumps(_walls_off_the_floor(_house(GOOD[0]))))
    out = tmp_path / "run"
    argv = ["--houses", str(houses), "--policy", "nearest", "--out", str(out), "--quiet"]
    code = eval_main([*argv, "--episodes-per-house", "1", "--max-steps", "20"])
    assert code == 0
    records = records_of(out / "episodes.jsonl")
    assert sorted({r["scene"] for r in records}) == sorted(Path(n).stem for n in GOOD)
    problems = json.loads((out / "summary.json").read_text())["skipped_episodes"]
    expected = {
        "truncated.json": "truncated",
        "corrupt.json": "corrupt",
        "no_navigable.json": "no navigable cell",
        "missing_assets.json": "unknown assets",
        "walls_off.json": "cannot build its geometry",
    }
    for file, problem in expected.items():
        assert any(file in p and problem in p for p in problems), (file, problems)


def test_only_broken_houses_is_a_clear_error(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text('{"rooms": [')
    code = eval_main(["--houses", str(bad), "--policy", "nearest", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and str(bad) in err and "not valid JSON" in err
    assert "Traceback" not in err


def test_slow_reasoner_times_out_and_the_episode_goes_on(tmp_path: Path) -> None:
    """A reasoner slower than the client's read timeout: the call fails within the client's
    bounded timeouts (the agent then goes on degraded) instead of hanging; a client with a
    longer timeout gets the answer."""
    from nav_agent.config import ReasonerClientConfig
    from nav_agent.reasoner_client import HTTPReasonerClient, ReasonerUnavailable

    slow = FakeReasoner(free_port(), tmp_path / "slow.log", delay_s=2.0).start()
    try:
        cfg = ReasonerClientConfig(
            base_url=slow.url, read_timeout_s=0.3, max_attempts=2, backoff_initial_s=0.05
        )
        client = HTTPReasonerClient(cfg)
        start = time.monotonic()
        # objects the service has not cached (its warm-up scored ["bed"])
        with pytest.raises(ReasonerUnavailable, match="ReadTimeout"):
            client.affinity({"target": "bed", "frontiers": [{"objects": ["sofa", "lamp"]}]})
        assert time.monotonic() - start < 2.0
        patient = HTTPReasonerClient(ReasonerClientConfig(base_url=slow.url, read_timeout_s=10))
        body = {"target": "bed", "frontiers": [{"objects": ["desk", "lamp"]}]}
        assert patient.affinity(body)["affinities"]
    finally:
        slow.kill()
