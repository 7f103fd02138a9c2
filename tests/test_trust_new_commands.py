"""Trust, round two (issue 20) on the commands and folder kinds that came after it: robot files'
plans, the envelope (``robustness --vary``), the exporters, the LQR controller, ``--calibrate``.
Each test is a reproduction of the issue's items that failed when re-run on them (the audit of
issue 20): the exit code, one line naming the key and the file, nothing changed that is not the
command's own.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_trust_cli import ROOT, cli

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
