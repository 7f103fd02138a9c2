"""One ``decoupled-rrr reproduce`` run shared by ``test_report`` and ``test_browser``.

The run is the real command line, as a user types it (``.venv/bin/decoupled-rrr reproduce --output
DIR --quiet``), in a subprocess. It is made once per test process (cached here), so both test
modules read the same output through the fixture :func:`reproduced`, imported by both.
"""

from __future__ import annotations

import atexit
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

CLI = Path(sys.executable).with_name("decoupled-rrr")


@dataclass(frozen=True)
class Reproduced:
    output: Path
    returncode: int
    stdout: str
    stderr: str
    wall_seconds: float
    cpu_seconds: float


_CACHE: dict = {}


def command() -> list[str]:
    """The command line to run: the venv's console script, or the module as a fallback."""
    if CLI.exists():
        return [str(CLI)]
    return [sys.executable, "-m", "decoupled_rrr.cli"]


def shared_run() -> Reproduced:
    """Run ``reproduce --output <tmp>/out --quiet`` once and return what it did."""
    if "run" not in _CACHE:
        root = Path(tempfile.mkdtemp(prefix="reproduce-test-"))
        atexit.register(shutil.rmtree, root, ignore_errors=True)
        out = root / "out"
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        tic = time.perf_counter()
        proc = subprocess.run(
            command() + ["reproduce", "--output", str(out), "--quiet"],
            capture_output=True,
            text=True,
            timeout=600,
        )
        wall = time.perf_counter() - tic
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        _CACHE["run"] = Reproduced(out, proc.returncode, proc.stdout, proc.stderr, wall, cpu)
    return _CACHE["run"]


@pytest.fixture(scope="module")
def reproduced() -> Reproduced:
    """The shared run, asserted to have succeeded."""
    r = shared_run()
    assert r.returncode == 0, r.stderr
    return r
