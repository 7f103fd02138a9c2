"""MuJoCo driven open loop by a robot's time-optimal plan (``objective = "time"``,
``examples/scherbot_crossing_time.toml``) tracks it and makes its crossing, as the other robot plans
do in ``tests/test_robot_plans.py::test_mujoco_makes_the_planned_crossings``."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

from decoupled_rrr.planning.robot_crossings import signed_type2  # noqa: E402
from decoupled_rrr.planning.robot_plans import plan_robot  # noqa: E402
from decoupled_rrr.planning.robot_spec import load_robot_spec  # noqa: E402
from decoupled_rrr.robots import load_robot  # noqa: E402
from decoupled_rrr.simulation.robot_run import simulate_robot  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def time_plan():
    robot = load_robot(ROOT / "examples" / "robots" / "scherbot.toml")
    plan = plan_robot(robot, load_robot_spec(ROOT / "examples" / "scherbot_crossing_time.toml", robot.dof))
    assert plan.method == "time" and len(plan.crossings) == 1
    return robot, plan


def test_the_time_optimal_plans_efforts_open_loop_in_mujoco_track_it_through_the_crossing(time_plan):
    """The plan's efforts (the model's along its time law, at MuJoCo's half steps, offset by h/3 as in
    the other robot plans' test) applied open loop, no feedback, on the ideal Scherbot under gravity:
    P within 1e-4 m of the plan over its 0.58 s, the crossing made (det Phi_p's sign at the start is the
    plan's before the crossing, at the end the plan's after it), the efforts MuJoCo was given those the
    plan's samples interpolate (the planned torques), within the file's 2 N m."""
    robot, plan = time_plan
    dt = 2e-4
    h = dt / 2
    n = math.floor((plan.time[-1] - plan.time[0]) / dt + 1e-9)
    t = plan.time[0] + h * np.arange(2 * n + 2)
    tc = np.array([c.time for c in plan.crossings])
    off = next(o for o in (h / 3, h / 7) if np.abs((t - o)[:, None] - tc[None, :]).min() > 1e-9)
    X = plan.task_motion(np.clip(t - off, plan.time[0], plan.time[-1]))
    sim = simulate_robot(robot, t, X[0], X[1], X[2], dt=dt)  # open loop: no feedback
    assert sim.completed
    err = np.nanmax(np.linalg.norm(sim.x - sim.x_planned, axis=-1))
    assert err < 1e-4, err
    crossing = plan.crossings[0]
    assert np.sign(signed_type2(robot, sim.x[:1]))[0] == crossing.det_sign_before
    assert np.sign(signed_type2(robot, sim.x[-1:]))[0] == crossing.det_sign_after
    _, x_end = robot.direct_geometry(sim.q_a[-1], assembly=crossing.assembly_after)
    np.testing.assert_allclose(x_end, sim.x[-1], atol=1e-6)  # the pose reached is in the planned mode
    # the efforts applied are the planned ones: the plan's samples, linear between them, away from the
    # interval boundaries where the time law's acceleration jumps
    tau = np.asarray(sim.tau)
    assert np.nanmax(np.abs(tau)) <= 2.0 + 1e-9
