"""A robot study's own conditions (``[conditions] task_sensors`` and ``crossing_ratio``), its error
columns (the task point's |P - P_plan| in ``*_C_error``, m; a 3-DOF robot's |phi - phi_plan| in
``*_phi_error``, rad) and its joint PD: refusals in one line naming the key and the file, and runs
of a study that are control_robot's with the same options."""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")
pytest.importorskip("dask")

from decoupled_rrr import robustness as rb  # noqa: E402
from decoupled_rrr.design import PAPER_DESIGN  # noqa: E402
from decoupled_rrr.formats.robot_plans import write_robot_plan  # noqa: E402
from decoupled_rrr.planning.robot_plans import plan_robot  # noqa: E402
from decoupled_rrr.planning.robot_spec import load_robot_spec  # noqa: E402
from decoupled_rrr.robots import load_robot  # noqa: E402
from decoupled_rrr.robustness.plans import check_robot_study, load_plans  # noqa: E402
from decoupled_rrr.robustness.spec import RobotConditions, check_study  # noqa: E402
from decoupled_rrr.robustness.task import _phi_errors, robot_run_options  # noqa: E402
from decoupled_rrr.simulation.conditions import Conditions, ControllerSpec  # noqa: E402
from decoupled_rrr.simulation.robot_control import (  # noqa: E402
    RobotControllerKind,
    RobotControlResult,
    control_robot,
)

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
EXE = shutil.which("decoupled-rrr", path=str(Path(sys.executable).parent)) or "decoupled-rrr"


@pytest.fixture(scope="module")
def scherbot(tmp_path_factory):
    """The Scherbot's crossing plan folder (a 2-DOF robot)."""
    robot = load_robot(EXAMPLES / "robots" / "scherbot.toml")
    spec = EXAMPLES / "scherbot_crossing.toml"
    folder = tmp_path_factory.mktemp("robot") / "scherbot"
    write_robot_plan(robot, plan_robot(robot, load_robot_spec(spec, robot.dof)), folder, spec_file=spec)
    return robot, folder


def _spec(tmp_path, conditions: str):
    f = tmp_path / "spec.toml"
    f.write_text(f"seed = 1\nseeds = 1\n[conditions]\n{conditions}\n")
    return f


@pytest.mark.parametrize(
    "conditions, message",
    [
        ('task_sensors = ["psi"]', "conditions.task_sensors must name task coordinates among"),
        ('task_sensors = "phi"', "conditions.task_sensors must be a list of task coordinates"),
        ('task_sensors = ["x", "x"]', "conditions.task_sensors names a task coordinate twice"),
        ("crossing_ratio = 0.0", "conditions.crossing_ratio must be > 0, got 0"),
        ("crossing_ratio = 1.5", "conditions.crossing_ratio must be <= 1, got 1.5"),
    ],
)
def test_a_bad_robot_condition_is_refused_naming_its_key_and_file(tmp_path, conditions, message):
    f = _spec(tmp_path, conditions)
    with pytest.raises(rb.SpecError) as exc:
        rb.load_spec(f)
    assert str(exc.value).startswith(f"{f}: {message}") and "\n" not in str(exc.value)


def test_the_robot_conditions_are_read_and_reach_control_robot(tmp_path):
    spec = rb.load_spec(_spec(tmp_path, 'task_sensors = ["phi", "x"]\ncrossing_ratio = 0.03'))
    assert spec.robot == RobotConditions(task_sensors=("phi", "x"), crossing_ratio=0.03)
    options = robot_run_options(ControllerSpec(kind="computed_torque"), spec.conditions, spec.robot)
    assert options["task_sensors"] == (2, 0) and options["crossing_ratio"] == 0.03  # indices of x, y, phi
    default = robot_run_options(ControllerSpec(kind="computed_torque"), Conditions())
    assert default["task_sensors"] == () and default["crossing_ratio"] == 0.1  # control_robot's defaults
    # the study's digest changes with them, and not for a spec that leaves them out
    assert spec.normalised()["robot"] == {"task_sensors": ["phi", "x"], "crossing_ratio": 0.03}
    assert "robot" not in rb.RobustnessSpec(seed=1).normalised()


def test_phi_on_a_five_bar_and_robot_conditions_on_the_paper_robot_are_refused(scherbot, tmp_path):
    _, folder = scherbot
    plans = load_plans([folder])
    f = _spec(tmp_path, 'task_sensors = ["phi"]')
    with pytest.raises(rb.SpecError) as exc:
        check_robot_study(rb.load_spec(f), plans)
    assert str(exc.value) == (
        f"{f}: conditions.task_sensors names 'phi', not a task coordinate of the robot of plan scherbot "
        "(its task coordinates: ['x', 'y'])"
    )
    check_robot_study(rb.load_spec(_spec(tmp_path, 'task_sensors = ["x", "y"]')), plans)
    check_robot_study(rb.load_spec(_spec(tmp_path, 'sensors = ["actuators"]')), plans)  # what it has
    with pytest.raises(rb.SpecError, match=r"conditions.sensors does not apply .* conditions.task_sensors"):
        check_robot_study(rb.load_spec(_spec(tmp_path, 'sensors = ["actuators", "point"]')), plans)
    paper = _spec(tmp_path, "crossing_ratio = 0.05")
    with pytest.raises(
        rb.SpecError, match=f"^{paper}: conditions.crossing_ratio applies to a robot from its"
    ):
        check_study(rb.load_spec(paper), (), PAPER_DESIGN)


def test_a_refused_robot_condition_exits_2_in_one_line_before_any_run(scherbot, tmp_path):
    _, folder = scherbot
    f = _spec(tmp_path, 'task_sensors = ["phi"]')
    out = tmp_path / "study"
    r = subprocess.run(
        [EXE, "robustness", "--plan", str(folder), "--spec", str(f), "--output", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
    )
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, r.stderr
    assert f"{f}: conditions.task_sensors names 'phi'" in r.stderr
    assert not (out / "runs.parquet").exists()


def _run(x, x_planned, *, peak=0.0):
    k = len(x)
    return RobotControlResult(
        RobotControllerKind.COMPUTED_TORQUE,
        np.arange(k) * 1e-3,
        np.asarray(x, float),
        np.asarray(x_planned, float),
        np.zeros_like(np.asarray(x, float)),
        True,
        peak,
        np.zeros(np.shape(x)[1]),
        "",
        0,
    )


def test_the_phi_columns_hold_the_task_angle_wrapped_and_nan_on_a_five_bar():
    # phi made near +pi, planned near -pi: 0.02 rad apart, not 2 pi - 0.02
    made = [[0.0, 0.0, math.pi - 0.01], [0.0, 0.0, 0.5], [0.0, 0.0, 0.25]]
    plan = [[0.0, 0.0, -math.pi + 0.01], [0.0, 0.0, 0.2], [0.0, 0.0, 0.2]]
    peak, final = _phi_errors(_run(made, plan), stopped=False)
    assert peak == pytest.approx(0.3, abs=1e-12) and final == pytest.approx(0.05, abs=1e-12)
    assert _phi_errors(_run([[0.0, 0.0, 0.1]], [[0.0, 0.0, 0.3]]), stopped=False)[0] == pytest.approx(0.2)
    assert _phi_errors(_run(made, plan), stopped=True) == (math.inf, math.inf)  # as P's: stopped early
    five_bar = _phi_errors(_run([[0.06, 0.04]], [[0.06, 0.05]]), stopped=False)
    assert all(math.isnan(v) for v in five_bar)


def test_lqr_is_refused_for_a_robot_naming_the_controller(scherbot, tmp_path):
    _, folder = scherbot
    f = tmp_path / "spec.toml"
    f.write_text('seed = 1\nseeds = 1\n[[controllers]]\nkind = "joint_pd"\n[[controllers]]\nkind = "lqr"\n')
    with pytest.raises(rb.SpecError) as exc:
        check_robot_study(rb.load_spec(f), load_plans([folder]))
    assert str(exc.value) == (
        f"{f}: controllers[1].kind = 'lqr' is not a controller of robots from files (one of "
        "['computed_torque', 'feedforward', 'joint_pd'])"
    )


@pytest.mark.slow
def test_a_study_with_joint_pd_and_a_point_sensor_is_control_robot_run_by_run(scherbot, tmp_path):
    # one seed at 500 Hz: the study's joint PD with its spec's gains and computed torque with a sensor
    # on P and its own crossing ratio; each row is control_robot called directly with those options (written
    # out here, not through robot_run_options)
    robot, folder = scherbot
    spec = tmp_path / "spec.toml"
    spec.write_text(
        'seed = 7\nseeds = 1\n[conditions]\ntask_sensors = ["x", "y"]\ncrossing_ratio = 0.05\n'
        "rate_hz = 500.0\ntimestep = 5e-4\n"  # half the periods of the default 1 kHz: a cheaper run'
        '[[controllers]]\nkind = "joint_pd"\nkp = 150.0\nkd = 4.0\n'
        '[[controllers]]\nkind = "computed_torque"\n'
    )
    result = rb.run_robustness(rb.load_spec(spec), [folder], tmp_path / "study", scheduler="synchronous")
    runs = result.runs.set_index("controller")
    (p,) = load_plans([folder])
    seed = rb.run_seed(7, 0)
    pd_run = control_robot(
        robot,
        p.plan,
        controller="joint_pd",
        seed=seed,
        tolerance=math.inf,
        kp=150.0,
        kd=4.0,
        task_sensors=(0, 1),
        crossing_ratio=0.05,
        rate_hz=500.0,
        timestep=5e-4,
    )
    ct_run = control_robot(
        robot,
        p.plan,
        controller="computed_torque",
        seed=seed,
        tolerance=math.inf,
        task_sensors=(0, 1),
        crossing_ratio=0.05,
        rate_hz=500.0,
        timestep=5e-4,
    )
    for name, direct in (("joint_pd", pd_run), ("computed_torque", ct_run)):
        row = runs.loc[name]
        assert row["peak_C_error"] == direct.peak_task_error, name
        assert row["final_C_error"] == direct.final_task_error, name
        assert row["platform_flips"] == direct.mode_flips and math.isnan(row["peak_phi_error"]), name
        assert row["peak_tau"] == np.nanmax(np.abs(direct.tau)) <= 2.0, name
    assert runs.loc["computed_torque", "success"]  # it crosses with the sensor on P
    s = result.summary
    assert s["conditions"]["task_sensors"] == ["x", "y"] and s["conditions"]["crossing_ratio"] == 0.05
    assert s["conditions"]["sensors"] == ["actuators"] and "viscous" not in s["conditions"]  # its file's
