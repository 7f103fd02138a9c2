"""A robot plan folder reads back as the ``RobotPlan`` written (issue 21): the same type
``plan_robot`` returns, equal to it at the samples and, through the law kept in summary.json, at
any instant (the task motion and the efforts of the folder's robot, bit for bit); a folder whose
law is missing (an older folder) or corrupt is refused in one line naming the file and the key.

Plans: the Scherbot's ``crossing`` and ``polynomial`` (efforts unbounded at the crossing) and a
short time-optimal one (scipy's ``PPoly`` law), the symmetric 3-RRR's crossing, and the paper's
robot from its file with the angle on its own law (two laws).
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from decoupled_rrr.errors import InputError
from decoupled_rrr.figures.robot_plan import robot_plan_figure
from decoupled_rrr.figures.style import find_line, find_lines
from decoupled_rrr.formats.robot_plans import read_robot_plan, write_robot_plan
from decoupled_rrr.io.json_io import json_ready
from decoupled_rrr.planning.robot_plans import plan_robot
from decoupled_rrr.planning.robot_result import RobotPlan
from decoupled_rrr.planning.robot_spec import load_robot_spec
from decoupled_rrr.robots import load_robot

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
ROBOTS = EXAMPLES / "robots"

SPECS = {
    "scherbot crossing": ("scherbot.toml", (EXAMPLES / "scherbot_crossing.toml").read_text()),
    "scherbot polynomial": (
        "scherbot.toml",
        'method = "polynomial"\nduration = 1.5\nsamples = 301\n'
        '[path]\nkind = "segment"\nstart = [0.06, 0.07]\nend = [0.06, 0.03]\n',
    ),
    "scherbot time": (
        "scherbot.toml",
        'objective = "time"\nsamples = 201\n[path]\nkind = "segment"\nstart = [0.06, 0.08]\n'
        "end = [0.06, 0.02]\n[time]\nintervals = 40\n",
    ),
    "symmetric 3-RRR crossing": (
        "symmetric_3rrr.toml",
        (EXAMPLES / "symmetric_3rrr_crossing.toml").read_text(),
    ),
    "paper robot, two laws": (
        "decoupled_3rrr.toml",
        (EXAMPLES / "decoupled_3rrr_fivebar_crossing.toml")
        .read_text()
        .replace("samples = 2001", "samples = 401"),
    ),
}
ARRAYS = (
    "time",
    "x",
    "xd",
    "xdd",
    "q_a",
    "qd_a",
    "qdd_a",
    "tau",
    "peak_effort",
    "peak_times",
    "effort_limit",
)


@pytest.fixture(scope="module")
def written(tmp_path_factory) -> dict:
    """{name: (robot, the plan in memory, its folder)}: each spec planned and written."""
    out = {}
    for name, (robot_file, text) in SPECS.items():
        root = tmp_path_factory.mktemp(name.replace(" ", "_").replace(",", ""))
        spec_file = root / "spec.toml"
        # the spec names its robot relative to itself (examples/robots/...): point it at the file
        text = "\n".join(ln for ln in text.splitlines() if not ln.startswith("robot ="))
        spec_file.write_text(f'robot = "{ROBOTS / robot_file}"\n{text}\n')
        robot = load_robot(ROBOTS / robot_file)
        plan = plan_robot(robot, load_robot_spec(spec_file, robot.dof))
        write_robot_plan(robot, plan, root / "plan", spec_file=spec_file)
        out[name] = (robot, plan, root / "plan")
    return out


@pytest.fixture(scope="module")
def read_back(written) -> dict:
    return {name: read_robot_plan(folder) for name, (_, _, folder) in written.items()}


def test_the_plans_cover_every_law_form(written):
    """Not vacuous: a PPoly law (time), two laws, an unbounded plan and a 3-DOF robot are among them."""
    plans = {n: p for n, (_, p, _) in written.items()}
    assert type(plans["scherbot time"].law.poly).__name__ == "PPoly"
    assert plans["paper robot, two laws"].angle_law is not None
    assert plans["scherbot polynomial"].unbounded and not np.isfinite(plans["scherbot polynomial"].tau).all()
    assert plans["symmetric 3-RRR crossing"].tau.shape[1] == 3
    assert all(len(p.crossings) >= 1 for p in plans.values())


@pytest.mark.parametrize("name", list(SPECS))
def test_a_folder_reads_back_as_the_plan_written(name, written, read_back):
    _, plan, _ = written[name]
    back = read_back[name]
    assert type(back) is RobotPlan
    for field in ARRAYS:
        np.testing.assert_array_equal(getattr(back, field), getattr(plan, field), err_msg=field)
    np.testing.assert_array_equal(back.xddd, plan.xddd)
    assert len(back.crossings) == len(plan.crossings)
    for a, b in zip(back.crossings, plan.crossings, strict=True):
        np.testing.assert_array_equal(a.tau, b.tau)
        np.testing.assert_array_equal(a.t_s, b.t_s)
        assert (a.time, a.sigma, a.loops, a.residual, a.assembly_after) == (
            b.time,
            b.sigma,
            b.loops,
            b.residual,
            b.assembly_after,
        )
    assert (back.method, back.duration, back.within_limits, back.mode_changes) == (
        plan.method,
        plan.duration,
        plan.within_limits,
        plan.mode_changes,
    )
    assert (back.task_names, back.task_units, back.effort_units) == (
        plan.task_names,
        plan.task_units,
        plan.effort_units,
    )
    # the summary written again from the plan read back is the one written
    assert json.loads(json.dumps(json_ready(back.summary()))) == json.loads(
        json.dumps(json_ready(plan.summary()))
    )


@pytest.mark.parametrize("name", list(SPECS))
def test_the_plan_read_back_moves_and_pushes_as_the_planners_between_samples(name, written, read_back):
    """At seeded off-grid instants: the task motion to the jerk, and the efforts of the folder's
    own robot.toml along it, equal the in-memory plan's and robot's exactly."""
    robot, plan, folder = written[name]
    back = read_back[name]
    rng = np.random.default_rng(21)
    t = np.sort(rng.uniform(0.0, plan.duration, 40))
    assert not np.isin(t, plan.time).any()  # off the samples
    X, Y = plan.task_motion(t, 3), back.task_motion(t, 3)
    np.testing.assert_array_equal(Y, X)
    ours = robot.inverse_dynamics(X[0], X[1], X[2], xddd=X[3]).tau
    theirs = load_robot(folder / "robot.toml").inverse_dynamics(Y[0], Y[1], Y[2], xddd=Y[3]).tau
    assert np.isfinite(ours).all()
    np.testing.assert_array_equal(theirs, ours)


def test_the_figure_takes_the_plan_in_memory_and_read_back_alike(written, read_back):
    _, plan, _ = written["symmetric 3-RRR crossing"]
    figs = [robot_plan_figure(p) for p in (plan, read_back["symmetric 3-RRR crossing"])]
    for gid in ("x", "y", "phi", "tau1", "tau2", "tau3"):
        a, b = (find_line(f, gid) for f in figs)
        np.testing.assert_array_equal(a.get_ydata(), b.get_ydata())
    assert [ln.get_xdata()[0] for ln in find_lines(figs[0], "crossing")] == [
        ln.get_xdata()[0] for ln in find_lines(figs[1], "crossing")
    ]
    assert figs[0].axes[0].get_title() == figs[1].axes[0].get_title()


# --- refused: one line naming the file and the key ----------------------------------------------------
def _broken(folder: Path, tmp_path: Path, change) -> Path:
    out = tmp_path / "broken"
    shutil.copytree(folder, out)
    s = json.loads((out / "summary.json").read_text())
    change(s)
    (out / "summary.json").write_text(json.dumps(s))
    return out


def _drop(*keys):
    return lambda s: [s.pop(k) for k in keys]


def _scale_coefficient(s):
    s["law_coefficients"][-2][1] *= 1 + 1e-6  # a linear term of the second piece


BROKEN = {
    "older folder": ("scherbot crossing", _drop("law_form", "law_coefficients"), "'law_form'"),
    "no coefficients": ("scherbot crossing", _drop("law_coefficients"), "'law_coefficients'"),
    "unknown form": ("scherbot crossing", lambda s: s.update(law_form="spline"), "law_form must be one of"),
    "a piece short": (
        "scherbot crossing",
        lambda s: [row.pop() for row in s["law_coefficients"]],
        "law_coefficients must be rows of",
    ),
    "a null coefficient": (
        "scherbot time",
        lambda s: s["law_coefficients"][0].__setitem__(0, None),
        "law_coefficients must be finite",
    ),
    "a coefficient changed": ("scherbot crossing", _scale_coefficient, "law_coefficients (with knots"),
    "knots backwards": ("scherbot crossing", lambda s: s["knots"].reverse(), "knots must be two or more"),
    "no angle law": ("paper robot, two laws", _drop("angle_law_coefficients"), "'angle_law_coefficients'"),
    "a crossing's t_s missing": (
        "scherbot crossing",
        lambda s: s["crossings"][0].pop("t_s"),
        "crossings[0]: missing key 't_s'",
    ),
}


@pytest.mark.parametrize("case", list(BROKEN))
def test_a_folder_with_its_law_missing_or_corrupt_is_refused_naming_the_file_and_key(case, written, tmp_path):
    name, change, words = BROKEN[case]
    folder = _broken(written[name][2], tmp_path, change)
    with pytest.raises(InputError) as err:
        read_robot_plan(folder)
    message = str(err.value)
    assert len(message.splitlines()) == 1, message
    assert f"{folder / 'summary.json'}:" in message and words in message, message


def test_a_folder_without_its_spec_is_refused(written, tmp_path):
    out = tmp_path / "nospec"
    shutil.copytree(written["scherbot crossing"][2], out)
    (out / "spec.toml").unlink()
    with pytest.raises(InputError, match="missing spec.toml"):
        read_robot_plan(out)


def test_show_refuses_an_older_folder_in_one_line(written, tmp_path):
    folder = _broken(written["scherbot crossing"][2], tmp_path, _drop("law_form", "law_coefficients"))
    exe = Path(sys.executable).parent / "decoupled-rrr"
    p = subprocess.run([str(exe), "show", str(folder)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert "summary.json" in p.stderr and "law_form" in p.stderr and "plan it again" in p.stderr
    assert not (folder / "plan.png").exists()


def test_a_sample_changed_in_the_trajectory_is_refused_naming_it(written, tmp_path):
    out = tmp_path / "edited"
    shutil.copytree(written["symmetric 3-RRR crossing"][2], out)
    lines = (out / "trajectory.csv").read_text().splitlines()
    cells = lines[200].split(",")
    cells[3] = repr(float(cells[3]) * (1 + 1e-6))  # phi_rad of one sample
    lines[200] = ",".join(cells)
    (out / "trajectory.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError) as err:
        read_robot_plan(out)
    assert "trajectory.csv's phi at t = " in str(err.value) and "law_coefficients" in str(err.value)


def test_simulate_robot_follows_the_plan_read_back(written, tmp_path):
    """``simulate --robot FILE --plan DIR`` takes the folder as its RobotPlan: on a Scherbot plan
    that stays on one side of the singularity (``simulate`` has no jerk for a crossing's limit), with
    the joint PD, the run equals the one from the folder's trajectory.csv given as a CSV byte for byte
    and tracks P within 1e-4 m; a plan of a 3-DOF robot is refused for the Scherbot in one line
    naming the folder."""
    pytest.importorskip("mujoco")
    exe = str(Path(sys.executable).parent / "decoupled-rrr")
    spec = tmp_path / "spec.toml"
    spec.write_text(
        'duration = 0.5\nsamples = 101\n[path]\nkind = "segment"\nstart = [0.06, 0.07]\nend = [0.06, 0.05]\n'
    )
    robot = load_robot(ROBOTS / "scherbot.toml")
    plan = plan_robot(robot, load_robot_spec(spec, robot.dof))
    assert not plan.crossings  # y > 0.0408 m throughout: no singularity on the way
    folder = tmp_path / "plan"
    write_robot_plan(robot, plan, folder, spec_file=spec)
    common = [
        exe,
        "simulate",
        "--robot",
        str(ROBOTS / "scherbot.toml"),
        "--feedback",
        "200,5",
        "--dt",
        "1e-3",
    ]
    for source, out in (
        (["--plan", str(folder)], "a"),
        (["--trajectory", str(folder / "trajectory.csv")], "b"),
    ):
        p = subprocess.run(
            [*common, *source, "--output", str(tmp_path / out)], capture_output=True, text=True, timeout=300
        )
        assert p.returncode == 0, p.stderr
    assert (tmp_path / "a" / "simulation.csv").read_bytes() == (
        tmp_path / "b" / "simulation.csv"
    ).read_bytes()
    s = json.loads((tmp_path / "a" / "summary.json").read_text())["simulation"]
    assert s["tracked"] is True and s["peak_position_error"] < 1e-4 and s["steps"] == 500
    other = written["symmetric 3-RRR crossing"][2]
    p = subprocess.run(
        [*common, "--plan", str(other), "--output", str(tmp_path / "no")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert str(other) in p.stderr and "symmetric_3rrr" in p.stderr and "cannot follow" in p.stderr
    assert not (tmp_path / "no").exists()
