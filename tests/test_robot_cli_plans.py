"""Robot plans on the command line (issue 23): ``objective = "time"`` through ``plan --robot`` (the
time-optimal planner into the robot plan folder) and ``show DIR`` of a robot plan folder.

The folder's duration is ``plan_time_optimal``'s on the same task, its efforts are the planner's at
the same instants (two evaluations of the law: the planner's s(t) on its polyline, the folder's
sigma(t) on the spec's path) and within the limits; the crossing's finite efforts agree with the
planner's (T3) limit (the model's l'Hopital limit against central differences of the numerators).
"""

from __future__ import annotations

import csv
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from legend_check import legends_over_data

from decoupled_rrr.planning.robot_plans import plan_robot
from decoupled_rrr.planning.robot_spec import load_robot_spec
from decoupled_rrr.planning.time_optimal import plan_time_optimal
from decoupled_rrr.robots import load_robot

ROOT = Path(__file__).resolve().parents[1]
EXE = shutil.which("decoupled-rrr", path=str(Path(sys.executable).parent)) or "decoupled-rrr"
SCHERBOT = ROOT / "examples" / "robots" / "scherbot.toml"
TIME_SPEC = ROOT / "examples" / "scherbot_crossing_time.toml"
LIMIT_TOL = 1 + 1e-9  # the planners' rounding on a limit held as an equality (RobotPlan.within_limits)


def run(*args, timeout=300):
    return subprocess.run([EXE, *map(str, args)], capture_output=True, text=True, timeout=timeout)


def read_csv(path) -> tuple[list[str], np.ndarray]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


@pytest.fixture(scope="module")
def time_folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("time") / "plan"
    p = run("plan", "--robot", SCHERBOT, "--spec", TIME_SPEC, "--output", out)
    assert p.returncode == 0, p.stderr
    assert "scherbot, time, 0.581561 s: 1 crossing(s): loop P" in p.stdout
    return out


@pytest.fixture(scope="module")
def reference(scherbot):
    """plan_time_optimal on the example's task: its segment, the file's 2 N m, 800 intervals."""
    return plan_time_optimal(scherbot, [[0.05, 0.09], [0.07, 0.02]], intervals=800, samples=501)


def write_spec(tmp_path, body: str) -> Path:
    p = tmp_path / "spec.toml"
    p.write_text(f'robot = "{SCHERBOT}"\n{body}')
    return p


# --- objective = "time" ------------------------------------------------------------------------------
def test_the_time_plan_folder_has_the_time_optimal_duration(time_folder, reference):
    s = json.loads((time_folder / "summary.json").read_text())
    assert (s["kind"], s["method"], s["objective"]) == ("robot plan", "time", "time")
    assert s["duration"] == pytest.approx(reference.duration, rel=1e-12)
    assert 0.5 < s["duration"] < 0.7  # 0.5816 s, not the spec's placeholder
    cols, rows = read_csv(time_folder / "trajectory.csv")
    t = rows[:, cols.index("time_s")]
    assert t[0] == 0 and t[-1] == pytest.approx(reference.duration, rel=1e-12)
    assert {p.name for p in time_folder.iterdir()} == {
        "trajectory.csv",
        "summary.json",
        "robot.toml",
        "spec.toml",
    }


def test_the_time_plans_efforts_are_the_planners_and_within_the_limits(time_folder, reference):
    s = json.loads((time_folder / "summary.json").read_text())
    cols, rows = read_csv(time_folder / "trajectory.csv")
    tau = rows[:, [cols.index("tau1_Nm"), cols.index("tau2_Nm")]]
    assert np.all(np.abs(tau) <= 2.0 * LIMIT_TOL)
    assert np.abs(tau).max() > 1.99  # not vacuous: the shortest motion uses the limit
    assert s["within_limits"] and s["effort_limit"] == [2.0, 2.0]
    assert np.all(np.array(s["peak_effort"]) <= 2.0 * LIMIT_TOL)
    np.testing.assert_allclose(s["peak_effort"], reference.tau_peak, rtol=1e-9)
    # the uniform instants the folder shares with the planner's own grid: the same efforts
    t = rows[:, 0]
    k = np.searchsorted(reference.t, t)
    common = (k < len(reference.t)) & (np.abs(reference.t[np.minimum(k, len(reference.t) - 1)] - t) < 1e-15)
    assert common.sum() >= 490
    np.testing.assert_allclose(tau[common], reference.tau[k[common]], rtol=0, atol=1e-9)
    x = rows[:, [cols.index("x_m"), cols.index("y_m")]]
    np.testing.assert_allclose(x[common], reference.x[k[common]], rtol=0, atol=1e-12)


def test_the_time_plans_crossing_is_recorded_with_its_finite_limit(time_folder, reference):
    (c,) = json.loads((time_folder / "summary.json").read_text())["crossings"]
    (ref,) = reference.crossings
    assert c["kind"] == "loop P" and (c["assembly_before"], c["assembly_after"]) == ("down", "up")
    assert c["time"] == pytest.approx(ref.t, rel=1e-12)
    np.testing.assert_allclose(c["x"], ref.x, rtol=0, atol=1e-12)
    assert c["speed"] * np.hypot(0.02, 0.07) == pytest.approx(ref.s_d, rel=1e-9)  # sigma_d L = s_d
    assert abs(c["relative_residual"]) < 1e-8  # t_s^T w = 0, recomputed from the folder's law
    np.testing.assert_allclose(c["tau"], ref.tau, rtol=0, atol=1e-6)  # model's limit vs (T3)
    cols, rows = read_csv(time_folder / "trajectory.csv")
    at = int(np.argmin(np.abs(rows[:, 0] - c["time"])))
    assert rows[at, 0] == c["time"] and rows[at, cols.index("crossable")] == 1


def test_plan_robot_takes_the_objective_from_the_spec(scherbot, reference):
    plan = plan_robot(scherbot, load_robot_spec(TIME_SPEC, scherbot.dof))
    assert plan.method == "time" and plan.spec.duration == pytest.approx(reference.duration, rel=1e-12)
    assert plan.within_limits and plan.speed_limit is not None


def test_a_speed_limit_in_the_spec_holds_and_lengthens_the_motion(tmp_path, scherbot):
    body = (
        'objective = "time"\nsamples = 301\n[path]\nkind = "segment"\nstart = [0.05, 0.09]\n'
        "end = [0.07, 0.02]\n[time]\nintervals = 200\n"
    )
    free = plan_robot(scherbot, load_robot_spec(write_spec(tmp_path, body), 2))
    assert free.speed_peak.max() > 4.0  # so a 3 rad/s limit binds
    capped = plan_robot(
        scherbot, load_robot_spec(write_spec(tmp_path, body + "[limits]\nspeed = [3.0, 3.0]\n"), 2)
    )
    assert np.all(capped.speed_peak <= 3.0 * LIMIT_TOL) and capped.within_limits
    assert np.abs(capped.qd_a).max() <= 3.0 * LIMIT_TOL
    assert capped.spec.duration > free.spec.duration * 1.05
    ref = plan_time_optimal(scherbot, [[0.05, 0.09], [0.07, 0.02]], intervals=200, speed_limit=3.0)
    assert capped.spec.duration == pytest.approx(ref.duration, rel=1e-12)


@pytest.mark.parametrize(
    "top, tables, words",
    [
        ('objective = "time"\nduration = 1.0\n', "", ["duration", "objective = 'time'"]),
        ('objective = "time"\nmethod = "optimal"\n', "", ["method", "objective = 'time'"]),
        ('objective = "time"\n', "[optimal]\nnorm = 8\n", ["optimal", "objective = 'time'"]),
        ("duration = 1.0\n", "[time]\nintervals = 100\n", ["time", "objective = 'time' only"]),
        ('objective = "fastest"\n', "", ["objective", "fastest"]),
        ('objective = "time"\n', "[time]\nintervals = 2\n", ["time.intervals"]),
        ('objective = "time"\n', "[limits]\nspeed = [3.0, -1.0]\n", ["limits.speed", "positive"]),
    ],
)
def test_bad_time_specs_are_refused_in_one_line(tmp_path, top, tables, words):
    path = '[path]\nkind = "segment"\nstart = [0.05, 0.09]\nend = [0.07, 0.02]\n'
    spec = write_spec(tmp_path, top + path + tables)
    p = run("plan", "--spec", spec, "--output", tmp_path / "out")
    assert p.returncode == 2, (p.stdout, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and str(spec) in lines[0], p.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert not (tmp_path / "out").exists()


def test_a_circle_is_refused_for_the_time_objective(tmp_path):
    spec = write_spec(
        tmp_path,
        'objective = "time"\n[path]\nkind = "circle"\ncenter = [0.06, 0.09]\nradius = 0.01\narc_deg = 90\n',
    )
    p = run("plan", "--spec", spec, "--output", tmp_path / "out")
    assert p.returncode == 2 and "path.kind" in p.stderr and "polyline" in p.stderr, p.stderr


# --- show DIR of a robot plan folder -------------------------------------------------------------------
def check_figure_draws_the_folder(folder):
    """The figure's lines are the CSV's columns, its limits the summary's, its crossing marks at the
    summary's instants (one per panel)."""
    from decoupled_rrr.figures.robot_plan import robot_plan_figure
    from decoupled_rrr.figures.style import find_line, find_lines
    from decoupled_rrr.formats.robot_plans import read_robot_plan

    s = json.loads((folder / "summary.json").read_text())
    cols, rows = read_csv(folder / "trajectory.csv")
    plan = read_robot_plan(folder)
    fig = robot_plan_figure(plan)
    t = rows[:, cols.index("time_s")]
    tasks = [c for c in cols[1:] if c.rsplit("_", 1)[0] in ("x", "y", "phi")]
    efforts = [c for c in cols if c.startswith("tau")]
    assert len(tasks) == len(efforts) == len(s["peak_effort"])
    for c in tasks:
        line = find_line(fig, c.rsplit("_", 1)[0])
        np.testing.assert_array_equal(line.get_xdata(), t)
        np.testing.assert_array_equal(line.get_ydata(), rows[:, cols.index(c)])
    for i, c in enumerate(efforts, 1):
        line = find_line(fig, f"tau{i}")
        np.testing.assert_array_equal(line.get_xdata(), t)
        np.testing.assert_array_equal(line.get_ydata(), rows[:, cols.index(c)])
        limit = s["effort_limit"][i - 1]
        levels = sorted(ln.get_ydata()[0] for ln in find_lines(fig, f"limit{i}"))
        assert levels == ([] if limit is None else [-limit, limit])
    marks = find_lines(fig, "crossing")
    panels = len(fig.axes)
    assert len(marks) == panels * len(s["crossings"]) and len(s["crossings"]) >= 1
    for k, c in enumerate(s["crossings"]):
        assert [ln.get_xdata()[0] for ln in marks[k :: len(s["crossings"])]] == [c["time"]] * panels
    texts = [x.get_text() for ax in fig.axes for x in ax.texts if x.get_gid() == "crossing label"]
    assert [x.split(" (")[0] for x in texts] == [c["kind"] for c in s["crossings"]]
    assert legends_over_data(fig) == []  # issue 26
    return fig


def test_the_robot_plan_figure_draws_the_time_plan_folder(time_folder):
    fig = check_figure_draws_the_folder(time_folder)
    assert len(fig.axes) == 3  # x and y (m), tau1, tau2


def test_the_robot_plan_figure_draws_a_3dof_crossing_plan(tmp_path):
    from decoupled_rrr.formats.robot_plans import write_robot_plan

    robot = load_robot(ROOT / "examples" / "robots" / "symmetric_3rrr.toml")
    spec = ROOT / "examples" / "symmetric_3rrr_crossing.toml"
    plan = plan_robot(robot, load_robot_spec(spec, robot.dof))
    write_robot_plan(robot, plan, tmp_path / "plan", spec_file=spec)
    fig = check_figure_draws_the_folder(tmp_path / "plan")
    assert len(fig.axes) == 5  # x, y (m); phi (rad); tau1..tau3


def test_show_draws_a_robot_plan_folder(time_folder, tmp_path):
    p = run("show", time_folder)
    assert p.returncode == 0, p.stderr
    png = time_folder / "plan.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and f"wrote {png}" in p.stdout
    png.unlink()  # the folder stays a plan folder for the other tests
    svg = tmp_path / "robot.svg"
    p = run("show", time_folder, "--output", svg)
    assert p.returncode == 0 and "<svg" in svg.read_text()[:400] and 'id="tau1' in svg.read_text()
    p = run("show", time_folder, "--design", ROOT / "examples" / "robots" / "scherbot.toml")
    assert p.returncode == 2 and "--design does not apply" in p.stderr and len(p.stderr.splitlines()) == 1


def test_a_broken_robot_plan_folder_is_refused_in_one_line(time_folder, tmp_path):
    broken = tmp_path / "broken"
    shutil.copytree(time_folder, broken)
    s = json.loads((broken / "summary.json").read_text())
    del s["crossings"]
    (broken / "summary.json").write_text(json.dumps(s))
    p = run("show", broken)
    assert p.returncode == 2 and "crossings" in p.stderr and "summary.json" in p.stderr, p.stderr
