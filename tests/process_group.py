"""The processes of a process group, read from ``/proc`` (no ``ps``: its options, and how wide it
prints a command line, differ between systems)."""

from __future__ import annotations

import time
from pathlib import Path


def group_processes(pgid: int) -> list[tuple[int, str, str]]:
    """``(pid, state, command line)`` of every process whose group is ``pgid`` (state ``Z``: zombie)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            cmdline = (entry / "cmdline").read_bytes()
        except OSError:  # gone meanwhile
            continue
        fields = stat[stat.rindex(")") + 2 :].split()  # after "pid (comm) "
        state, group = fields[0], int(fields[2])
        if group == pgid:
            found.append((int(entry.name), state, cmdline.replace(b"\0", b" ").decode(errors="replace")))
    return found


def alive_in_group(pgid: int, wait: float = 3.0) -> list[str]:
    """Command lines of the group's processes that are neither gone nor zombies after at most
    ``wait`` s (the resource tracker leaves when the driver has gone)."""
    deadline = time.monotonic() + wait
    while True:
        alive = [cmd for _, state, cmd in group_processes(pgid) if state != "Z"]
        if not alive or time.monotonic() > deadline:
            return alive
        time.sleep(0.1)
