"""Load test of the room reasoner: N concurrent clients against a service on loopback for a
bounded time; prints latency percentiles, throughput, errors and the service's memory.

    .venv/bin/python scripts/load_test.py [--duration 30] [--clients 32] [--backend packaged]
    .venv/bin/python scripts/load_test.py --url http://127.0.0.1:8000 [--pid PID]

Without --url it starts `python -m room_reasoner serve` on a free loopback port with a small
LRU cache (--cache-size, default 256) so that the cache fills during the run, and stops it
afterwards. Each client loops until the deadline, sending POST /affinity with 4 frontiers:
a share (--hot-share) repeats bodies seen before (cache hits), the rest are new object sets
(forward passes). A client told 429 or 503 waits the response's Retry-After (at most
--retry-after-cap s, as the agent's client does) before its next request. The run has three
equal parts (a warm-up that fills the cache and the allocator's pools, then two more); the
service's resident memory (VmRSS) is read at the start and after each part.

Reported per part and in total: latency of the admitted requests (200s: p50/p95/p99), the
shed share by status and error code (429 overloaded / queue_full / rate_limited, 503
deadline_exceeded), the count of any other response, the service's RSS at start and end, and
from its /metrics the service-rate estimate, the sheds by reason and the mean forward pass.
Verdict (exit code 1 when it fails):
- every response is 200, 429 or 503 deadline_exceeded (overload answers); anything else
  (another 503, 5xx, 4xx, a transport error) fails;
- the last part grows the RSS by at most --max-growth-mib (the cache is full by then, so
  memory must stay flat: no growth beyond the cache bound).
"""

from __future__ import annotations

import argparse
import json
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
DEFAULT_RETRY_AFTER_CAP_S = 10.0  # longest Retry-After a client honours (the agent's cap)
# Responses that are overload answers, not failures: "<status> <error code>".
SHED_KINDS = ("429 overloaded", "429 queue_full", "429 rate_limited", "503 deadline_exceeded")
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
        self.codes: Counter[str] = Counter()  # "200", "429 overloaded", "ConnectError", ...

    def record(self, code: str, latency: float) -> None:
        with self.lock:
            self.codes[code] += 1
            if code == "200":
                self.latency_ok.append(latency)


def response_kind(resp: httpx.Response) -> str:
    """ "200", or "<status> <error code>" from the error envelope."""
    if resp.status_code == 200:
        return "200"
    try:
        code = resp.json()["error"]["code"]
    except (ValueError, KeyError, TypeError):
        code = "?"
    return f"{resp.status_code} {code}"


def backoff_s(resp: httpx.Response | None, cap: float) -> float:
    """How long a client waits after an overload answer: its Retry-After, capped."""
    if resp is None or resp.status_code not in (429, 503):
        return 0.0
    try:
        return min(cap, max(0.0, float(resp.headers.get("Retry-After", "0"))))
    except ValueError:
        return 0.0


def client_loop(
    url: str, key: str | None, seed: int, hot: float, until: float, st: Stats, cap: float
) -> None:
    rng = random.Random(seed)
    pool = [random_body(random.Random(k)) for k in range(HOT_POOL)]  # shared by all clients
    headers = {"X-API-Key": key} if key else {}
    with httpx.Client(base_url=url, timeout=REQUEST_TIMEOUT_S, headers=headers) as http:
        while time.monotonic() < until:
            body = rng.choice(pool) if rng.random() < hot else random_body(rng)
            start = time.perf_counter()
            resp = None
            try:
                resp = http.post("/affinity", json=body)
                code = response_kind(resp)
            except httpx.HTTPError as exc:
                code = type(exc).__name__
            st.record(code, time.perf_counter() - start)
            wait = backoff_s(resp, cap)
            if wait > 0:
                time.sleep(min(wait, max(0.0, until - time.monotonic())))


def run_phase(args: argparse.Namespace, url: str, seconds: float, seed: int):
    st = Stats()
    until = time.monotonic() + seconds
    threads = [
        threading.Thread(
            target=client_loop,
            args=(url, args.api_key, seed + i, args.hot_share, until, st, args.retry_after_cap),
        )
        for i in range(args.clients)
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
    if args.max_queue_wait_ms is not None:
        env["HRO_MAX_QUEUE_WAIT_MS"] = str(args.max_queue_wait_ms)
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


def report(name: str, codes: Counter[str], latency_ok: list[float], wall: float) -> None:
    total = sum(codes.values())
    lat = np.asarray(latency_ok) * 1000
    pct = np.percentile(lat, [50, 95, 99]) if lat.size else [float("nan")] * 3
    by_status: Counter[str] = Counter()
    for kind, n in codes.items():
        by_status[kind.split()[0]] += n
    shed = ", ".join(
        f"{s} {by_status[s] / total:.1%}" for s in ("429", "503") if total and by_status[s]
    )
    print(
        f"{name}: {total} requests in {wall:.1f} s = {total / wall:.1f} req/s "
        f"({lat.size / wall:.1f} ok/s); admitted (200) p50 {pct[0]:.0f} ms, "
        f"p95 {pct[1]:.0f} ms, p99 {pct[2]:.0f} ms; shed {shed or 'none'}; "
        f"responses {dict(sorted(codes.items()))}"
    )


# Lines of the service's /metrics reported at the end.
REPORTED_METRICS = (
    "hro_service_rate_sentences_per_second",
    "hro_shed_total",
    "hro_queue_wait_seconds_count",
    "hro_queue_wait_seconds_sum",
    "hro_forward_latency_seconds_count",
    "hro_forward_latency_seconds_sum",
    "hro_batch_sentences_sum",
)


def service_metrics(url: str, key: str | None) -> dict[str, float]:
    """The REPORTED_METRICS samples of the service's /metrics ({} when unreadable)."""
    headers = {"X-API-Key": key} if key else {}
    try:
        text = httpx.get(f"{url}/metrics", headers=headers, timeout=10).text
    except httpx.HTTPError:
        return {}
    out: dict[str, float] = {}
    for line in text.splitlines():
        name = line.split("{")[0].split(" ")[0]
        if name in REPORTED_METRICS:
            key_, _, value = line.rpartition(" ")
            out[key_] = float(value)
    return out


def report_metrics(m: dict[str, float]) -> None:
    if not m:
        print("service metrics: unreadable")
        return
    shed = {k.split('"')[1]: int(v) for k, v in m.items() if k.startswith("hro_shed_total")}
    fwd_n = m.get("hro_forward_latency_seconds_count", 0.0)
    wait_n = m.get("hro_queue_wait_seconds_count", 0.0)
    print(
        "service: rate estimate {:.1f} sentences/s; forward passes {:.0f}, mean {:.0f} ms, "
        "mean {:.1f} sentences; queue wait of started jobs mean {:.0f} ms; sheds {}".format(
            m.get("hro_service_rate_sentences_per_second", float("nan")),
            fwd_n,
            1000 * m.get("hro_forward_latency_seconds_sum", 0.0) / max(fwd_n, 1),
            m.get("hro_batch_sentences_sum", 0.0) / max(fwd_n, 1),
            1000 * m.get("hro_queue_wait_seconds_sum", 0.0) / max(wait_n, 1),
            json.dumps(shed),
        )
    )


def report_rss(rss: list[float | None], max_growth_mib: float) -> bool:
    """Prints the service's RSS at the start and after each third; False when it grew by more
    than `max_growth_mib` over the last third (True when unknown: no pid)."""
    if all(r is not None for r in rss):
        growth = rss[3] - rss[2]
        print(
            "service RSS: start {:.0f} MiB, after warm-up {:.0f}, after 2/3 {:.0f}, end {:.0f} MiB"
            " (last third {:+.1f} MiB, allowed {:.0f})".format(*rss, growth, max_growth_mib)
        )
        return growth <= max_growth_mib
    print("service RSS: unknown (give --pid with --url)")
    return True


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
    ap.add_argument("--max-queue-wait-ms", type=float, help="service HRO_MAX_QUEUE_WAIT_MS")
    ap.add_argument("--retry-after-cap", type=float, default=DEFAULT_RETRY_AFTER_CAP_S)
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
            st, wall = run_phase(args, url, third, 10_000 * k)
            phases.append((name, st, wall, rss_mib(pid)))
        metrics = service_metrics(url, args.api_key)
    finally:
        if proc is not None:
            proc.terminate()
            proc.wait(timeout=30)
    codes: Counter[str] = Counter()
    latency: list[float] = []
    for name, st, wall, _ in phases:
        report(f"{name:>12}", st.codes, st.latency_ok, wall)
        codes += st.codes
        latency += st.latency_ok
    report(f"{'all':>12}", codes, latency, sum(wall for _, _, wall, _ in phases))
    report_metrics(metrics)
    bad = {c: n for c, n in codes.items() if c != "200" and c not in SHED_KINDS}
    ok = not bad
    rss_ok = report_rss([rss0, *(r for *_, r in phases)], args.max_growth_mib)
    ok = ok and rss_ok
    print(f"responses other than 200/429/503 deadline_exceeded: {sum(bad.values())} {bad or ''}")
    print("PASS" if ok else "FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
