"""Atomic file output: write to a temporary file beside the target, then rename it into place.

A run that fails or is interrupted leaves either the old file or none, never a half-written one.
The temporary files and folders are hidden, ``.NAME.xxxxxxxx.part`` (``xxxxxxxx`` the 8 random
characters of :func:`tempfile.mkstemp`). A run killed outright (SIGKILL, power loss) cannot remove
its own; the next writer in the same folder does (:func:`clean_stale_parts`): it removes the
entries that match that pattern exactly and were last modified before the current process
started, once per folder and process, and never anything else.

Ctrl-C and SIGTERM wait for the steps that must not be cut (:func:`interrupts_deferred`): creating
the temporary file, the rename into place and the removal of the temporary file. An interrupt that
comes meanwhile is raised as soon as the step is done, so a write that is interrupted leaves
nothing, or the whole new file, and never a temporary file behind it (one in about 75 interrupts of
a Parquet write did, when the interrupt came between :func:`tempfile.mkstemp` and the ``try``).
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import signal
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from ..errors import InputError

__all__ = [
    "atomic_path",
    "atomic_write_text",
    "atomic_dir",
    "clean_stale_parts",
    "interrupts_deferred",
    "PART_PATTERN",
]

PART_PATTERN = re.compile(r"\.(?P<name>.+)\.[a-z0-9_]{8}\.part")
"""A temporary file or folder of this module: ``.NAME.`` + mkstemp's 8 random characters + ``.part``."""

_IMPORTED = time.time()
_cleaned: set[str] = set()


def _process_start() -> float:
    """When this process started (s since the epoch), never later than the truth.

    Linux: boot time (whole seconds, rounded down) + the process's start in clock ticks; elsewhere
    the import of this module (which comes after the start).
    """
    try:
        with open("/proc/self/stat", "rb") as f:
            ticks = int(f.read().rsplit(b")", 1)[1].split()[19])
        with open("/proc/stat", "rb") as f:
            btime = next(int(line.split()[1]) for line in f if line.startswith(b"btime "))
        return min(btime + ticks / os.sysconf("SC_CLK_TCK"), _IMPORTED)
    except (OSError, ValueError, IndexError, StopIteration):
        return _IMPORTED


def _newest_mtime(entry: os.DirEntry) -> float:
    m = entry.stat(follow_symlinks=False).st_mtime
    if entry.is_dir(follow_symlinks=False):
        for root, dirs, files in os.walk(entry.path):
            for name in dirs + files:
                with contextlib.suppress(OSError):
                    m = max(m, os.lstat(os.path.join(root, name)).st_mtime)
    return m


def clean_stale_parts(folder: str | os.PathLike[str]) -> list[str]:
    """Remove the temporary files and folders (``.NAME.xxxxxxxx.part``) that an interrupted writer
    left in ``folder``: only those whose newest modification predates this process. Runs once per
    folder and process; returns the names removed.
    """
    key = os.path.realpath(folder)
    if key in _cleaned:
        return []
    _cleaned.add(key)
    start = _process_start()
    removed: list[str] = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for e in entries:
        if not PART_PATTERN.fullmatch(e.name):
            continue
        try:
            if _newest_mtime(e) >= start:
                continue  # a writer of this process, or of one started after it, may still be at work
            if e.is_dir(follow_symlinks=False):
                shutil.rmtree(e.path)
            else:
                os.unlink(e.path)
            removed.append(e.name)
        except OSError:
            continue
    return removed


def _place(path) -> Path:
    """``path`` with its folder created (if missing) and resolved, so that a ``..`` or a symlink in
    the folder's part cannot point elsewhere once the old target is moved away."""
    path = Path(path)
    if path.name in ("", ".", ".."):  # resolving it could name a folder far from the one meant
        raise InputError(
            f"{os.fspath(path)!r} does not end in a name of its own: name the file or folder itself"
        )
    path.parent.mkdir(parents=True, exist_ok=True)
    return path.parent.resolve() / path.name


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def _as_target(path: Path):
    """An ``OSError`` raised on a temporary file or folder of ``path`` re-raised naming ``path``: the
    user gave that name, not ``.NAME.xxxxxxxx.part``."""
    try:
        yield
    except OSError as exc:
        if exc.filename is None or not PART_PATTERN.fullmatch(Path(os.fsdecode(exc.filename)).name):
            raise
        raise type(exc)(exc.errno, exc.strerror, str(path)) from None


_DEFERRED = (signal.SIGINT, signal.SIGTERM)
"""The signals that stop a command: Ctrl-C, and SIGTERM while a command runs
(:mod:`decoupled_rrr.cli.guard`)."""


@contextlib.contextmanager
def interrupts_deferred():
    """Hold Ctrl-C and SIGTERM while the block runs, then act on the first that came.

    Only a signal whose handler is a Python function (Python's ``KeyboardInterrupt`` handler, the
    command line's SIGTERM handler) is held, and only in the main thread (the only one where Python
    runs handlers). When the block ends, the handlers are put back and the first held signal's
    handler is called: it raises there, after the block, as it would have raised in the block.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    held: list[int] = []
    saved: dict[int, Any] = {}
    for s in _DEFERRED:
        handler = signal.getsignal(s)
        if callable(handler):
            saved[s] = handler
            signal.signal(s, lambda signum, frame: held.append(signum))
    try:
        yield
    finally:
        for signum, handler in saved.items():
            signal.signal(signum, handler)
        if held:
            saved[held[0]](held[0], None)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike):
    """Yield a temporary path in the target's folder; rename it to ``path`` on success. An
    ``OSError`` on the temporary file names ``path``. An interrupt leaves no temporary file (see the
    module docstring)."""
    path = _place(path)
    clean_stale_parts(path.parent)
    with _as_target(path):
        tmp = None
        try:
            with interrupts_deferred():
                fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
                os.close(fd)
            yield Path(tmp)
            with interrupts_deferred():
                os.chmod(tmp, 0o666 & ~_umask())  # mkstemp's file is private; give it ordinary modes
                os.replace(tmp, path)
        finally:
            with interrupts_deferred():
                if tmp is not None and os.path.exists(tmp):
                    os.unlink(tmp)


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` to ``path`` atomically (UTF-8)."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


@contextlib.contextmanager
def atomic_dir(path: str | os.PathLike):
    """Yield a temporary folder beside ``path``; on success it replaces ``path`` as a whole.

    ``path`` must be a folder or absent: nothing of an old folder survives (stale files included),
    and a failure leaves the old folder as it was. An ``OSError`` on creating the temporary folder
    names ``path``.
    """
    path = _place(path)
    if path.exists() and not path.is_dir():
        raise NotADirectoryError(20, "exists and is not a folder", str(path))
    clean_stale_parts(path.parent)
    tmp = None
    try:
        with _as_target(path), interrupts_deferred():
            tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent))
        yield tmp
        with interrupts_deferred():  # the old folder, the new one, never neither nor a stray .old
            tmp.chmod(0o777 & ~_umask())  # mkdtemp's folder is private; give it ordinary modes
            if path.exists():
                old = path.with_name(f".{path.name}.old")
                if old.exists():
                    shutil.rmtree(old)
                os.replace(path, old)
                try:
                    os.replace(tmp, path)
                except BaseException:
                    os.replace(old, path)  # the old folder back in place
                    raise
                shutil.rmtree(old)
            else:
                os.replace(tmp, path)
    finally:
        with interrupts_deferred():
            if tmp is not None and tmp.exists():
                shutil.rmtree(tmp)
