"""Trust, round two (issue 20) on the commands and folder kinds that came after it: robot files'
plans, the envelope (``robustness --vary``), the exporters, the LQR controller, ``--calibrate``.
Each test is a reproduction of the issue's items that failed when re-run on them (the audit of
issue 20): the exit code, one line naming the key and the file, nothing changed that is not the
command's own.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from test_trust_cli import ROOT, cli, one_line

from decoupled_rrr.planning.robot_plans import plan_robot
from decoupled_rrr.planning.robot_spec import load_robot_spec
from decoupled_rrr.robots import load_robot

EXAMPLES = ROOT / "examples"
ROBOT_FILES = {
    "symmetric_3rrr_crossing.toml": "symmetric_3rrr.toml",
    "scherbot_crossing.toml": "scherbot.toml",
}


# ---- 3. peaks and [limits] of a robot file's plan are of the continuous motion ------------------
def _robot_spec(tmp_path, example: str, samples: int, limits: str = "") -> str:
    text = (EXAMPLES / example).read_text()
    text = text.replace('robot = "robots/', f'robot = "{EXAMPLES}/robots/')
    lines = [ln for ln in text.splitlines() if not ln.startswith("samples")]
    path = tmp_path / f"{samples}.toml"
    path.write_text(f"samples = {samples}\n" + "\n".join(lines) + "\n" + limits)
    return str(path)


@pytest.mark.parametrize("example", ["symmetric_3rrr_crossing.toml", "scherbot_crossing.toml"])
def test_a_robot_plan_of_three_samples_has_the_peaks_of_its_motion(tmp_path, example):
    # audit: the symmetric 3-RRR's three samples gave peaks 0.031, 0.043, 0.026 N m for a true
    # 0.262, 0.271, 0.305; the Scherbot's 1.402 for 1.428 N m
    coarse, fine = (_robot_spec(tmp_path, example, n) for n in (3, 1001))
    robot = load_robot(EXAMPLES / "robots" / ROBOT_FILES[example])
    p3 = plan_robot(robot, load_robot_spec(coarse, robot.dof))
    p1001 = plan_robot(robot, load_robot_spec(fine, robot.dof))
    assert len(p3.time) < 10
    np.testing.assert_allclose(p3.peak_effort, p1001.peak_effort, rtol=1e-5)
    assert np.all(p3.peak_effort > 1.01 * np.abs(p3.tau).max(0))  # not vacuous: between the samples


def test_a_robot_plan_of_three_samples_breaks_its_limit_and_names_the_key(tmp_path):
    # audit: samples = 3, [limits] effort = [1.42, 1.42]: exit 0 with a peak of 1.402 N m (true 1.428)
    spec = _robot_spec(tmp_path, "scherbot_crossing.toml", 3, "[limits]\neffort = [1.42, 1.42]\n")
    code, out, err = cli("plan", "--spec", spec, "--output", tmp_path / "p")
    assert code == 3, (out, err)
    lines = err.splitlines()
    assert lines == [
        f"decoupled-rrr plan: limit broken: limits.effort[0] = 1.42 N m in {spec}: peak |tau1| = 1.428 N m",
        f"decoupled-rrr plan: limit broken: limits.effort[1] = 1.42 N m in {spec}: peak |tau2| = 1.426 N m",
    ]


# ---- 1-2. a command that writes one file never replaces a file of another command's folder ------
@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    """A plan folder and a robot plan folder (the victims), and an unfinished study."""
    root = tmp_path_factory.mktemp("victims")
    assert cli("plan", "--spec", EXAMPLES / "case2_crossing.toml", "--output", root / "case2")[0] == 0
    spec = EXAMPLES / "scherbot_crossing.toml"
    assert cli("plan", "--spec", spec, "--output", root / "scherbot")[0] == 0
    (root / "study" / "chunks").mkdir(parents=True)
    (root / "study" / "chunks" / "runs-0000.parquet").write_bytes(b"PAR1")
    return root


def _snapshot(folder):
    return {p.relative_to(folder): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.mark.parametrize(
    "command, target",
    [
        # audit: each of these exited 0 and replaced the file
        (["export-urdf"], "case2/summary.json"),
        (["export-urdf", "--robot", EXAMPLES / "robots" / "scherbot.toml"], "scherbot/robot.toml"),
        (["export-trajectory", "--plan", "{root}/case2"], "case2/trajectory.csv"),
        (["export-controller", "--plan", "{root}/case2"], "case2/summary.json"),
        (["design"], "case2/design.toml"),
        (["export-mjcf"], "scherbot/summary.json"),
        (["torques", "--trajectory", "{root}/case2/trajectory.csv"], "case2/trajectory.csv"),
        (["show", "{root}/case2"], "scherbot/robot.toml"),
        (["export-urdf"], "study/robot.urdf"),  # a new file would make an unfinished study foreign
    ],
)
def test_a_file_writer_leaves_another_commands_folder_as_it_was(folders, command, target):
    victim = folders / target.split("/")[0]
    before = _snapshot(victim)
    args = [str(a).format(root=folders) for a in command]
    code, out, err = cli(*args, "--output", folders / target)
    line = one_line(err, args[0])
    assert code == 2 and str(folders / target) in line, (code, out, err)
    assert ("refusing to replace it" in line) != target.startswith("study/")
    assert _snapshot(victim) == before


def test_a_file_writer_may_add_its_file_to_a_plan_folder_and_show_replace_its_figure(folders, tmp_path):
    case2 = tmp_path / "case2"
    shutil.copytree(folders / "case2", case2)
    from decoupled_rrr.errors import InputError
    from decoupled_rrr.formats.folders import claim_file

    assert cli("export-trajectory", "--plan", case2, "--output", case2 / "case2.yaml")[0] == 0
    (case2 / "plan.png").write_bytes(b"\x89PNG")  # an earlier show's figure
    assert claim_file(case2 / "plan.png", figure=True) == case2 / "plan.png"
    with pytest.raises(InputError, match="is a file of a plan folder"):
        claim_file(case2 / "plan.png")  # only show's figure may replace it
    with pytest.raises(InputError, match="is a file of a plan folder"):
        claim_file(case2 / "trajectory.csv", figure=True)
    assert cli("plan", "--spec", EXAMPLES / "case2_crossing.toml", "--output", case2)[0] == 0  # still a plan


# ---- 12. a robot from a file refuses what its model cannot compute, as the paper's model does ----
@pytest.mark.parametrize(
    "kw, message",
    [
        # audit: a RuntimeWarning (overflow) and inf torques
        ({"xdd": [0.0, 1e308]}, "xdd is too large at component 1 (1e+308): the model overflows above 1e+100"),
        ({"xd": [0.0, 1e200]}, "xd is too large at component 1 (1e+200): the model overflows above 1e+100"),
        # audit: accepted, the torques of the default tolerance
        ({"condition_tol": -1.0}, "condition_tol must be > 0, got -1"),
        ({"condition_tol": float("nan")}, "condition_tol must be a finite number, got nan"),
    ],
)
def test_a_robot_from_a_file_refuses_rates_that_overflow_and_a_bad_tolerance(kw, message):
    from decoupled_rrr.errors import InputError

    robot = load_robot(EXAMPLES / "robots" / "scherbot.toml")
    args = {"xd": [0.0, 0.0], "xdd": [0.0, 0.0], **kw}
    with pytest.raises(InputError) as exc:
        robot.inverse_dynamics([0.06, 0.05], args.pop("xd"), args.pop("xdd"), **args)
    assert str(exc.value) == message


# ---- 7. export-controller refuses what a run of its controller refuses ------------------------------
@pytest.mark.parametrize(
    "conditions, controller, needle",
    [
        # audit: "wrote ec.plan: 1 rows, the computed_torque controller at 0.5 Hz", exit 0
        ("rate_hz = 0.5\ntimestep = 1e-3\n", "", "conditions.rate_hz = 0.5 Hz is too slow for the plan"),
        # audit: 17 rows at 10 Hz, exit 0, for a wn the rate cannot impose
        (
            "rate_hz = 10\ntimestep = 1e-3\n",
            "",
            "the default computed_torque controller's wn = 40 rad/s must",
        ),
        # audit: "internal error KeyError: <ControllerKind.LQR: 'lqr'>", exit 1
        # (the lqr's audit case went with issue 25's C step: the library has every kind now,
        # tests/test_lqr_c.py exports and reads back an lqr plan file)
    ],
)
def test_export_controller_refuses_a_controller_its_run_would_refuse(
    folders, tmp_path, conditions, controller, needle
):
    spec = tmp_path / "study.toml"
    spec.write_text(f"seed = 1\nseeds = 1\n[conditions]\n{conditions}{controller}")
    kind = "lqr" if controller else "computed_torque"
    args = ("export-controller", "--plan", folders / "case2", "--spec", spec, "--controller", kind)
    code, out, err = cli(*args, "--output", tmp_path / "c.plan")
    assert code == 2 and needle in one_line(err, "export-controller"), (code, out, err)
    assert not (tmp_path / "c.plan").exists()


# ---- 6. a robot plan's crossing rule cannot serve a nanosecond; samples bounded as the paper's -----
def test_a_nanosecond_robot_crossing_plan_is_refused_naming_duration_and_rate(tmp_path):
    # audit: exit 3 only for the file's 2 N m limit, with peaks of 5.976e21 N m (exit 0 without a limit)
    spec = Path(_robot_spec(tmp_path, "scherbot_crossing.toml", 601))
    spec.write_text(spec.read_text().replace("duration = 1.5", "duration = 1e-9"))
    code, out, err = cli("plan", "--spec", spec, "--output", tmp_path / "p")
    line = one_line(err, "plan")
    assert code == 2 and "cannot serve duration = 1e-09 s" in line and "crossing.rate = 1 1/s" in line, err
    assert not (tmp_path / "p").exists()


def test_a_robot_spec_of_a_hundred_million_samples_is_refused_before_planning(tmp_path):
    # audit: planned for over a minute until killed
    spec = _robot_spec(tmp_path, "scherbot_crossing.toml", 100_000_000)
    code, _, err = cli("plan", "--spec", spec, "--output", tmp_path / "p")
    assert code == 2 and f"{spec}: samples must be <= 2000000, got 100000000" in one_line(err, "plan")


# ---- 7. a rate too slow for a robot file's plan is refused, as for the paper's plans ---------------
def test_a_rate_too_slow_for_a_robot_plan_is_refused_before_any_run(folders, tmp_path):
    # audit: rate_hz = 0.5 ran every controller on one control sample, exit 0 (3 runs failed, no reason
    # about the rate)
    from decoupled_rrr.robustness.plans import check_robot_study
    from decoupled_rrr.robustness.spec import SpecError, load_spec
    from decoupled_rrr.robustness.study import resolve_plans

    spec = tmp_path / "study.toml"
    spec.write_text("seed = 1\nseeds = 1\n[conditions]\nrate_hz = 0.5\ntimestep = 1e-3\n")
    with pytest.raises(SpecError) as exc:  # what run_robustness checks before any run
        check_robot_study(load_spec(spec), resolve_plans([folders / "scherbot"], None))
    assert str(exc.value) == (
        f"{spec}: conditions.rate_hz = 0.5 Hz is too slow for plan scherbot: its control period of 2 s is "
        "more than 1/2 of the 0.75 s between its start and its crossing at t = 0.75 s; give "
        "conditions.rate_hz >= 2.667 Hz"
    )


# ---- 10. a calibration centre out of reach is said to be out of reach ------------------------------
@pytest.mark.parametrize("centre", [(5.0, 5.0), (0.0, 0.0)])
def test_a_calibration_centre_out_of_reach_is_named_as_such(centre):
    # audit: "no orientation there is away from leg 3's singularity" (and, at O1, a numpy warning)
    from decoupled_rrr.design import PAPER_DESIGN
    from decoupled_rrr.errors import InputError
    from decoupled_rrr.simulation.calibration import CalibrationSpec, calibration_motion

    with pytest.raises(InputError) as exc:
        calibration_motion(PAPER_DESIGN, CalibrationSpec(centre=centre))
    assert (
        str(exc.value)
        == f"calibration.centre = {list(centre)} m is out of reach of the design at every orientation"
    )
