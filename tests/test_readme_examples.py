"""The README's command-line section, run line by line, so that it cannot go stale (issue 16).

The lines are read from the README's first code block under "## Command line" and run in order in
one temporary folder holding a copy of ``examples/`` (a line reuses what an earlier one wrote), each
through a shell as a user would type it. Sizes are made small by options appended to a line (the
last value of an option wins in argparse) and by a smaller sweep spec, so the lines run as written.
Their stderr goes to a pipe, so none draws a progress bar (issue 16).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent

SMALL = {  # command: options appended to its README line
    "reproduce": "--no-simulation --frames 2 --robustness-seeds 0",
    "robustness": "--seeds 2 --scheduler synchronous",
    "sweep": "--scheduler synchronous",
    "simulate": "--dt 1e-3",
}

SMALL_SWEEP = """[parameters]
R = [0.08, 0.12]
L2_3 = [0.30, 0.36]
[sampling]
levels = { R = 2, L2_3 = 2 }
[workspace]
center = [0.0, 0.35]
radius = 0.05
resolution = 0.05
[torque]
selected = 1
top_k = 1
method = "crossing"
samples = 51
[plots]
slices = [["R", "L2_3"]]
"""


def readme_lines() -> list[str]:
    text = (ROOT / "README.md").read_text()
    section = text.split("## Command line", 1)[1].split("\n## ", 1)[0]
    block = re.search(r"```\n(.*?)```", section, re.S).group(1)
    return [ln.strip() for ln in block.splitlines() if ln.strip().startswith("decoupled-rrr ")]


def test_the_readme_shows_every_command():
    from decoupled_rrr.cli import COMMANDS

    shown = {ln.split()[1] for ln in readme_lines()}
    assert shown == set(COMMANDS), set(COMMANDS) ^ shown


@pytest.mark.slow
def test_every_readme_command_line_runs(tmp_path):
    shutil.copytree(ROOT / "examples", tmp_path / "examples", ignore=shutil.ignore_patterns("*.ipynb"))
    (tmp_path / "examples" / "sweep.toml").write_text(SMALL_SWEEP)
    env = dict(os.environ, PATH=f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}")
    lines = readme_lines()
    assert len(lines) >= 10
    for line in lines:
        command, _, comment = line.partition("#")
        words = command.split()
        small = SMALL.get(words[1], "")
        if ">" in command:  # keep the redirection last
            head, _, target = command.partition(">")
            command = f"{head} {small} > {target}"
        else:
            command = f"{command} {small}"
        p = subprocess.run(
            ["bash", "-c", command], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600
        )
        assert p.returncode == 0, (line, p.stdout[-1000:], p.stderr[-2000:])
        assert "Traceback" not in p.stderr, (line, p.stderr)
        # stderr is a pipe: no progress bar, so no cursor escapes nor carriage returns in a log
        assert "\x1b[" not in p.stderr and "\r" not in p.stderr, (line, p.stderr[-500:])
    for made in (
        "my.toml",
        "case2/plan.png",
        "case2/simulation/simulation.csv",
        "tracking.svg",
        "robot.xml",
        "out/report.html",
        "sweep/summary.json",
        "study/summary.json",
    ):
        assert (tmp_path / made).is_file(), made
