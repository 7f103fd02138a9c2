"""The robustness study on a robot from its file (``decoupled-rrr robustness --plan DIR`` on a
``plan --robot`` folder, issue 23 item 5): each run is simulation.robot_control's, the folder's
samples are the planner's, and bad mixes are refused in one line."""

from __future__ import annotations

import json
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
from decoupled_rrr.errors import InputError  # noqa: E402
from decoupled_rrr.formats.robot_plans import write_robot_plan  # noqa: E402
from decoupled_rrr.planning.robot_plans import plan_robot  # noqa: E402
from decoupled_rrr.planning.robot_spec import load_robot_spec  # noqa: E402
from decoupled_rrr.robots import load_robot  # noqa: E402
from decoupled_rrr.robustness.plans import check_robot_study, load_plans  # noqa: E402
from decoupled_rrr.robustness.task import robot_run_options  # noqa: E402
from decoupled_rrr.simulation.conditions import Conditions, ControllerSpec  # noqa: E402
from decoupled_rrr.simulation.robot_control import control_robot  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
EXE = shutil.which("decoupled-rrr", path=str(Path(sys.executable).parent)) or "decoupled-rrr"


def _cli(*args, timeout=600):
    return subprocess.run([EXE, *map(str, args)], capture_output=True, text=True, timeout=timeout, cwd=ROOT)


@pytest.fixture(scope="module")
def scherbot(tmp_path_factory):
    """The Scherbot's crossing plan and its folder."""
    robot = load_robot(EXAMPLES / "robots" / "scherbot.toml")
    spec = EXAMPLES / "scherbot_crossing.toml"
    plan = plan_robot(robot, load_robot_spec(spec, robot.dof))
    folder = tmp_path_factory.mktemp("robot") / "scherbot"
    write_robot_plan(robot, plan, folder, spec_file=spec)
    return robot, plan, folder


def test_the_folder_reads_back_as_the_planner_made_it(scherbot):
    # the study runs the folder's samples; between them, Hermite interpolation of each derivative
    # against the planner's own law (an independent source): errors of order h^4
    robot, plan, folder = scherbot
    (p,) = load_plans([folder])
    assert p.mode_changes == 1 and p.crossings == (0.75,) and p.design is None
    t = np.linspace(0.0, 1.5, 3001)  # between the 601 samples
    np.testing.assert_allclose(p.plan.task_motion(plan.time, 3), plan.task_motion(plan.time, 3), atol=1e-15)
    got, want = p.plan.task_motion(t, 3), plan.task_motion(t, 3)
    for k, tol in enumerate((2e-11, 3e-10, 2e-9)):
        assert np.max(np.abs(got[k] - want[k])) < tol, k
    np.testing.assert_array_equal(p.plan.tau, plan.tau)
    again = load_plans([folder])[0]
    assert again.digest == p.digest


def test_bad_mixes_are_refused_in_one_line(scherbot, case2_folder, tmp_path):
    _, _, folder = scherbot
    r = _cli("robustness", "--plan", case2_folder, "--plan", folder, "--output", tmp_path / "o")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, r.stderr
    assert str(case2_folder) in r.stderr and "not a robot plan folder" in r.stderr
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())
    with pytest.raises(InputError, match="--design does not apply"):
        load_plans([folder], design=PAPER_DESIGN)
    other = tmp_path / "other"
    shutil.copytree(folder, other)
    text = (other / "robot.toml").read_text().replace("mass = 0.5\n", "mass = 0.6\n")
    (other / "robot.toml").write_text(text)
    with pytest.raises(InputError, match="for another robot than"):
        load_plans([folder, other])
    plans = load_plans([folder])
    spec_file = tmp_path / "spec.toml"
    spec_file.write_text("seed = 1\n[conditions]\nviscous = 0.05\n")
    with pytest.raises(rb.SpecError, match=r"spec.toml: conditions.viscous does not apply .* file's"):
        check_robot_study(rb.load_spec(spec_file), plans)
    check_robot_study(rb.RobustnessSpec(seed=1, seeds=1), plans)  # the defaults apply


@pytest.mark.slow
def test_a_small_study_through_the_cli_is_robot_control_run_by_run(scherbot, tmp_path):
    # one seed, feedforward and computed torque: the table's rows are control_robot's runs on the
    # same seeds (an independent call), the feedforward fails and computed torque crosses; a rerun
    # reuses every part and prints the same lines
    robot, _, folder = scherbot
    spec = tmp_path / "spec.toml"
    spec.write_text(
        'seed = 5\nseeds = 1\n[[controllers]]\nkind = "feedforward"\n'
        '[[controllers]]\nkind = "computed_torque"\n'
    )
    out = tmp_path / "study"
    args = ("robustness", "--plan", folder, "--spec", spec, "--output", out, "--scheduler", "synchronous")
    r = _cli(*args)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith(f"robot: {folder / 'robot.toml'}\n")
    assert "scherbot / computed_torque: 1/1 succeeded" in r.stdout and "peak |P - P_plan| median" in r.stdout
    import pandas as pd

    runs = pd.read_parquet(out / "runs.parquet").set_index("controller")
    ff, ct = runs.loc["feedforward"], runs.loc["computed_torque"]
    assert not ff["success"] and ff["peak_C_error"] > 0.05  # open-loop unstable under gravity
    assert ct["success"] and ct["crossings_made"] == ct["crossings_planned"] == ct["platform_flips"] == 1
    s = json.loads((out / "summary.json").read_text())
    assert s["design"] is None and s["plans"]["scherbot"]["robot"] == str(folder / "robot.toml")
    assert s["units"]["results.scherbot.computed_torque.peak_C_error.max"] == "m"  # |P - P_plan|
    assert s["results"]["scherbot"]["computed_torque"]["peak_phi_error"]["max"] is None  # a five-bar: no phi
    assert "NaN (a 2-DOF robot has no phi)" in s["plans"]["scherbot"]["error"]
    assert "|P - P_plan| (m)" in (out / "phi_error.svg").read_text()
    (p,) = load_plans([folder])
    options = robot_run_options(ControllerSpec(kind="computed_torque"), Conditions())
    direct = control_robot(robot, p.plan, seed=rb.run_seed(5, 0), tolerance=math.inf, **options)
    assert ct["peak_C_error"] == direct.peak_task_error and ct["final_C_error"] == direct.final_task_error
    assert math.isnan(ct["peak_phi_error"]) and math.isnan(ct["final_phi_error"])  # a five-bar has no phi
    assert ct["peak_tau"] == np.nanmax(np.abs(direct.tau)) <= 2.0
    again = _cli(*args)
    assert again.returncode == 0 and again.stdout.splitlines()[:3] == r.stdout.splitlines()[:3]
    assert json.loads((out / "summary.json").read_text())["parts"]["reused"] == 2
