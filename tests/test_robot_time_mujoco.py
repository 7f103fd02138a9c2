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


def _open_loop(robot, plan, dt):
    """simulate_robot driven by the model's efforts along the plan's time law at MuJoCo's half steps
    (offset by h/3 so that no half step falls on the crossing instant, as in the other robot plans'
    test), no feedback."""
    h = dt / 2
    n = math.floor((plan.time[-1] - plan.time[0]) / dt + 1e-9)
    t = plan.time[0] + h * np.arange(2 * n + 2)
    tc = np.array([c.time for c in plan.crossings])
    off = next(o for o in (h / 3, h / 7) if np.abs((t - o)[:, None] - tc[None, :]).min() > 1e-9)
    X = plan.task_motion(np.clip(t - off, plan.time[0], plan.time[-1]))
    return simulate_robot(robot, t, X[0], X[1], X[2], dt=dt)


@pytest.mark.slow
def test_the_time_optimal_plans_efforts_open_loop_in_mujoco_track_it_through_the_crossing(time_plan):
    """The plan's efforts applied open loop, no feedback, on the ideal Scherbot under gravity: P
    within 1e-4 m of the plan over its 0.58 s at a 5e-5 s step (measured 7.9e-5 m), the crossing made
    (det Phi_p's sign at the start is the plan's before the crossing, at the end the plan's after it,
    and the pose reached is the direct geometry's in the planned assembly mode), the efforts within the
    file's 2 N m. The time law's acceleration is constant per interval (800 of them) and jumps between,
    so the efforts jump too, and a step that straddles a jump takes its effort at its midpoint: the
    error shrinks with the step (1.9e-4 m at 2e-4 s, 1.1e-4 m at 1e-4 s), amplified by the five-bar's
    open-loop instability under gravity."""
    robot, plan = time_plan
    sim = _open_loop(robot, plan, 5e-5)
    assert sim.completed
    err = np.nanmax(np.linalg.norm(sim.x - sim.x_planned, axis=-1))
    assert err < 1e-4, err
    crossing = plan.crossings[0]
    assert np.sign(signed_type2(robot, sim.x[:1]))[0] == crossing.det_sign_before
    assert np.sign(signed_type2(robot, sim.x[-1:]))[0] == crossing.det_sign_after != crossing.det_sign_before
    _, x_end = robot.direct_geometry(sim.q_a[-1], assembly=crossing.assembly_after)
    np.testing.assert_allclose(x_end, sim.x[-1], atol=1e-6)
    assert np.nanmax(np.abs(sim.tau)) <= 2.0 * (1 + 1e-6)  # the file's limit, the plan's peak at it
    coarse = _open_loop(robot, plan, 2e-4)  # the step's share of the error: larger at a larger step
    assert np.nanmax(np.linalg.norm(coarse.x - coarse.x_planned, axis=-1)) > err
