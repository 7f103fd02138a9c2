"""Sampled-data control of a robot from its file in MuJoCo (simulation/robot_control.py, issue 23 item 5).

The task: the Scherbot (examples/robots/scherbot.toml) through its forward singularity, under
gravity (examples/scherbot_crossing.toml), at 1 kHz, one period of delay, 16-bit encoders, on robots
perturbed by +-5 % mass and inertia and +-0.5 mm link lengths.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from decoupled_rrr.errors import InputError  # noqa: E402
from decoupled_rrr.planning.robot_plans import plan_robot  # noqa: E402
from decoupled_rrr.planning.robot_spec import load_robot_spec  # noqa: E402
from decoupled_rrr.robots import load_robot  # noqa: E402
from decoupled_rrr.simulation.mjcf_robot import build_robot_mjcf  # noqa: E402
from decoupled_rrr.simulation.robot_control import (  # noqa: E402
    CROSSING_RATIO_FULL,
    LENGTH_SPREAD,
    MASS_SPREAD,
    RobotControllerKind,
    control_robot,
    crossing_effort,
    estimate_pose,
    perturbed_description,
    reference_model,
)

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SEEDS = range(5)


@pytest.fixture(scope="module")
def scherbot():
    robot = load_robot(EXAMPLES / "robots" / "scherbot.toml")
    plan = plan_robot(robot, load_robot_spec(EXAMPLES / "scherbot_crossing.toml", robot.dof))
    assert plan.crossings and plan.crossings[0].assembly_before != plan.crossings[0].assembly_after
    return robot, plan


def test_perturbed_description_stays_within_its_spreads_and_is_seeded(scherbot):
    robot, _ = scherbot
    nominal = robot.description
    a, b, c = (perturbed_description(nominal, s) for s in (7, 7, 8))
    assert a == b and a != c
    for n, p in zip(nominal.bodies, a.bodies, strict=True):
        if n.mass:
            assert abs(p.mass / n.mass - 1) <= MASS_SPREAD and p.mass != n.mass
            assert p.inertia / n.inertia == pytest.approx(p.mass / n.mass, rel=1e-12)
        if n.length is not None:
            assert 0 < abs(p.length - n.length) <= LENGTH_SPREAD
            assert p.point("end") == (p.length, 0.0)
    # MuJoCo's plant carries the perturbation: its total mass is the perturbed bodies'
    m = mujoco.MjModel.from_xml_string(build_robot_mjcf(type(robot)(a)))
    assert m.body_mass.sum() == pytest.approx(sum(x.mass for x in a.bodies), rel=1e-9)


def test_feedforward_tracks_the_nominal_robot(scherbot):
    # the plan's efforts, held at 1 kHz with a period's delay, on the robot they were planned for:
    # measured 2.7e-5 m (item 4's 1e-4 m, though sampled, delayed and quantised)
    robot, plan = scherbot
    run = control_robot(robot, plan, controller="feedforward", seed=None)
    assert run.succeeded and run.crossed
    assert run.peak_task_error < 1e-4
    assert np.max(np.abs(run.tau)) <= 2.0


def test_feedforward_alone_fails_on_every_perturbed_robot(scherbot):
    # under gravity the five-bar is open-loop unstable: measured 0.37 m and 0.36 m off the path on
    # seeds 0 and 1 (seed 1 ends in the wrong assembly mode)
    robot, plan = scherbot
    runs = [control_robot(robot, plan, controller="feedforward", seed=s) for s in SEEDS]
    assert all(not r.succeeded for r in runs), [r.failure for r in runs]
    assert all(r.peak_task_error > 0.05 or not r.crossed for r in runs)


def test_a_non_finite_effort_fails_its_run_where_it_occurs(scherbot):
    robot, plan = scherbot
    tau = plan.tau.copy()
    tau[300] = np.nan  # t = 0.75 s
    run = control_robot(robot, dataclasses.replace(plan, tau=tau), controller="feedforward", seed=None)
    assert not run.succeeded and "not finite" in run.failure
    stop = float(run.failure.split("t = ")[1].split(" s")[0])
    assert 0.745 < stop < 0.75  # the aim instant t_k + 1.5 ms reaches the bad sample's interval
    assert np.isnan(run.tau[run.time >= 0.75]).all() and np.isfinite(run.tau[run.time < 0.74]).all()
    assert run.peak_task_error == np.inf


def test_bad_gains_are_refused():
    with pytest.raises(InputError, match="kp must be a finite number"):
        control_robot(EXAMPLES / "robots" / "scherbot.toml", None, controller="joint_pd", kp=np.nan)


def test_computed_torque_tracks_the_nominal_robot_through_the_crossing(scherbot):
    # measured 2.2e-4 m, peak 1.70 N m (the plan's 1.43 N m)
    robot, plan = scherbot
    run = control_robot(robot, plan, controller=RobotControllerKind.COMPUTED_TORQUE, seed=None)
    assert run.succeeded and run.crossed
    assert run.peak_task_error < 5e-4
    assert np.all(run.peak_effort <= 2.0)


@pytest.mark.slow
def test_computed_torque_crosses_perturbed_robots(scherbot):
    # every one of seeds 0..4 crosses, changing its assembly mode once (with the direct geometry's
    # closed form in the nearest mode, seed 3 stopped before the end). Measured peak |P - P_plan| 6.9,
    # 2.9, 1.7, 5.8, 2.3 mm and 1.6, 0.9, 0.6, 1.9, 0.9 mm at the end: most of it the nominal model's
    # error on the perturbed lengths (the estimate follows the plan where the robot does not). The
    # feedforward fails all five.
    robot, plan = scherbot
    runs = [control_robot(robot, plan, controller="computed_torque", seed=s, tolerance=1e-2) for s in SEEDS]
    assert all(r.succeeded and r.crossed and r.mode_flips == 1 for r in runs), [r.failure for r in runs]
    assert all(np.all(r.peak_effort <= 2.0 + 1e-12) for r in runs)
    assert all(r.peak_task_error < 1e-2 and r.final_task_error < 2.5e-3 for r in runs)


def test_crossing_effort_scales_the_residual_by_the_ratio_and_keeps_the_model(scherbot):
    # identities at seeded states near the crossing: rho(a') = (r / 0.1) rho(a), and the efforts
    # are the model's at a' (the affine shortcut against a direct call)
    robot, plan = scherbot
    rng = np.random.default_rng(23)
    for k in (290, 295, 305):  # t = 0.725 .. 0.7625 s, ratio 0.03 .. 0.01
        x, xd = plan.x[k], plan.xd[k]
        a = plan.xdd[k] + rng.normal(0.0, 0.5, 2)
        tau, a2 = crossing_effort(robot, x, xd, a)
        r = float(robot.singularities(x)["type2"])
        assert 1e-4 < r < CROSSING_RATIO_FULL
        rho, rho2 = (float(robot.crossing_residual(x, xd, v)) for v in (a, a2))
        assert abs(rho) > 1e-3  # not vacuous: the commanded acceleration violates the condition
        assert rho2 == pytest.approx(r / CROSSING_RATIO_FULL * rho, rel=1e-7, abs=1e-12)
        direct = robot.inverse_dynamics(x, xd, a2, fast=False).tau
        np.testing.assert_allclose(tau, direct, rtol=1e-7, atol=1e-9)
    far = plan.x[100], plan.xd[100], plan.xdd[100]  # ratio 0.8: a' = a
    tau, a2 = crossing_effort(robot, *far)
    np.testing.assert_array_equal(a2, far[2])
    np.testing.assert_allclose(tau, robot.inverse_dynamics(*far, fast=False).tau, rtol=1e-12)


def test_joint_pd_tracks_the_nominal_robot(scherbot):
    # measured 2.1e-5 m, peak 1.78 N m (the encoders' counts through kd)
    robot, plan = scherbot
    run = control_robot(robot, plan, controller="joint_pd", seed=None)
    assert run.succeeded and run.crossed and run.peak_task_error < 1e-4
    assert np.max(run.peak_effort) > np.max(np.abs(plan.tau)) + 0.1  # not vacuous: the PD acted


def test_estimate_pose_recovers_the_pose_and_keeps_the_prediction_along_t_s(scherbot):
    # identities at seeded poses of the plan: from a prediction 1e-4 m off, the damped Gauss-Newton
    # steps on the inverse geometry return the pose; at the singular pose (t = 0.75 s) q_a does not
    # see a move along t_s to first order, so the estimate keeps the prediction's component there
    robot, plan = scherbot
    rng = np.random.default_rng(5)
    for k in rng.choice(np.r_[20:200, 430:580], 6, replace=False):  # ratio above 0.3
        x = plan.x[k]
        q_a = robot.inverse_geometry(x)[robot.model.tree.actuated]
        est = x + rng.normal(0.0, 1e-4, 2)
        for _ in range(6):
            est = estimate_pose(robot, q_a, est)
        assert np.linalg.norm(est - x) < 1e-9, k
    x_s = plan.x[300]
    assert float(robot.singularities(x_s)["type2"]) < 1e-6
    t_s = robot.singularities(x_s)["t_s"]
    t_s = t_s / np.linalg.norm(t_s)
    normal = np.array([-t_s[1], t_s[0]])
    q_a = robot.inverse_geometry(x_s)[robot.model.tree.actuated]
    est = estimate_pose(robot, q_a, x_s + 1e-3 * t_s + 1e-4 * normal)
    assert abs((est - x_s) @ t_s - 1e-3) < 1e-4  # kept along t_s
    assert abs((est - x_s) @ normal) < 1e-5  # corrected across it (to second order in the 1 mm)


def test_the_reference_model_is_crossing_effort_along_the_reference(scherbot):
    # the law precomputed along the reference (one batched call) against the law at a pose
    # (its own stacked call), at seeded accelerations near the crossing and far from it
    robot, plan = scherbot
    rng = np.random.default_rng(41)
    ks = np.array([100, 285, 296, 306])
    model = reference_model(robot, plan.x[ks], plan.xd[ks], plan.xdd[ks])
    for i, k in enumerate(ks):
        a = plan.xdd[k] + rng.normal(0.0, 0.5, 2)
        want = crossing_effort(robot, plan.x[k], plan.xd[k], a)[0]
        np.testing.assert_allclose(model.effort(i, a), want, rtol=1e-8, atol=1e-10)
    assert model.ratio[0] > CROSSING_RATIO_FULL > model.ratio[1:].max()  # not vacuous: both regimes


@pytest.fixture(scope="module")
def two_loops():
    """The paper's robot from its file through leg 3's and the five-bar's crossings."""
    robot = load_robot(EXAMPLES / "robots" / "decoupled_3rrr.toml")
    plan = plan_robot(robot, load_robot_spec(EXAMPLES / "decoupled_3rrr_fivebar_crossing.toml", robot.dof))
    assert {c.loops for c in plan.crossings} == {("B3",), ("C",)}
    return robot, plan


@pytest.mark.slow
def test_two_loops_need_the_platform_sensor_to_cross(two_loops):
    # the reference stays within 0.007 (smallest singular value of Phi_p) of leg 3's singularity for
    # 0.7 s: the encoders do not see phi there, which drifts open loop (measured 0.47 rad at the
    # five-bar's crossing on the nominal robot, as the paper's controller without its platform sensor)
    robot, plan = two_loops
    blind = control_robot(robot, plan, seed=0)
    assert not blind.succeeded and not blind.crossed
    run = control_robot(robot, plan, seed=0, task_sensors=(2,), crossing_ratio=0.03)
    assert run.succeeded, run
    assert run.crossed and run.mode_flips == len(plan.crossings)
    assert run.peak_task_error < 3e-3  # measured 1.7 mm (9.6 mm with the default crossing_ratio 0.1)
    assert np.all(run.peak_effort < 40.0)  # measured [21, 21, 6] N m; 444-722 N m without the sensor
    with pytest.raises(InputError, match="task_sensors"):
        control_robot(robot, plan, task_sensors=(3,))
    with pytest.raises(InputError, match="crossing_ratio"):
        control_robot(robot, plan, crossing_ratio=0.0)
