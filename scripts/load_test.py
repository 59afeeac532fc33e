"""Load test of the room reasoner: N concurrent clients against a service on loopback for a
bounded time; prints latency percentiles, throughput, errors and the service's memory.

    .venv/bin/python scripts/load_test.py [--duration 30] [--clients 32] [--backend packaged]
    .venv/bin/python scripts/load_test.py --url http://127.0.0.1:8000 [--pid PID]

Without --url it starts `python -m room_reasoner serve` on a free loopback port with a small
LRU cache (--cache-size, default 256) so that the cache fills during the run, and stops it
afterwards. Each client loops until the deadline, sending POST /affinity with 4 frontiers:
a share (--hot-share) repeats bodies seen before (cache hits), the rest are new object sets
(forward passes). The run has three equal parts (a warm-up that fills the cache and the
allocator's pools, then two more); the service's resident memory (VmRSS) is read at the start
and after each part. Verdict (exit code 1 when it fails):
- every response is 200 or 429 (429 = queue full or per-client rate limit: overload);
- the last part grows the RSS by at most --max-growth-mib (the cache is full by then, so
  memory must stay flat: no growth beyond the cache bound).
"""

from __future__ import annotations

import argparse
import os
import random
import socket
import subprocess
import sys
import threading
import time
from collections import Counter
from pathlib import Path

import httpx
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
from request_mix import FRONTIERS, TARGETS, VOCAB
from request_mix import MAX_OBJECTS_PER_FRONTIER as MAX_OBJECTS

DEFAULT_DURATION_S = 30.0
DEFAULT_CLIENTS = 32
DEFAULT_HOT_SHARE = 0.5  # fraction of requests repeating an earlier body (cache hits)
DEFAULT_CACHE_SIZE = 256  # small, so the LRU cache is full after the warm-up
DEFAULT_MAX_GROWTH_MIB = 16.0  # allowed RSS growth over the last part (allocator noise)
READY_TIMEOUT_S = 300.0
REQUEST_TIMEOUT_S = 120.0
HOT_POOL = 64  # distinct bodies the hot share draws from


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def rss_mib(pid: int | None) -> float | None:
    """Resident memory of a process from /proc (Linux), MiB; None when unknown."""
    if pid is None:
        return None
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except OSError:
        return None
    return None


def random_body(rng: random.Random) -> dict:
    frontiers = [
        {"objects": rng.sample(VOCAB, rng.randint(1, MAX_OBJECTS))} for _ in range(FRONTIERS)
    ]
    return {"target": rng.choice(TARGETS), "frontiers": frontiers}


class Stats:
    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.latency_ok: list[float] = []
        self.codes: Counter[str] = Counter()

    def record(self, code: str, latency: float) -> None:
        with self.lock:
            self.codes[code] += 1
            if code == "200":
                self.latency_ok.append(latency)


def client_loop(url: str, key: str | None, seed: int, hot: float, until: float, st: Stats) -> None:
    rng = random.Random(seed)
    pool = [random_body(random.Random(k)) for k in range(HOT_POOL)]  # shared by all clients
    headers = {"X-API-Key": key} if key else {}
    with httpx.Client(base_url=url, timeout=REQUEST_TIMEOUT_S, headers=headers) as http:
        while time.monotonic() < until:
            body = rng.choice(pool) if rng.random() < hot else random_body(rng)
            start = time.perf_counter()
            try:
                code = str(http.post("/affinity", json=body).status_code)
            except httpx.HTTPError as exc:
                code = type(exc).__name__
            st.record(code, time.perf_counter() - start)
            if code == "429":
                time.sleep(0.05)  # a polite client backs off a little


def run_phase(url: str, key: str | None, clients: int, hot: float, seconds: float, seed: int):
    st = Stats()
    until = time.monotonic() + seconds
    threads = [
        threading.Thread(target=client_loop, args=(url, key, seed + i, hot, until, st))
        for i in range(clients)
    ]
    start = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return st, time.perf_counter() - start


def start_service(args: argparse.Namespace, log_path: Path) -> tuple[subprocess.Popen, str]:
    port = free_port()
    env = dict(os.environ, HRO_CACHE_SIZE=str(args.cache_size))
    cmd = [sys.executable, "-m", "room_reasoner", "serve", "--host", "127.0.0.1"]
    cmd += ["--port", str(port), "--backend", args.backend, "--log-level", "warning"]
    if args.rate_limit is not None:
        cmd += ["--rate-limit", str(args.rate_limit)]
    log = log_path.open("wb")
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env)
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + READY_TIMEOUT_S
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise SystemExit(f"the service exited ({proc.returncode}); see {log_path}")
        try:
            if httpx.get(f"{url}/readyz", timeout=2).status_code == 200:
                return proc, url
        except httpx.HTTPError:
            pass
        time.sleep(0.5)
    proc.kill()
    raise SystemExit(f"the service was not ready in {READY_TIMEOUT_S:.0f} s; see {log_path}")


def report(name: str, st: Stats, wall: float) -> None:
    total = sum(st.codes.values())
    lat = np.asarray(st.latency_ok) * 1000
    pct = np.percentile(lat, [50, 95, 99]) if lat.size else [float("nan")] * 3
    print(
        f"{name}: {total} requests in {wall:.1f} s = {total / wall:.1f} req/s "
        f"({lat.size / wall:.1f} ok/s); latency of 200s p50 {pct[0]:.0f} ms, "
        f"p95 {pct[1]:.0f} ms, p99 {pct[2]:.0f} ms; responses {dict(st.codes)}"
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--url", help="a running service (default: start one here)")
    ap.add_argument("--pid", type=int, help="with --url: the service's pid, for its memory")
    ap.add_argument("--api-key", default=os.environ.get("HRO_API_KEY"))
    ap.add_argument("--duration", type=float, default=DEFAULT_DURATION_S)
    ap.add_argument("--clients", type=int, default=DEFAULT_CLIENTS)
    ap.add_argument("--hot-share", type=float, default=DEFAULT_HOT_SHARE)
    ap.add_argument("--backend", default="packaged")
    ap.add_argument("--cache-size", type=int, default=DEFAULT_CACHE_SIZE)
    ap.add_argument("--rate-limit", type=float, help="service --rate-limit (default: its own)")
    ap.add_argument("--max-growth-mib", type=float, default=DEFAULT_MAX_GROWTH_MIB)
    ap.add_argument("--log", type=Path, default=Path("runs/load_test_service.log"))
    args = ap.parse_args()
    if args.duration <= 0 or args.clients < 1 or not 0 <= args.hot_share <= 1:
        ap.error("--duration > 0, --clients >= 1 and --hot-share in [0, 1]")
    proc = None
    if args.url:
        url, pid = args.url.rstrip("/"), args.pid
    else:
        args.log.parent.mkdir(parents=True, exist_ok=True)
        proc, url = start_service(args, args.log)
        pid = proc.pid
    try:
        third = args.duration / 3
        print(
            f"{args.clients} clients for {args.duration:.0f} s against {url} "
            f"(hot share {args.hot_share:.0%}, service cache {args.cache_size} entries)"
        )
        rss0 = rss_mib(pid)
        phases: list[tuple[str, Stats, float, float | None]] = []
        for k, name in enumerate(("warm-up", "second third", "last third")):
            st, wall = run_phase(url, args.api_key, args.clients, args.hot_share, third, 10_000 * k)
            phases.append((name, st, wall, rss_mib(pid)))
    finally:
        if proc is not None:
            proc.terminate()
            proc.wait(timeout=30)
    codes: Counter[str] = Counter()
    for name, st, wall, _ in phases:
        report(f"{name:>12}", st, wall)
        codes += st.codes
    bad = {c: n for c, n in codes.items() if c not in ("200", "429")}
    ok = not bad
    rss = [rss0, *(r for *_, r in phases)]
    if all(r is not None for r in rss):
        growth = rss[3] - rss[2]
        print(
            "service RSS: start {:.0f} MiB, after warm-up {:.0f}, after 2/3 {:.0f}, end {:.0f} MiB"
            " (last third {:+.1f} MiB, allowed {:.0f})".format(*rss, growth, args.max_growth_mib)
        )
        ok = ok and growth <= args.max_growth_mib
    else:
        print("service RSS: unknown (give --pid with --url)")
    print(f"errors other than 429: {bad or 'none'}")
    print("PASS" if ok else "FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
