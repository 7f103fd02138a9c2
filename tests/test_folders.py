"""Output folders (issue 20, items 1, 2, 9, 10, 13) and folders read back as typed objects (issue 21).

Every command that writes a folder knows its kind (``"kind"`` in its summary.json, or an older
folder's files) and replaces or writes into only an empty folder or one of its own kind; anything
else is one line, exit 2, and nothing in it changes. A plan, simulation or robustness folder reads
back as the ``Plan``, ``SimulationResult`` or ``RobustnessResult`` that was written. The issue's
command lines run as subprocesses, on small inputs.
"""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pandas.testing import assert_frame_equal
from reproduce_run import shared_run

from decoupled_rrr import robustness as rb
from decoupled_rrr.design import PAPER_DESIGN, save_design
from decoupled_rrr.errors import InputError
from decoupled_rrr.formats.folders import FOREIGN, FolderKind, claim_folder, folder_kind
from decoupled_rrr.formats.plans import read_plan, write_plan, write_simulation
from decoupled_rrr.formats.robot_plans import write_robot_plan
from decoupled_rrr.io.json_io import json_ready
from decoupled_rrr.planning import Method, MotionSpec, Plan, plan_motion
from decoupled_rrr.planning.robot_plans import plan_robot
from decoupled_rrr.planning.robot_spec import load_robot_spec
from decoupled_rrr.report.job import FIVEBAR_SPEC
from decoupled_rrr.robots import load_robot
from decoupled_rrr.simulation.conditions import Conditions, ControllerSpec

ROOT = Path(__file__).resolve().parents[1]
EXE = shutil.which("decoupled-rrr", path=str(Path(sys.executable).parent)) or "decoupled-rrr"
SRC = ROOT / "src" / "decoupled_rrr"


def run(*args, env=None, timeout=300):
    return subprocess.run([EXE, *map(str, args)], capture_output=True, text=True, timeout=timeout, env=env)


def refused(p, cmd: str) -> str:
    """The one error line of a refused command (exit 2, no traceback)."""
    lines = p.stderr.splitlines()
    assert p.returncode == 2 and len(lines) == 1, (p.returncode, p.stdout, p.stderr)
    assert lines[0].startswith(f"decoupled-rrr {cmd}: error: ") and "Traceback" not in p.stderr
    return lines[0]


def snapshot(folder: Path) -> dict:
    """Every file under ``folder`` with its bytes and every folder (nothing in it may change)."""
    return {
        p.relative_to(folder).as_posix(): (p.read_bytes() if p.is_file() else None) for p in folder.rglob("*")
    }


# ----------------------------------------------------------------------------------------------
# one folder of each kind, made once
# ----------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """{kind: folder}: a plan, its simulation, a robustness study, a sweep, a reproduce folder and a
    foreign folder ({} in summary.json beside a thesis.tex)."""
    from decoupled_rrr.simulation import simulate, simulation_summary
    from decoupled_rrr.sweep import parse_spec, run_sweep

    root = tmp_path_factory.mktemp("kinds")
    plan = plan_motion(PAPER_DESIGN, MotionSpec(samples=201))
    write_plan(plan, root / "plan")
    result = simulate(plan, dt=1e-3)
    summary = plan.summary().as_dict() | {"simulation": simulation_summary(result, plan.summary())}
    summary["simulation"]["plan"] = str(root / "plan")
    write_simulation(root / "plan" / "simulation", result, summary)
    spec = rb.RobustnessSpec(seed=1, seeds=1, conditions=Conditions(), controllers=(ControllerSpec(),))
    study = rb.run_robustness(spec, [root / "plan"], root / "study", scheduler="synchronous")
    rb.run_envelope(
        spec, [root / "plan"], root / "envelope", vary=["delay_periods=1"], scheduler="synchronous"
    )
    sweep = {
        "parameters": {"R": [0.08, 0.12]},
        "sampling": {"method": "grid", "levels": {"R": 2}},
        "workspace": {
            "shape": "box",
            "xmin": -0.12,
            "xmax": -0.06,
            "ymin": 0.40,
            "ymax": 0.46,
            "resolution": 0.03,
        },
        "torque": {"enabled": False},
    }
    run_sweep(parse_spec(sweep), root / "sweep", scheduler="synchronous")
    shared = shared_run()  # the suite's one `reproduce` run, copied: a reproduce folder as written
    assert shared.returncode == 0, shared.stderr
    shutil.copytree(shared.output, root / "repz")
    robot_spec = ROOT / "examples" / "scherbot_crossing.toml"
    robot = load_robot(ROOT / "examples" / "robots" / "scherbot.toml")
    robot_plan = plan_robot(robot, load_robot_spec(robot_spec, robot.dof))
    write_robot_plan(robot, robot_plan, root / "robotplan", spec_file=robot_spec)
    (root / "thesis").mkdir()
    (root / "thesis" / "summary.json").write_text("{}")
    (root / "thesis" / "thesis.tex").write_text("\\documentclass{article} precious")
    folders = {
        "plan": root / "plan",
        "robot plan": root / "robotplan",
        "simulation": root / "plan" / "simulation",
        "robustness": root / "study",
        "envelope": root / "envelope",
        "sweep": root / "sweep",
        "reproduce": root / "repz",
        "foreign": root / "thesis",
    }
    return folders | {
        "_plan": plan,
        "_result": result,
        "_study": study,
        "_robot": (robot, robot_plan, robot_spec),
    }


def copy(made, kind: str, tmp_path: Path) -> Path:
    dst = tmp_path / f"victim-{kind}"
    shutil.copytree(made[kind], dst)
    return dst


def test_every_summary_names_its_kind_and_older_folders_are_known_by_their_files(made, tmp_path):
    for kind in FolderKind:
        s = json.loads((made[kind.value] / "summary.json").read_text())
        assert next(iter(s)) == "kind" and s["kind"] == kind.value, kind
        assert folder_kind(made[kind.value]) is kind
        old = copy(made, kind.value, tmp_path)  # the same folder written before the kind field
        s.pop("kind")
        (old / "summary.json").write_text(json.dumps(s))
        assert folder_kind(old) is kind, kind
        if kind in (
            FolderKind.ROBUSTNESS,
            FolderKind.ENVELOPE,
            FolderKind.SWEEP,
        ):  # unfinished: its parts, no summary.json
            (old / "summary.json").unlink()
            assert folder_kind(old) is kind, kind
    assert folder_kind(made["foreign"]) == FOREIGN and folder_kind(tmp_path / "none") is None
    (tmp_path / "empty").mkdir()
    assert folder_kind(tmp_path / "empty") is None
    # the study's file set is the study's outputs: a test keeps the marker equal to them
    unfinished = copy(made, "robustness", tmp_path / "u")
    (unfinished / "summary.json").unlink()
    (unfinished / "notes.txt").write_text("mine")
    assert folder_kind(unfinished) == FOREIGN  # a file a study never writes: not a study's folder
    assert set(rb.OUTPUT_FILES) - {"summary.json"} <= {p.name for p in made["robustness"].iterdir()}


# ---- issue 20, item 1: plan --output DIR never replaces another command's folder ---------------
@pytest.mark.parametrize("kind", ["reproduce", "robustness", "sweep", "simulation", "foreign"])
def test_plan_refuses_a_folder_of_another_kind_and_changes_nothing(made, tmp_path, kind):
    victim = copy(made, kind, tmp_path)
    before = snapshot(victim)
    line = refused(run("plan", "--output", victim), "plan")
    assert str(victim) in line and "refusing" in line and ".part" not in line
    assert snapshot(victim) == before
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary folder left
    if kind == "reproduce":  # the 21 files, report.html among them
        assert len(before) >= 21 and "report.html" in before


# ---- issue 20, item 2: robustness and sweep never overwrite another folder's summary.json ---------
def test_robustness_and_sweep_refuse_a_plan_or_simulation_folder(made, tmp_path):
    victim = copy(made, "plan", tmp_path)  # cp -r case2 victim
    before = snapshot(victim)
    line = refused(run("robustness", "--plan", made["plan"], "--output", victim, "--seeds", 1), "robustness")
    assert "is a plan folder" in line and "not a robustness folder" in line
    sim = victim / "simulation"
    assert refused(run("robustness", "--plan", made["plan"], "--output", sim, "--seeds", 1), "robustness")
    line = refused(run("sweep", "--spec", ROOT / "examples" / "sweep.toml", "--output", victim), "sweep")
    assert "is a plan folder" in line
    assert snapshot(victim) == before
    p = run("show", sim, "--output", tmp_path / "t.png")  # the simulation folder is still one
    assert p.returncode == 0, p.stderr


def test_every_writer_refuses_every_other_kind_before_any_work(made, tmp_path):
    from decoupled_rrr.report import reproduce
    from decoupled_rrr.sweep import load_spec, run_sweep

    spec = rb.RobustnessSpec(seed=1, seeds=1, conditions=Conditions(), controllers=(ControllerSpec(),))
    writers = {
        FolderKind.PLAN: lambda out: write_plan(made["_plan"], out),
        FolderKind.ROBOT_PLAN: lambda out: write_robot_plan(
            made["_robot"][0], made["_robot"][1], out, spec_file=made["_robot"][2]
        ),
        FolderKind.SIMULATION: lambda out: write_simulation(out, made["_result"], {}),
        FolderKind.ROBUSTNESS: lambda out: rb.run_robustness(
            spec, [made["plan"]], out, scheduler="synchronous"
        ),
        FolderKind.ENVELOPE: lambda out: rb.run_envelope(
            spec, [made["plan"]], out, vary=["delay_periods=1"], scheduler="synchronous"
        ),
        FolderKind.SWEEP: lambda out: run_sweep(load_spec(ROOT / "examples" / "sweep.toml"), out),
        FolderKind.REPRODUCE: lambda out: reproduce(
            output=out, simulation=False, frames=2, robustness_seeds=0
        ),
    }
    for writer, write in writers.items():
        for kind in ["foreign", *(k.value for k in FolderKind if k is not writer)]:
            victim = copy(made, kind, tmp_path / f"{writer.value}-{kind}")
            before = snapshot(victim)
            with pytest.raises(InputError) as exc:
                write(victim)
            assert "\n" not in str(exc.value) and str(victim) in str(exc.value), (writer, kind)
            assert snapshot(victim) == before, (writer, kind)
        assert claim_folder(made[writer.value], writer) == made[writer.value]  # its own kind: replaced
        assert claim_folder(tmp_path / "new", writer) == tmp_path / "new"
    with pytest.raises(InputError, match="itself"):
        claim_folder(Path.cwd(), FolderKind.PLAN)


def test_simulate_output_force_replaces_only_a_simulation_folder(made, tmp_path):
    plan = copy(made, "plan", tmp_path)
    study = copy(made, "robustness", tmp_path)
    before = snapshot(study)
    line = refused(run("simulate", "--plan", plan, "--dt", 1e-3, "--output", study, "--force"), "simulate")
    assert "is a robustness folder" in line and snapshot(study) == before
    p = run("simulate", "--plan", plan, "--dt", 1e-3, "--output", plan / "simulation", "--force")
    assert p.returncode == 0, p.stderr


# ---- issue 20, item 9: a missing extra is found before any work ------------------------------------
def test_a_broken_extra_ends_robustness_and_sweep_before_any_run(made, tmp_path):
    fake = tmp_path / "site" / "matplotlib"
    fake.mkdir(parents=True)  # installed (find_spec finds it) but unimportable
    (fake / "__init__.py").write_text("raise ImportError('matplotlib is broken')\n")
    env = {"PYTHONPATH": f"{tmp_path / 'site'}:{ROOT / 'src'}", "PATH": "/usr/bin:/bin"}
    for cmd, args in (
        ("robustness", ["--plan", made["plan"], "--seeds", 2, "--scheduler", "synchronous"]),
        ("sweep", ["--spec", ROOT / "examples" / "sweep.toml", "--scheduler", "synchronous"]),
    ):
        out = tmp_path / cmd
        line = refused(run(cmd, *args, "--output", out, env=env, timeout=60), cmd)
        assert "matplotlib is broken" in line and "dependency" in line
        assert not out.exists(), sorted(p.name for p in out.rglob("*"))  # no part computed


def test_a_failure_while_writing_never_leaves_runs_without_their_summary(made, tmp_path, monkeypatch):
    spec = rb.RobustnessSpec(seed=1, seeds=1, conditions=Conditions(), controllers=(ControllerSpec(),))
    out = copy(made, "robustness", tmp_path)  # its parts are reused: nothing to compute

    def fail(*args, **kwargs):
        raise OSError(28, "No space left on device", str(out / "summary.json"))

    monkeypatch.setattr(rb.results, "write_summary", fail)
    with pytest.raises(OSError, match="No space"):
        rb.run_robustness(spec, [made["plan"]], out, scheduler="synchronous")
    names = {p.name for p in out.iterdir()}
    assert names == {"chunks"}, names  # no runs.parquet or plot without its summary.json
    assert folder_kind(out) is FolderKind.ROBUSTNESS  # still the (unfinished) study's folder
    monkeypatch.undo()
    again = rb.run_robustness(spec, [made["plan"]], out, scheduler="synchronous")
    assert again.complete and again.computed == 0 and (out / "summary.json").is_file()


# ---- issue 20, item 10: a message names the path the user gave --------------------------------------
@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs /proc")
def test_show_to_a_path_it_cannot_write_names_that_path(made):
    line = refused(run("show", made["plan"], "--output", "/proc/x.png"), "show")
    assert "/proc/x.png" in line and ".part" not in line and ".x.png." not in line


# ---- issue 20, item 13 ------------------------------------------------------------------------------
def test_out_of_range_seeds_and_timestep_are_refused_naming_the_option(tmp_path):
    line = refused(
        run("reproduce", "--output", tmp_path / "r", "--robustness-seeds", 1000001, "--no-simulation"),
        "reproduce",
    )
    assert "--robustness-seeds" in line and "1000000" in line and not (tmp_path / "r").exists()
    from decoupled_rrr.report import reproduce

    with pytest.raises(InputError, match="robustness_seeds must be <= 1000000"):
        reproduce(output=tmp_path / "r", simulation=False, robustness_seeds=1_000_001)
    line = refused(run("export-mjcf", "--timestep", 10, "--output", tmp_path / "m.xml"), "export-mjcf")
    assert "--timestep" in line and "0.01" in line and not (tmp_path / "m.xml").exists()
    assert run("export-mjcf", "--timestep", 0.005, "--output", tmp_path / "m.xml").returncode == 0
    for value in ("0", "-1e-3", "nan", "inf", "1e-2x"):
        assert "--timestep" in refused(
            run("export-mjcf", "--timestep", value, "--output", tmp_path / "n.xml"), "export-mjcf"
        )


def test_a_plan_folder_without_its_design_needs_design(made, tmp_path):
    bare = copy(made, "plan", tmp_path)
    shutil.rmtree(bare / "simulation")
    (bare / "design.toml").unlink()
    for cmd, args in (
        ("simulate", ["--plan", bare, "--dt", 1e-3]),
        ("robustness", ["--plan", bare, "--seeds", 1, "--output", tmp_path / "study"]),
        ("show", [bare]),
    ):
        line = refused(run(cmd, *args), cmd)
        assert "has no design.toml" in line and "--design" in line, line
    assert sorted(p.name for p in bare.iterdir()) == ["spec.toml", "summary.json", "trajectory.csv"]
    save_design(PAPER_DESIGN, tmp_path / "paper.toml")
    p = run("simulate", "--plan", bare, "--dt", 1e-3, "--design", tmp_path / "paper.toml")
    assert p.returncode == 0 and p.stdout.startswith(f"design: {tmp_path / 'paper.toml'} (--design)"), (
        p.stderr
    )
    # another robot that cannot follow the plan's samples is refused at reading, naming the folder
    far = PAPER_DESIGN.replace(yO3=2.0)  # leg 3's base far above C: out of its reach
    with pytest.raises(InputError, match="leave the reach of leg 3") as exc:
        read_plan(bare, design=far)
    assert str(bare) in str(exc.value)


# ----------------------------------------------------------------------------------------------
# issue 21: a folder read back is the typed object that was written
# ----------------------------------------------------------------------------------------------
def _same(a, b, path=""):
    """Equal summaries: the same keys and values, numbers to 1e-12 relative (CSV cells read back exact)."""
    if dataclasses.is_dataclass(a):  # a typed record (PlanSummary, Crossing): its fields
        assert type(a) is type(b), (path, a, b)
        for f in dataclasses.fields(a):
            _same(getattr(a, f.name), getattr(b, f.name), f"{path}.{f.name}")
    elif isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        _same(np.asarray(a).tolist(), np.asarray(b).tolist(), path)
    elif isinstance(a, tuple) or isinstance(b, tuple):
        _same(list(a), list(b), path)
    elif isinstance(a, dict):
        assert isinstance(b, dict) and list(a) == list(b), (path, list(a), list(b))
        for k in a:
            _same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), path
        for k, (x, y) in enumerate(zip(a, b, strict=True)):
            _same(x, y, f"{path}[{k}]")
    elif isinstance(a, float) or isinstance(b, float):
        assert (a is None) == (b is None), path
        assert a is None or math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-300), (path, a, b)
    else:
        assert a == b, (path, a, b)


def _lines(fig):
    return {ln.get_gid(): (ln.get_xdata(), ln.get_ydata()) for ax in fig.axes for ln in ax.get_lines()}


@pytest.fixture(scope="module")
def plans():
    return {
        "case2": plan_motion(PAPER_DESIGN, MotionSpec(samples=301)),
        "case1 with limits": plan_motion(
            PAPER_DESIGN,
            MotionSpec(
                method=Method.POLYNOMIAL, samples=301, tau_max=(5.0, 5.0, 5.0), qd_max=(1.0, 1.0, 1.0)
            ),
        ),
        "five-bar": plan_motion(PAPER_DESIGN, FIVEBAR_SPEC),
    }


@pytest.mark.parametrize("name", ["case2", "case1 with limits", "five-bar"])
def test_a_plan_folder_reads_back_as_the_plan_written(plans, tmp_path, name):
    from decoupled_rrr.figures import plots

    plan = plans[name]
    written = write_plan(plan, tmp_path / "P")
    back = read_plan(tmp_path / "P")
    assert isinstance(back, Plan) and back.motion is None and back.design == plan.design
    assert back.spec.method is plan.spec.method and len(back.trajectory) == len(plan.trajectory)
    _same(json_ready(back.summary()), json_ready(plan.summary()))
    assert json.loads((tmp_path / "P" / "summary.json").read_text())["kind"] == "plan"
    _same(written, plan.summary())  # write_plan returns the plan's summary
    for field in (
        "tau",
        "q",
        "qd",
        "qdd",
        "lam",
        "w_b",
        "w_p",
        "sine",
        "fivebar_sine",
        "residual",
        "crossable",
    ):
        np.testing.assert_array_equal(
            getattr(back.dynamics, field), getattr(plan.dynamics, field), err_msg=field
        )
    np.testing.assert_array_equal(back.pole_coefficients, plan.pole_coefficients)
    assert [c.summary() for c in back.crossings] == [c.summary() for c in plan.crossings]
    assert len(plan.crossings) >= 2  # not vacuous: every plan here crosses
    for figure in (plots.plan_figure, plots.torque_figure, plots.phi_figure, plots.q13_figure):
        want, got = _lines(figure(plan)), _lines(figure(back))
        assert want.keys() == got.keys() and want, figure.__name__
        for gid in want:
            for w, g in zip(want[gid], got[gid], strict=True):
                np.testing.assert_array_equal(
                    np.asarray(g, dtype=float), np.asarray(w, dtype=float), err_msg=gid
                )
    assert repr(back) == repr(plan).replace(f"{plan.planning_seconds:.3g}", f"{back.planning_seconds:.3g}")
    if name == "case1 with limits":  # not vacuous: an unbounded plan with its limits broken
        assert back.unbounded and not back.summary().limits["tau_ok"]


def test_a_simulation_and_a_study_read_back_as_what_was_returned(made):
    from decoupled_rrr.figures.tracking import tracking_error_figure
    from decoupled_rrr.simulation import SimulationResult, read_simulation_folder, simulated_plan

    result, plan = made["_result"], made["_plan"]
    back = read_simulation_folder(made["simulation"])
    assert isinstance(back, SimulationResult)
    for field in ("time", "q", "phi", "C", "closure_error", "tau_applied", "phi_error", "sigma"):
        np.testing.assert_array_equal(getattr(back, field), getattr(result, field), err_msg=field)
    assert (back.peak_phi_error, back.peak_closure_error, back.tracked) == (
        result.peak_phi_error,
        result.peak_closure_error,
        result.tracked,
    )
    assert back.outcome == result.outcome and repr(back).split(";")[0] == repr(result).split(";")[0]
    want = _lines(tracking_error_figure([("run", plan, result)]))
    got = _lines(tracking_error_figure([("run", simulated_plan(made["simulation"]), back)]))
    assert want.keys() == got.keys()
    for gid in want:
        np.testing.assert_allclose(
            np.asarray(got[gid][1], float), np.asarray(want[gid][1], float), rtol=1e-12
        )
    study = made["_study"]
    again = rb.read_robustness(made["robustness"])
    assert isinstance(again, rb.RobustnessResult) and again.complete
    assert_frame_equal(again.runs, study.runs)
    _same(json_ready(again.summary), json_ready(study.summary))
    assert again.lines() == study.lines() and repr(again) == repr(study)
    with pytest.raises(InputError, match="not a robustness folder"):
        rb.read_robustness(made["plan"])


def test_no_stand_ins_and_no_statistics_in_the_command_line():
    """No SimpleNamespace stand-in in src/; the CLI neither draws nor counts (issue 21)."""
    sources = {p: p.read_text() for p in SRC.rglob("*.py")}
    assert not [p for p, text in sources.items() if "SimpleNamespace" in text]
    cli = {p.name: text for p, text in sources.items() if p.parent.name == "cli"}
    for needle in ("p_fail_upper_95", "leg3_crossed", "_mark_singular", "_torque_axis", "subplots("):
        assert not [n for n, text in cli.items() if needle in text], needle
    assert "check_designs" not in sources[SRC / "robustness" / "study.py"]
    # not vacuous: the library holds them
    assert "p_fail_upper_95" in sources[SRC / "robustness" / "results.py"]
