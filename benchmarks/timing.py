"""The one timer of the benchmarks: the best wall time of repeated calls."""

from __future__ import annotations

import time


def best_of(fn, repeat: int = 3):
    """``(seconds, result)``: the smallest wall time (s) of ``repeat`` calls of ``fn()``, and the last
    result."""
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def best_wall_and_cpu(fn, repeat: int = 3):
    """``(wall, cpu, result)``: the smallest wall time (s) and the smallest CPU time of this process
    (s, every thread's: ``time.process_time``) over ``repeat`` calls of ``fn()``, and the last result.
    CPU above wall means the call ran on several cores; wall far above CPU, that other processes
    had the cores (the machine's load)."""
    wall, cpu, out = float("inf"), float("inf"), None
    for _ in range(repeat):
        c0, t0 = time.process_time(), time.perf_counter()
        out = fn()
        wall = min(wall, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    return wall, cpu, out
