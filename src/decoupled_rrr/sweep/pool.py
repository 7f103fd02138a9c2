"""The local process pool of a sweep (and of a robustness study), and how it stops at once.

Ctrl-C reaches the whole process group. A spawned worker that took it would die with a traceback,
possibly holding its task queue's lock, and the pool's exit handler would then wait forever for the
other workers (about 1 interrupt in 8). So the workers ignore SIGINT and only the driver handles it.
The driver blocks SIGINT while it spawns them (a blocked signal stays blocked across ``exec``, so
a worker holds an early Ctrl-C pending until its initializer ignores it), then unblocks it: a
Ctrl-C that came meanwhile is delivered then, not lost (ignoring it in the driver instead lost an
interrupt that came during the spawn, and the sweep ran on). On the interrupt
:func:`terminate_pool` kills the workers, waits for them a bounded time, cancels what is queued
and ends the pool's manager thread (even one waiting for the rest of a result
that a stopped worker left half-written), so that the process exits in a second or two. Chunk
parts already written stay, so a rerun resumes.

SIGTERM (``kill PID``, ``timeout``) ends a command as Ctrl-C does: the command line turns it into a
``KeyboardInterrupt`` in the driver (:mod:`decoupled_rrr.cli.guard`), which stops the pool as
above. It is held with SIGINT while the workers spawn (a worker being forked when it came would
otherwise be missed by :func:`terminate_pool` and outlive the driver); the workers keep SIGTERM's
default action, so that :func:`terminate_pool` (and a ``kill`` of the whole group) ends them.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import warnings

__all__ = ["spawn_pool", "terminate_pool"]


_CAN_BLOCK = hasattr(signal, "pthread_sigmask")
_HELD = (signal.SIGINT, signal.SIGTERM)
"""The signals that stop a command (Ctrl-C, ``kill``), held while the workers spawn."""


def _worker_init() -> None:
    """Runs in each worker: SIGINT is the driver's (see the module docstring), ignored here, and a
    Ctrl-C held pending since the spawn is dropped; SIGTERM keeps its default action (a SIGTERM held
    since the spawn ends the worker now); numpy's floating-point warnings are internal (the kernels
    mask what they compute)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if _CAN_BLOCK:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, set(_HELD))
    warnings.simplefilter("ignore", RuntimeWarning)


@contextlib.contextmanager
def _signals_held():
    """SIGINT and SIGTERM blocked in this thread meanwhile (processes spawned inherit the mask); one
    that arrives is delivered when the block ends. Where signals cannot be blocked, SIGINT is
    ignored instead."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    if _CAN_BLOCK:
        old = signal.pthread_sigmask(signal.SIG_BLOCK, set(_HELD))
        try:
            yield
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)
        return
    handler = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, handler)


def spawn_pool(workers: int | None):
    """A ``spawn`` :class:`~concurrent.futures.ProcessPoolExecutor` whose workers ignore SIGINT,
    started at once (not on the first task, which would spawn them with the driver's handler). A
    Ctrl-C (or, under the command line, a SIGTERM) during the spawn raises ``KeyboardInterrupt``
    here, with the workers already stopped."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    from multiprocessing import resource_tracker

    # the tracker first: starting it unblocks SIGINT and SIGTERM in the calling thread (CPython's
    # resource_tracker.ensure_running), which would let workers spawned after it take a Ctrl-C
    resource_tracker.ensure_running()
    pool = None
    try:
        with _signals_held():
            pool = ProcessPoolExecutor(
                workers or os.cpu_count(),
                mp_context=multiprocessing.get_context("spawn"),
                initializer=_worker_init,
            )
            launch = getattr(pool, "_launch_processes", None)  # CPython >= 3.9; else spawned on demand
            if launch is not None:
                launch()
        os.getpid()  # a call: the interrupt held meanwhile is raised here, inside the try
    except BaseException:
        if pool is not None:
            terminate_pool(pool)
        raise
    return pool


def terminate_pool(pool, timeout: float = 2.0) -> None:
    """Stop ``pool`` now: kill the workers (waiting at most ``timeout`` s for each), cancel queued
    tasks and wait at most ``timeout`` s for its manager thread."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    # taken before shutdown(), which drops the pool's references to them
    manager = getattr(pool, "_executor_manager_thread", None)
    writer = getattr(getattr(pool, "_result_queue", None), "_writer", None)
    # the workers first, and with SIGKILL: one still being spawned holds SIGTERM blocked (inherited
    # from the spawn, unblocked by its initializer) and, once the pool's shutdown has released the
    # queues' semaphores, dies unpickling them with a traceback on the shared stderr. A worker keeps
    # no state to save: SIGTERM's default action ends it as abruptly, and chunk parts are written
    # whole (renamed into place), so a rerun resumes.
    for p in processes:
        with contextlib.suppress(Exception):
            p.kill()
    for p in processes:
        with contextlib.suppress(Exception):
            p.join(timeout)
    pool.shutdown(wait=False, cancel_futures=True)
    # a worker stopped while it wrote a result leaves a partial message that the pool's manager
    # thread would wait for forever (and the interpreter's exit with it): with every worker gone,
    # closing the driver's own end of the result pipe gives the manager EOF, so it ends
    if writer is not None:
        with contextlib.suppress(Exception):
            writer.close()
    if manager is not None:
        manager.join(timeout)
