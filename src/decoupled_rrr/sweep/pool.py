"""The local process pool of a sweep (and of a robustness study), and how it stops at once.

Ctrl-C reaches the whole process group. A spawned worker that took it would die with a traceback,
possibly holding its task queue's lock, and the pool's exit handler would then wait forever for the
other workers (about 1 interrupt in 8). So the workers ignore SIGINT (from the moment they are
spawned: an ignored signal stays ignored across ``exec``) and only the driver handles it:
:func:`terminate_pool` cancels what is queued, terminates the workers, waits for them a bounded
time (then kills them) and lets the pool's manager thread finish, so that the process exits in a
second or two. Chunk parts already written stay, so a rerun resumes.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import warnings

__all__ = ["spawn_pool", "terminate_pool"]


def _worker_init() -> None:
    """Runs in each worker: SIGINT is the driver's (see the module docstring); numpy's
    floating-point warnings are internal (the kernels mask what they compute)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    warnings.simplefilter("ignore", RuntimeWarning)


@contextlib.contextmanager
def _sigint_ignored():
    """SIGINT ignored in this process meanwhile, so that processes spawned inherit SIG_IGN."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def spawn_pool(workers: int | None):
    """A ``spawn`` :class:`~concurrent.futures.ProcessPoolExecutor` whose workers ignore SIGINT,
    started at once (not on the first task, which would spawn them with the driver's handler)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    with _sigint_ignored():
        pool = ProcessPoolExecutor(workers or os.cpu_count(), mp_context=multiprocessing.get_context("spawn"),
                                   initializer=_worker_init)
        launch = getattr(pool, "_launch_processes", None)  # CPython >= 3.9; else spawned on demand
        if launch is not None:
            launch()
    return pool


def terminate_pool(pool, timeout: float = 2.0) -> None:
    """Stop ``pool`` now: cancel queued tasks, terminate the workers (kill those still alive after
    ``timeout`` s) and wait at most ``timeout`` s for its manager thread."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        with contextlib.suppress(Exception):
            p.terminate()
    for p in processes:
        with contextlib.suppress(Exception):
            p.join(timeout)
            if p.is_alive():
                p.kill()
                p.join(1.0)
    manager = getattr(pool, "_executor_manager_thread", None)
    if manager is not None:
        manager.join(timeout)
