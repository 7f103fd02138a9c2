"""Trust at the command line and in the files (issue 11): self-contained atomic plan folders, one line
per error (exit 2) and per warning, missing extras named first, resource guards, prompt interrupts,
no stale or partial files, strict CSVs and TOMLs, designs that plan and export alike.

Each test reproduces a case of the issue. ``test_trust_cli_files.py`` holds the rest (partial and
stale files, CSV and TOML quirks, designs, messages) and the properties that run the command line
on malformed files and paths and check the contract: exit code, one line on stderr, no traceback,
no NaN in what is written, nothing half-written.
"""

from __future__ import annotations

import contextlib
import dataclasses
import errno
import io
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from process_group import alive_in_group, group_processes

from decoupled_rrr.cli import main
from decoupled_rrr.cli.guard import run_command
from decoupled_rrr.design import PAPER_DESIGN, load_design, save_design
from decoupled_rrr.errors import InputError, SingularityWarning
from decoupled_rrr.formats import folders, plans
from decoupled_rrr.formats.plans import PLAN_FILES, spec_to_toml, write_plan
from decoupled_rrr.planning import CPath, Method, MotionSpec, Objective, plan_motion
from decoupled_rrr.planning.spec import load_spec
from decoupled_rrr.singularities import orientation_singularities

ROOT = Path(__file__).resolve().parents[1]
EXE = shutil.which("decoupled-rrr", path=str(Path(sys.executable).parent)) or "decoupled-rrr"
COLS = "t,x,y,phi,xd,yd,phid,xdd,ydd,phidd".split(",")
PHI_S = orientation_singularities(PAPER_DESIGN, (-0.1, 0.45)).phi
MY_DESIGN = PAPER_DESIGN.replace(mp=0.8, Ip=0.003)
SMALL = "samples = 101\n"
HEALTH = [HealthCheck.function_scoped_fixture, HealthCheck.too_slow]


def cli(*args) -> tuple[int, str, str]:
    """The command line in this process: (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in args])
        except SystemExit as exc:  # argparse
            code = exc.code
    return code, out.getvalue(), err.getvalue()


def run(*args, cwd=None, timeout=120, code=None):
    p = subprocess.run([EXE, *map(str, args)], capture_output=True, text=True, timeout=timeout, cwd=cwd)
    if code is not None:
        assert p.returncode == code, (p.returncode, p.stdout, p.stderr)
    return p


def one_line(err: str, cmd: str, kind: str = "error") -> str:
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"decoupled-rrr {cmd}: {kind}: "), err
    assert "Traceback" not in err
    return lines[0]


def no_parts(folder: Path):
    assert not [p for p in folder.rglob("*") if p.name.endswith(".part")]


def csv_file(path: Path, rows, header=COLS, bom=False) -> Path:
    text = ",".join(header) + "\n" + "".join(",".join(repr(float(v)) for v in r) + "\n" for r in rows)
    path.write_text(("\ufeff" if bom else "") + text, encoding="utf-8")
    return path


def rows(n=5):
    return [[0.01 * k, -0.1, 0.45, 1.0 + 0.01 * k, 0, 0, 1.0, 0, 0, 0] for k in range(n)]


def spec_fields(spec) -> dict:
    def plain(v):
        if isinstance(v, CPath):
            return spec_fields(v)
        return v.tolist() if isinstance(v, np.ndarray) else v

    return {f.name: plain(getattr(spec, f.name)) for f in dataclasses.fields(spec) if f.compare}


# ---- 1. plan folders: self-contained, atomic ---------------------------------------------------
def test_a_plan_folder_holds_its_design_and_spec(tmp_path):
    save_design(MY_DESIGN, tmp_path / "my.toml")
    (tmp_path / "s.toml").write_text(SMALL + "[phi]\nturns = -1.0\n[limits]\ntau_max = [90.0, 90.0, 90.0]\n")
    code, out, err = cli(
        "plan", "--design", tmp_path / "my.toml", "--spec", tmp_path / "s.toml", "--output", tmp_path / "P"
    )
    assert code == 0, err
    assert sorted(p.name for p in (tmp_path / "P").iterdir()) == sorted(PLAN_FILES)
    assert load_design(tmp_path / "P" / "design.toml") == MY_DESIGN
    assert spec_fields(load_spec(tmp_path / "P" / "spec.toml")) == spec_fields(load_spec(tmp_path / "s.toml"))
    assert not hasattr(plans, "load_spec") and not hasattr(plans, "_SPEC_KEYS")  # one motion-spec loader


specs = st.builds(
    MotionSpec,
    path=st.one_of(
        st.builds(CPath.fixed, st.tuples(st.floats(-1, 1), st.floats(-1, 1))),
        st.builds(
            CPath,
            kind=st.just("polyline"),
            duration=st.floats(0.1, 9),
            points=st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1)), min_size=2, max_size=4),
        ),
        st.builds(
            CPath,
            kind=st.just("circle"),
            center=st.tuples(st.floats(-1, 1), st.floats(-1, 1)),
            radius=st.floats(1e-3, 1),
            start_angle=st.floats(-999, 999).map(math.radians),
            arc=st.floats(-999, 999).map(math.radians),
            duration=st.floats(0.1, 9),
        ),
    ),
    phi_start=st.floats(-1e4, 1e4).map(math.radians),  # radians from degrees, as load_spec makes them
    turns=st.floats(0.1, 50) | st.floats(-50, -0.1),
    duration=st.floats(9, 100),  # at least the path's: a path longer than its motion is refused (issue 20)
    method=st.sampled_from(Method),
    samples=st.integers(3, 10**6),
    crossing_rate=st.floats(1e-3, 10),
    crossing_times=st.none() | st.lists(st.floats(0.01, 1.0), max_size=3).map(tuple),
    knot_jerk=st.floats(-1e3, 1e3),
    objective=st.sampled_from(Objective),
    monotonic=st.booleans(),
    min_segment=st.floats(0, 0.5),
    max_segment=st.none() | st.floats(0.6, 5),
    max_iter=st.integers(1, 10**4),
    tau_max=st.none() | st.tuples(*[st.floats(0.1, 1e3)] * 3),
    qd_max=st.none() | st.tuples(*[st.floats(0.1, 1e3)] * 3),
    min_speed=st.floats(0, 10),
)


@settings(max_examples=60, deadline=None, suppress_health_check=HEALTH)
@given(spec=specs)
def test_spec_toml_reads_back_to_the_same_spec(tmp_path, spec):
    (tmp_path / "spec.toml").write_text(spec_to_toml(spec))
    assert spec_fields(load_spec(tmp_path / "spec.toml")) == spec_fields(spec)


def test_simulate_uses_the_folder_design_and_says_which(tmp_path):
    save_design(MY_DESIGN, tmp_path / "my.toml")
    run("plan", "--design", tmp_path / "my.toml", "--output", tmp_path / "P", code=0)
    p = run("simulate", "--plan", tmp_path / "P", code=0)
    assert p.stdout.splitlines()[0] == f"design: {tmp_path / 'P' / 'design.toml'}"
    assert p.stdout.splitlines()[1].startswith("tracked"), p.stdout  # the paper's robot: "not tracked"
    (tmp_path / "P" / "design.toml").write_text("[geometry]\n")  # unreadable: --design stands in for it
    p = run("simulate", "--plan", tmp_path / "P", "--design", tmp_path / "my.toml", "--dt", 1e-3, code=0)
    assert p.stdout.splitlines()[0] == f"design: {tmp_path / 'my.toml'} (--design)"


def test_a_new_plan_replaces_the_old_folder_whole(tmp_path):
    P = tmp_path / "P"
    write_plan(plan_motion(PAPER_DESIGN, MotionSpec(samples=101)), P)
    (P / "simulation.csv").write_text("old")
    (P / "notes.txt").write_text("old")
    assert cli("plan", "--output", P)[0] == 0
    assert sorted(p.name for p in P.iterdir()) == sorted(PLAN_FILES)
    no_parts(tmp_path)


def test_a_failed_plan_leaves_the_old_folder_as_it_was(tmp_path, monkeypatch):
    P = tmp_path / "P"
    write_plan(plan_motion(PAPER_DESIGN, MotionSpec(samples=101)), P)
    before = {p.name: p.read_bytes() for p in P.iterdir()}

    def full(*args, **kw):
        raise OSError(errno.ENOSPC, "No space left on device", str(P / "summary.json"))

    monkeypatch.setattr(folders, "write_json", full)  # the summary's writer (formats.folders.write_summary)
    code, _, err = cli("plan", "--output", P)
    assert code == 2 and "No space left on device" in one_line(err, "plan")
    assert {p.name: p.read_bytes() for p in P.iterdir()} == before
    no_parts(tmp_path)


def test_plan_refuses_to_replace_a_folder_that_is_not_a_plan(tmp_path):
    (tmp_path / "thesis").mkdir()
    (tmp_path / "thesis" / "thesis.tex").write_text("precious")
    code, _, err = cli("plan", "--output", tmp_path / "thesis")
    assert code == 2 and "not a plan folder" in one_line(err, "plan")
    assert (tmp_path / "thesis" / "thesis.tex").read_text() == "precious"


# ---- 2. broken limits ---------------------------------------------------------------------------
def test_broken_limits_exit_3_with_one_line_per_limit_and_the_plan_written(tmp_path):
    (tmp_path / "s.toml").write_text(
        SMALL + "[limits]\ntau_max = [0.1, 100.0, 0.1]\nqd_max = [100.0, 100.0, 0.01]\n"
    )
    code, _, err = cli("plan", "--spec", tmp_path / "s.toml", "--output", tmp_path / "P")
    assert code == 3, err
    lines = err.splitlines()
    assert [re.search(r"limits\.\w+\[\d\]", s)[0] for s in lines] == [
        "limits.tau_max[0]",
        "limits.tau_max[2]",
        "limits.qd_max[2]",
    ], err
    assert all(s.startswith("decoupled-rrr plan: limit broken: ") for s in lines)
    assert sorted(p.name for p in (tmp_path / "P").iterdir()) == sorted(PLAN_FILES)


# ---- 3. every input and output error is one line ------------------------------------------------
@pytest.mark.parametrize(
    "args, needle",
    [
        (["plan", "--output", "FILE"], "is a file, not a folder"),
        (["plan", "--output", "FILE/sub"], "FILE is a file, not a folder"),
        (["plan", "--output", "/proc/self/x"], "/proc/self"),
        (["plan", "--output", "-"], "standard output"),
        (["plan", "--output", "a/b/c"], "create the folders first"),
        (["plan", "--output", "x" * 300], "name too long"),
        (["plan", "--output", "bad\0name"], "NUL"),
        (["torques", "--trajectory", "in.csv", "--output", "DIR"], "is a folder"),
        (
            ["reproduce", "--output", "-"],
            "standard output",
        ),  # a folder; a CSV's '-' is stdout (test_cli_usability)
        (["torques", "--trajectory", "in.csv", "--output", "FIFO"], "not a regular file"),
        (["export-mjcf", "--output", "DIR"], "is a folder"),
        (
            ["sweep", "--spec", ROOT / "examples" / "sweep.toml", "--output", "FILE"],
            "is a file, not a folder",
        ),
    ],
)
def test_a_bad_output_path_is_one_line_and_exit_2(tmp_path, monkeypatch, args, needle):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "FILE").write_text("x")
    (tmp_path / "DIR").mkdir()
    os.mkfifo(tmp_path / "FIFO")
    csv_file(tmp_path / "in.csv", rows())
    code, out, err = cli(*args)
    assert code == 2 and needle in one_line(err, args[0]), err
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "DIR",
        "FIFO",
        "FILE",
        "in.csv",
    ]  # nothing written, no "-"


HIDE = """import sys
class Hide:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in {hidden!r}:
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
sys.meta_path.insert(0, Hide())
from decoupled_rrr.cli import main
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.parametrize(
    "args, hidden, extra",
    [
        (["export-mjcf", "--output", "m.xml"], {"mujoco"}, "sim"),
        (["simulate", "--plan", "P"], {"mujoco"}, "sim"),
        (["reproduce", "--output", "R", "--no-simulation"], {"matplotlib"}, "plot"),
        (["sweep", "--spec", ROOT / "examples" / "sweep.toml", "--output", "SW"], {"pyarrow"}, "sweep"),
    ],
)
def test_a_missing_extra_is_named_before_any_work(tmp_path, args, hidden, extra):
    tic = time.perf_counter()
    p = subprocess.run(
        [sys.executable, "-c", HIDE.format(hidden=hidden), *map(str, args)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 2 and f"pip install 'decoupled-rrr[{extra}]'" in one_line(p.stderr, args[0])
    assert list(tmp_path.iterdir()) == [] and time.perf_counter() - tic < 20


@pytest.mark.parametrize(
    "exc, code, needle",
    [
        (InputError("bad spec"), 2, "bad spec"),
        (OSError(errno.ENOSPC, "No space left on device", "out.csv"), 2, "out.csv: No space left on device"),
        (UnicodeDecodeError("utf-8", b"\xe9", 0, 1, "invalid continuation byte"), 2, "not UTF-8"),
        (OverflowError("math range error"), 2, "too large"),
        (MemoryError(), 2, "out of memory"),
        (ModuleNotFoundError("No module named 'pyarrow'", name="pyarrow"), 2, "decoupled-rrr[sweep]"),
        (RuntimeError("oops"), 1, "internal error RuntimeError: oops"),
    ],
)
def test_every_error_is_one_line_after_any_warning(exc, code, needle):
    def command(args):
        np.ones(2) / np.zeros(2)  # a numpy RuntimeWarning before the error
        warnings.warn(SingularityWarning("tau is infinite at sample 3"), stacklevel=2)
        raise exc

    err = io.StringIO()
    with contextlib.redirect_stderr(err), warnings.catch_warnings():
        warnings.simplefilter("always")
        assert run_command("plan", command, None) == code
    assert needle in one_line(err.getvalue(), "plan")
    with pytest.raises(type(exc)), warnings.catch_warnings():  # --debug: Python's own traceback
        warnings.simplefilter("ignore")
        run_command("plan", command, None, debug=True)


def test_warnings_are_one_line_each_in_the_files_terms(tmp_path):
    r = [
        [0, -0.1, 0.45, 1.0, 0, 0, 1, 0, 0, 0],
        [0.1, -0.1, 0.45, PHI_S[0], 0, 0, 1, 0, 0, 0],
        [0.2, -0.1, 0.45, 2.5, 0, 0, 1, 0, 0, 0],
    ]
    p = run(
        "torques", "--trajectory", csv_file(tmp_path / "in.csv", r), "--output", tmp_path / "o.csv", code=0
    )
    assert "first at line 3 (t = 0.1 s)" in one_line(
        p.stderr, "torques", "warning"
    )  # not Python's 2-line format


def test_debug_shows_the_traceback_and_usage_errors_are_one_line(tmp_path):
    assert "Traceback" in run("plan", "--output", "-", "--debug", code=1).stderr
    assert "Traceback" in run("--debug", "plan", "--output", "-", code=1).stderr
    code, _, err = cli("plan")
    assert code == 2 and "--output" in one_line(err, "plan")


# ---- 4. resource guards before allocation -------------------------------------------------------
def test_guards_refuse_before_allocating_and_say_how_to_raise_the_limit(tmp_path):
    write_plan(plan_motion(PAPER_DESIGN, MotionSpec(samples=101)), tmp_path / "P")
    tic = time.perf_counter()
    code, _, err = cli("simulate", "--plan", tmp_path / "P", "--dt", "1e-9")
    assert code == 2 and "--max-steps" in one_line(err, "simulate") and time.perf_counter() - tic < 10
    sweep = (ROOT / "examples" / "sweep.toml").read_text().replace("resolution = 0.01", "resolution = 1e-6")
    (tmp_path / "sweep.toml").write_text(sweep)
    code, _, err = cli("sweep", "--spec", tmp_path / "sweep.toml", "--output", tmp_path / "SW")
    assert code == 2 and "workspace.max_points" in one_line(err, "sweep") and not (tmp_path / "SW").exists()
    (tmp_path / "sweep.toml").write_text(
        sweep.replace("resolution = 1e-6", "resolution = 0.01\nmax_points = 100")
    )
    assert re.search(
        r"gives about \d+ workspace points, more than the limit of 100",
        one_line(cli("sweep", "--spec", tmp_path / "sweep.toml", "--output", tmp_path / "SW")[2], "sweep"),
    )
    code, _, err = cli(
        "torques",
        "--trajectory",
        csv_file(tmp_path / "in.csv", rows(9)),
        "--output",
        tmp_path / "o.csv",
        "--max-rows",
        8,
    )
    assert code == 2 and "more than 8 data lines" in one_line(err, "torques") and "--max-rows" in err


# ---- 5. sweep stops at once on SIGINT ------------------------------------------------------------
@pytest.mark.serial
@pytest.mark.slow
def test_sweep_exits_promptly_on_sigint_every_time_and_resumes(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(
        "[parameters]\nR = [0.05, 0.11]\nL1_3 = [0.2, 0.45]\nL2_3 = [0.2, 0.45]\nyO3 = [0.45, 0.8]\n"
        "[sampling]\nlevels = { R = 10, L1_3 = 20, L2_3 = 20, yO3 = 12 }\n"
        "[workspace]\ncenter = [0.0, 0.35]\nradius = 0.12\nresolution = 0.003\n"
        "[chunks]\ndesigns = 400\npoints = 400\n[torque]\nenabled = false\n[plots]\nslices = []\n"
    )
    args = [EXE, "sweep", "--spec", spec, "--output", tmp_path / "out", "--quiet", "--scheduler", "processes"]
    rng = np.random.default_rng(8)
    for k in range(10):
        before = len(list((tmp_path / "out").rglob("part-*.parquet")))
        p = subprocess.Popen(
            args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
        )
        if k % 2:  # while the workers start or the first tasks run
            # once the command runs: the driver has started a process (the pool's resource tracker
            # first). Before that, Python is still starting, and a Ctrl-C in its start-up (in a .pth
            # file of site-packages, say) is Python's to report, not the command's.
            deadline = time.monotonic() + 60
            while len(group_processes(p.pid)) < 2 and time.monotonic() < deadline:
                time.sleep(0.02)
            time.sleep(rng.uniform(0.0, 1.8))
        else:  # in full work: after a new chunk part is written
            deadline = time.monotonic() + 60
            while (
                len(list((tmp_path / "out").rglob("part-*.parquet"))) == before
                and time.monotonic() < deadline
            ):
                time.sleep(0.05)
            time.sleep(rng.uniform(0.0, 1.0))
        tic = time.perf_counter()
        os.killpg(p.pid, signal.SIGINT)  # as Ctrl-C: to the driver and its workers
        try:
            _, err = p.communicate(timeout=5)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            pytest.fail("sweep did not exit within 5 s of SIGINT")
        assert p.returncode in (130, 0) and time.perf_counter() - tic < 5, err
        assert "Traceback" not in err and len(err.splitlines()) <= 1, err
        assert not alive_in_group(p.pid), "a worker outlived the sweep"
    r = run(*args[1:], "--max-chunks", 0, code=3)
    done, total = map(int, re.search(r"geometry stage (\d+)/(\d+)", r.stderr).groups())
    assert 0 < done <= total
    no_parts(tmp_path / "out")
