"""Interrupts that cut nothing: the atomic writers' critical steps hold Ctrl-C and SIGTERM until they
are done (:func:`decoupled_rrr.io.atomic.interrupts_deferred`), and an interrupted program ends at
once when its cleanup is done, without the interpreter's finalization
(:func:`decoupled_rrr.cli.exit_at_once`).

The CI run of stop 28 failed on ``test_sweep_exits_promptly_on_sigint_every_time_and_resumes``: the
sweep printed its one line, then "Fatal Python error: PyThreadState_Get" while the interpreter
finalized, and died of SIGABRT. The tests below reproduce what can be reproduced at will: a thread
that blocks the interpreter's exit (as a process pool's manager thread can, whose workers were
killed) and an interrupt between a temporary file's creation and its ``try``.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest
from process_group import alive_in_group

from decoupled_rrr.io.atomic import (
    PART_PATTERN,
    atomic_dir,
    atomic_path,
    atomic_write_text,
    interrupts_deferred,
)

EXE = shutil.which("decoupled-rrr", path=str(Path(sys.executable).parent)) or "decoupled-rrr"


def test_an_interrupt_in_a_deferred_block_is_raised_when_the_block_ends():
    done = []
    with pytest.raises(KeyboardInterrupt):
        with interrupts_deferred():
            signal.raise_signal(signal.SIGINT)
            done.append("after the signal")  # the block goes on to its end
    assert done == ["after the signal"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # put back


def test_a_held_sigterm_calls_the_command_lines_handler_after_the_block():
    class Terminated(Exception):
        pass

    def raise_terminated(signum, frame):
        raise Terminated(signum)

    old = signal.signal(signal.SIGTERM, raise_terminated)
    try:
        with pytest.raises(Terminated) as got:
            with interrupts_deferred():
                signal.raise_signal(signal.SIGTERM)
                signal.raise_signal(signal.SIGINT)  # the first one held is the one acted on
        assert got.value.args == (signal.SIGTERM,)
        assert signal.getsignal(signal.SIGTERM) is raise_terminated
    finally:
        signal.signal(signal.SIGTERM, old)


def test_a_signal_with_no_python_handler_is_left_alone():
    old = signal.signal(signal.SIGTERM, signal.SIG_IGN)
    try:
        with interrupts_deferred():
            assert signal.getsignal(signal.SIGTERM) is signal.SIG_IGN
            signal.raise_signal(signal.SIGTERM)  # ignored, as before
        assert signal.getsignal(signal.SIGTERM) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGTERM, old)


def test_outside_the_main_thread_nothing_is_held():
    seen = []

    def work():
        with interrupts_deferred():
            seen.append(signal.getsignal(signal.SIGINT))

    t = threading.Thread(target=work)
    t.start()
    t.join()
    assert seen == [signal.default_int_handler]


def _storm(write, n: int, rng) -> int:
    """Run ``write(k)`` ``n`` times, each with a SIGINT at a random instant 0.02-1.5 ms after its start
    (a one-shot timer); returns how many were interrupted."""
    armed = [False]

    def interrupt(signum, frame):
        if armed[0]:
            armed[0] = False
            raise KeyboardInterrupt

    old_int = signal.signal(signal.SIGINT, interrupt)
    old_alarm = signal.signal(signal.SIGALRM, lambda s, f: signal.raise_signal(signal.SIGINT))
    hit = 0
    try:
        for k in range(n):
            try:
                armed[0] = True
                signal.setitimer(signal.ITIMER_REAL, rng.uniform(2e-5, 1.5e-3))
                write(k)
                signal.setitimer(signal.ITIMER_REAL, 0)
                armed[0] = False
            except KeyboardInterrupt:
                hit += 1
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old_alarm)
        signal.signal(signal.SIGINT, old_int)
    return hit


def test_an_interrupted_atomic_write_leaves_no_temporary_file(tmp_path, rng):
    """400 writes each cut at a random instant: every file is whole or absent, and no ``.part`` is
    left (the old writer left about one in 75 when the interrupt came between mkstemp and its
    ``try``, and one more when it came in the ``finally`` before the unlink)."""
    text = "x" * 4000

    def write(k):
        atomic_write_text(tmp_path / f"f{k % 7}.txt", text)
        with atomic_path(tmp_path / f"b{k % 5}.bin") as tmp:
            tmp.write_bytes(b"\0" * 20000)

    hit = _storm(write, 400, rng)
    assert hit > 300  # the storm reached the writes
    left = [p.name for p in tmp_path.iterdir() if PART_PATTERN.fullmatch(p.name)]
    assert left == []
    for p in tmp_path.glob("f*.txt"):
        assert p.read_text() == text
    for p in tmp_path.glob("b*.bin"):
        assert p.stat().st_size == 20000


def test_an_interrupted_folder_replacement_leaves_the_old_or_the_new_folder(tmp_path, rng):
    """A folder replaced 150 times, each cut at a random instant: it is always whole (old or new),
    and neither a ``.part`` folder nor the ``.NAME.old`` of the swap is left."""
    target = tmp_path / "out"

    def write(k):
        with atomic_dir(target) as tmp:
            for j in range(3):
                (tmp / f"{j}.txt").write_text(str(k))

    target.mkdir()
    for j in range(3):
        (target / f"{j}.txt").write_text("-1")
    _storm(write, 150, rng)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    values = {(target / f"{j}.txt").read_text() for j in range(3)}
    assert len(values) == 1 and sorted(os.listdir(target)) == ["0.txt", "1.txt", "2.txt"]


SWEEP_SPEC = (
    "[parameters]\nR = [0.05, 0.11]\nL1_3 = [0.2, 0.45]\nL2_3 = [0.2, 0.45]\nyO3 = [0.45, 0.8]\n"
    "[sampling]\nlevels = { R = 10, L1_3 = 20, L2_3 = 20, yO3 = 12 }\n"
    "[workspace]\ncenter = [0.0, 0.35]\nradius = 0.12\nresolution = 0.003\n"
    "[chunks]\ndesigns = 400\npoints = 400\n[torque]\nenabled = false\n[plots]\nslices = []\n"
)


@pytest.mark.serial
@pytest.mark.slow
def test_an_interrupted_program_exits_even_if_a_thread_would_block_the_interpreters_exit(tmp_path):
    """A thread that never ends (as a process pool's manager thread can, once its workers are killed)
    makes the interpreter's exit wait forever; the interrupted program does not wait for it, and
    multiprocessing's resource tracker has no semaphore to report (its exit handlers that release
    them ran). The program is ``decoupled_rrr.cli.main`` as the console script runs it."""
    spec = tmp_path / "spec.toml"
    spec.write_text(SWEEP_SPEC)
    out = tmp_path / "out"
    script = textwrap.dedent(
        f"""
        import sys, threading
        threading.Thread(target=threading.Event().wait, name="never-ends").start()  # not a daemon
        from decoupled_rrr.cli import main
        sys.argv = ["decoupled-rrr", "sweep", "--spec", {str(spec)!r}, "--output", {str(out)!r},
                    "--quiet", "--scheduler", "processes"]
        sys.exit(main())
        """
    )
    p = subprocess.Popen(
        [sys.executable, "-c", script],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    deadline = time.monotonic() + 90
    while not list(out.rglob("part-*.parquet")) and time.monotonic() < deadline:
        time.sleep(0.05)
    os.killpg(p.pid, signal.SIGINT)
    try:
        _, err = p.communicate(timeout=15)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        p.communicate()
        pytest.fail("the interrupted program waited for a thread that never ends")
    assert p.returncode == 130, err
    assert err.strip() == "decoupled-rrr sweep: interrupted", err
    assert not alive_in_group(p.pid), "a worker outlived the sweep"


def test_a_program_that_finishes_still_runs_its_exit_handlers(tmp_path):
    """Only an interrupt skips the finalization: a command that ends normally runs ``atexit``."""
    script = textwrap.dedent(
        """
        import atexit, sys
        atexit.register(lambda: print("exit handlers ran", file=sys.stderr))
        from decoupled_rrr.cli import main
        sys.argv = ["decoupled-rrr", "plan", "--output", sys.argv[1]]
        sys.exit(main())
        """
    )
    p = subprocess.run(
        [sys.executable, "-c", script, str(tmp_path / "plan")], capture_output=True, text=True, timeout=60
    )
    assert p.returncode == 0 and p.stderr.strip() == "exit handlers ran", p.stderr
    assert (tmp_path / "plan" / "summary.json").is_file()
