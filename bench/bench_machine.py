"""The machine a benchmark ran on: its fp32 matrix-multiply rate (the arithmetic bound of the
LM rows of `make bench`) and the one-line description printed above the table."""

from __future__ import annotations

from pathlib import Path

import bench_reasoner
import torch

# Square matmul used to measure the machine's fp32 rate (n x n @ n x n), best of MATMUL_REPS.
MATMUL_N = 1024
MATMUL_REPS = 10


def matmul_gflops(n: int = MATMUL_N, reps: int = MATMUL_REPS, threads: int = 1) -> float:
    """Best fp32 n x n matmul rate (GFLOP/s) on `threads` torch threads."""
    before = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        a = torch.randn(n, n)
        b = torch.randn(n, n)
        torch.matmul(a, b)  # warm-up
        best = min(bench_reasoner.timed(lambda: torch.matmul(a, b)) for _ in range(reps))
    finally:
        torch.set_num_threads(before)
    return 2 * n**3 / best / 1e9


def machine_line() -> str:
    """CPU model, torch threads, CPUs and the load average now."""
    return (
        f"machine: {_cpu_model()}, {torch.get_num_threads()} torch threads of {_cpus()} CPUs, "
        f"load average {_load()} at the end, no GPU\n"
    )


def _cpus() -> int:
    import os

    return os.cpu_count() or 1


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    import platform

    return platform.processor() or "unknown CPU"


def _load() -> str:
    import os

    try:
        return " / ".join(f"{x:.1f}" for x in os.getloadavg())
    except OSError:
        return "unknown"
