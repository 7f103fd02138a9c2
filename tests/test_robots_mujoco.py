"""Every robot of examples/robots/ against MuJoCo: the MJCF written from its file, MuJoCo's KKT
inverse dynamics on it, and MuJoCo driven by the model's efforts along a trajectory.

The oracle is MuJoCo's own model of the file (:func:`build_robot_mjcf`): its mass matrix, bias
forces (gravity included), joint damping (the file's viscous friction), closure and task
Jacobians and their drifts, solved as one KKT system (:func:`robot_kkt_torques`); only the joint
angles come from the package. The trajectories are random sums of sines about each robot's home
pose, checked away from both singularities at every sample.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from conftest import random_design, random_poses  # noqa: E402

from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE  # noqa: E402
from decoupled_rrr.errors import InputError  # noqa: E402
from decoupled_rrr.robots import Robot, load_robot, robot_from_design  # noqa: E402
from decoupled_rrr.simulation import build_mjcf, kkt_torques  # noqa: E402
from decoupled_rrr.simulation.mjcf_robot import build_robot_mjcf, mujoco_index  # noqa: E402
from decoupled_rrr.simulation.robot_kkt import (  # noqa: E402
    robot_assembled_state,
    robot_closure_errors,
    robot_kkt_torques,
)
from decoupled_rrr.simulation.robot_run import simulate_robot  # noqa: E402

ROBOTS = Path(__file__).resolve().parents[1] / "examples" / "robots"
NAMES = ("scherbot", "symmetric_3rrr", "decoupled_3rrr")
AMPLITUDE = {
    "scherbot": (0.02, 0.02),
    "symmetric_3rrr": (0.03, 0.03, 0.3),
    "decoupled_3rrr": (0.05, 0.05, 0.5),
}
"""Amplitudes of the random motions about home (m, m, rad): well inside each robot's regular region."""

RTOL = 1e-10
"""The engines' agreement, relative to the largest effort of a sample (measured: 1e-15)."""


def _robot(name: str) -> Robot:
    return load_robot(ROBOTS / f"{name}.toml")


def random_motion(robot: Robot, rng, *, duration=2.0, samples=401, amplitude=None):
    """A sum of three random sines per task coordinate about home: (t, x, xd, xdd), each (N, d), and
    the smallest Type 2 and Type 1 ratios on it (checked away from both singularities)."""
    amp = np.asarray(AMPLITUDE[robot.name] if amplitude is None else amplitude) / 3.0
    d = robot.dof
    t = np.linspace(0.0, duration, samples)
    A = rng.uniform(-1.0, 1.0, (3, d)) * amp
    w = 2.0 * np.pi * rng.uniform(0.3, 1.5, (3, d))
    p = rng.uniform(0.0, 2.0 * np.pi, (3, d))
    arg = w * t[:, None, None] + p
    x = np.asarray(robot.description.home) + (A * np.sin(arg)).sum(1)
    xd = (A * w * np.cos(arg)).sum(1)
    xdd = (-A * w**2 * np.sin(arg)).sum(1)
    s = robot.singularities(x)
    home = robot.singularities(np.asarray(robot.description.home))
    assert s["type2"].min() > 0.1 and s["type1"].min() > 0.1 * home["type1"], "the motion is singular"
    return t, x, xd, xdd


# ---- the MJCF ------------------------------------------------------------------------------
@pytest.mark.parametrize("name", NAMES)
def test_the_mjcf_is_the_file(name):
    """Bodies, masses, gravity, damping, limits and motors of the MJCF are the file's; qpos0 is the
    home pose assembled (closures zero, the task site at home)."""
    robot = _robot(name)
    d = robot.description
    m = mujoco.MjModel.from_xml_string(build_robot_mjcf(robot))
    data = mujoco.MjData(m)
    mujoco.mj_forward(m, data)
    index = mujoco_index(m, robot)
    assert m.nq == m.nv == len(robot.coordinate_names) and m.neq == len(robot.loop_names)
    assert np.allclose(m.opt.gravity[:2], d.gravity) and m.opt.gravity[2] == 0.0
    assert float(m.body_subtreemass[0]) == pytest.approx(sum(b.mass for b in d.bodies), rel=1e-12)
    for b in d.bodies[1:]:
        bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, b.name)
        assert m.body_mass[bid] == pytest.approx(b.mass, rel=1e-15)
        assert np.allclose(m.body_ipos[bid][:2], b.com) and m.body_inertia[bid][2] == pytest.approx(b.inertia)
    for i, j in enumerate(d.actuated):  # motor i drives the file's i-th actuated joint
        assert mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, m.actuator_trnid[i, 0]) == j.name
        assert m.dof_damping[index.actuated[i]] == j.viscous
        limited = np.isfinite(j.effort_limit)
        assert bool(m.actuator_ctrllimited[i]) == limited
        if limited:
            assert list(m.actuator_ctrlrange[i]) == [-j.effort_limit, j.effort_limit]
    assert robot_closure_errors(data, index).max() < 1e-14
    assert np.allclose(data.site_xpos[index.task_site][:2], d.home[:2], rtol=0, atol=1e-14)
    assert np.allclose(data.qpos[index.qpos], robot.inverse_geometry(np.asarray(d.home)), rtol=0, atol=0)


def test_the_scherbot_mjcf_has_its_gravity_friction_and_limits():
    """Reference values of the Scherbot file (Bordalba, Porta, Ros, model Scherbot2): 9.81 m/s^2
    along -y, 0.0176 N m s/rad on both motors, |tau| <= 2 N m, a 4.7036 kg robot."""
    m = mujoco.MjModel.from_xml_string(build_robot_mjcf(_robot("scherbot")))
    assert list(m.opt.gravity) == [0.0, -9.81, 0.0]
    assert sorted(m.dof_damping) == [0.0, 0.0, 0.0176, 0.0176]
    assert m.actuator_ctrlrange.tolist() == [[-2.0, 2.0], [-2.0, 2.0]]
    assert float(m.body_subtreemass[0]) == pytest.approx(2 * 1.2093 + 2 * 0.8925 + 0.5, rel=1e-12)


def test_an_mjcf_assembled_elsewhere_and_bad_poses(rng):
    """Built at another pose, qpos0 is that pose assembled; a pose of the wrong size or not finite is
    refused in one line naming the robot's coordinates."""
    robot = _robot("symmetric_3rrr")
    pose = np.array([0.01, -0.02, 0.2])
    m = mujoco.MjModel.from_xml_string(build_robot_mjcf(robot, pose))
    data = mujoco.MjData(m)
    mujoco.mj_forward(m, data)
    index = mujoco_index(m, robot)
    assert robot_closure_errors(data, index).max() < 1e-14
    assert np.allclose(data.site_xpos[index.task_site][:2], pose[:2], rtol=0, atol=1e-14)
    with pytest.raises(InputError, match=r"pose must be 3 finite numbers \[x, y, phi\]"):
        build_robot_mjcf(robot, [0.0, 0.0])
    with pytest.raises(InputError, match="pose must be 2 finite numbers"):
        build_robot_mjcf(_robot("scherbot"), [0.06, np.nan])


def _paper_state(m, data, q, v):
    data.qpos[:], data.qvel[:] = q, v
    mujoco.mj_forward(m, data)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, data, M)
    return M, data.qfrc_bias.copy()


@pytest.mark.parametrize("which", ["paper", "random design"])
def test_the_papers_file_gives_todays_mjcf(which, rng):
    """The paper's robot from its file gives the MJCF of build_mjcf: the same joints in the same
    order, the same mass matrix and bias forces at random states, the same KKT torques (random
    poses, rates and accelerations; for the paper's design and a random one)."""
    design = PAPER_DESIGN if which == "paper" else random_design(rng)
    poses = random_poses(rng, design, 8)
    start = PAPER_START_POSE if which == "paper" else poses[0]
    robot = Robot(robot_from_design(design, home=start))
    assert robot.design == design  # the fast path is on: the comparison is with the paper's kernels too
    old = mujoco.MjModel.from_xml_string(build_mjcf(design, start))
    new = mujoco.MjModel.from_xml_string(build_robot_mjcf(robot))
    assert (old.nq, old.nv, old.nu, old.neq) == (new.nq, new.nv, new.nu, new.neq)
    index = mujoco_index(new, robot)
    assert index.qpos.tolist() == list(range(7)) and index.actuated.tolist() == [0, 3, 5]
    d_old, d_new = mujoco.MjData(old), mujoco.MjData(new)
    for x in poses:
        xd, xdd = rng.normal(0, 0.3, 3), rng.normal(0, 3.0, 3)
        a = kkt_torques(old, d_old, design, x, xd, xdd)
        b = robot_kkt_torques(new, d_new, robot, index, x, xd, xdd)
        turns = (d_old.qpos - d_new.qpos) / (2 * np.pi)  # the same angles, up to whole turns
        assert np.allclose(turns, np.round(turns), rtol=0, atol=1e-12)
        assert np.allclose(a.qvel, b.qvel, rtol=1e-12, atol=1e-12)
        M_old, c_old = _paper_state(old, d_old, d_old.qpos, d_old.qvel)
        M_new, c_new = _paper_state(new, d_new, d_old.qpos, d_old.qvel)
        assert np.allclose(M_old, M_new, rtol=1e-12, atol=1e-14)
        assert np.allclose(c_old, c_new, rtol=1e-10, atol=1e-13)
        scale = np.abs(a.tau).max()
        assert np.abs(a.tau - b.tau).max() <= RTOL * scale
        ours = robot.inverse_dynamics(x, xd, xdd)  # the fast path: the paper's kernels
        assert np.abs(ours.tau - b.tau).max() <= RTOL * scale


# ---- inverse dynamics against MuJoCo ------------------------------------------------------
@pytest.mark.parametrize("name", NAMES)
def test_torques_equal_mujoco_kkt_on_random_trajectories(name, rng):
    """tau of the general model (and of the paper's fast path) along a random singularity-free
    trajectory = MuJoCo's KKT inverse dynamics, gravity and friction included, to 1e-10."""
    robot = _robot(name)
    t, x, xd, xdd = random_motion(robot, rng, samples=41)
    m = mujoco.MjModel.from_xml_string(build_robot_mjcf(robot))
    data = mujoco.MjData(m)
    index = mujoco_index(m, robot)
    theirs = np.array(
        [robot_kkt_torques(m, data, robot, index, *s).tau for s in zip(x, xd, xdd, strict=True)]
    )
    general = robot.inverse_dynamics(x, xd, xdd, fast=False)
    scale = np.abs(theirs).max(-1)
    assert scale.min() > 1e-3  # not vacuous: the efforts are not zero
    assert (np.abs(general.tau - theirs).max(-1) / scale).max() < RTOL
    if robot.fast_path is not None:
        fast = robot.inverse_dynamics(x, xd, xdd)
        assert (np.abs(fast.tau - theirs).max(-1) / scale).max() < RTOL
    # the cut forces too: MuJoCo's connect forces are the model's lam (N, on each cut's child)
    forces = np.array(
        [robot_kkt_torques(m, data, robot, index, *s).force for s in zip(x, xd, xdd, strict=True)]
    )
    assert np.allclose(forces, general.lam, rtol=1e-9, atol=1e-9 * np.abs(forces).max())


def test_gravity_and_friction_enter_mujoco_as_in_the_model():
    """The Scherbot at rest is held against gravity (0.4759 N m per motor at home, the robot's
    docstring), moving adds 0.0176 N m s/rad times the motor's rate: MuJoCo agrees on both."""
    robot = _robot("scherbot")
    m = mujoco.MjModel.from_xml_string(build_robot_mjcf(robot))
    data = mujoco.MjData(m)
    index = mujoco_index(m, robot)
    home, zero = np.array([0.06, 0.08]), np.zeros(2)
    held = robot_kkt_torques(m, data, robot, index, home, zero, zero).tau
    assert held == pytest.approx([0.4759, -0.4759], abs=5e-5)
    xd = np.array([0.2, -0.1])
    moving = robot_kkt_torques(m, data, robot, index, home, xd, zero)
    m0 = mujoco.MjModel.from_xml_string(build_robot_mjcf(robot))
    m0.dof_damping[:] = 0.0  # the same model without friction
    frictionless = robot_kkt_torques(m0, mujoco.MjData(m0), robot, index, home, xd, zero)
    qd_a = moving.qvel[index.actuated]
    assert np.abs(qd_a).min() > 0.1  # not vacuous: both motors turn
    assert np.allclose(moving.tau - frictionless.tau, 0.0176 * qd_a, rtol=1e-12, atol=1e-15)
    assert np.allclose(moving.tau, robot.inverse_dynamics(home, xd, zero).tau, rtol=1e-12, atol=1e-15)


def test_assembled_state_rates_are_the_models(rng):
    """MuJoCo's Jacobians give the joint rates of the model's K qd = [0; xd] (an identity of two
    independent kinematics)."""
    robot = _robot("symmetric_3rrr")
    m = mujoco.MjModel.from_xml_string(build_robot_mjcf(robot))
    data = mujoco.MjData(m)
    index = mujoco_index(m, robot)
    t, x, xd, xdd = random_motion(robot, rng, samples=9)
    motion = robot.joint_motion(x, xd, xdd)
    for k in range(len(t)):
        _, v = robot_assembled_state(m, data, robot, index, x[k], xd[k])
        assert np.allclose(v[index.dof], motion.qd[k], rtol=1e-12, atol=1e-14)


# ---- MuJoCo driven by the model's efforts -----------------------------------------------------
@pytest.mark.parametrize("name", ["symmetric_3rrr", "decoupled_3rrr"])
def test_mujoco_driven_by_the_models_torques_tracks_the_3rrrs(name, rng):
    """Feedforward alone: the model's efforts on RK4's stages drive MuJoCo along a random
    singularity-free trajectory of 2 s within 1e-6 m and 1e-6 rad (measured: 1e-12 .. 6e-10 m,
    1e-11 .. 1.3e-8 rad)."""
    robot = _robot(name)
    t, x, xd, xdd = random_motion(robot, rng)
    run = simulate_robot(robot, t, x, xd, xdd)
    assert run.completed and len(run.time) == 10001
    assert run.peak_position_error < 1e-6 and run.peak_angle_error < 1e-6
    assert np.nanmax(run.closure_error) < 1e-9
    assert np.abs(run.tau).max() > 0.05  # not vacuous: the motors work
    assert "peak |phi - phi_plan|" in repr(run)


def test_mujoco_driven_by_the_models_torques_tracks_the_scherbot_under_gravity(rng):
    """The five-bar with gravity on: P within 1e-4 m over 2 s by the model's torques alone, and
    the open-loop instability issue 23 measured is real (the error grows about 8/s, by more than
    100x from 1 s to 2 s; measured 2200x, e^(7.7 t)): a stated joint PD (200 N m/rad, 5 N m s/rad)
    about the planned joint motion holds P within 1e-8 m (measured 7e-11 m)."""
    robot = _robot("scherbot")
    t, x, xd, xdd = random_motion(robot, rng)
    open_loop = simulate_robot(robot, t, x, xd, xdd)
    assert open_loop.completed
    assert open_loop.peak_position_error < 1e-4  # measured 1.3e-5 m
    e = open_loop.position_error
    assert e[-1] > 100 * e[5000] > 0  # e^(7.7 x 1 s): the diverging mode of the linearisation
    assert np.abs(open_loop.tau_model).max() > 0.3  # gravity loads the motors
    pd = simulate_robot(robot, t, x, xd, xdd, feedback=(200.0, 5.0))
    assert pd.completed and pd.peak_position_error < 1e-8
    assert np.abs(pd.tau - pd.tau_model).max() < 1e-5  # the PD corrects rounding only (8e-7 N m)


def test_simulate_robot_refuses_bad_input():
    robot = _robot("scherbot")
    t = np.array([0.0, 1.0])
    x = np.array([[0.06, 0.08], [0.06, 0.08]])
    z = np.zeros_like(x)
    with pytest.raises(InputError, match="strictly increasing"):
        simulate_robot(robot, [0.0, 0.0], x, z, z)
    with pytest.raises(InputError, match=r"must have shape \(2, 2\)"):
        simulate_robot(robot, t, x[:1], z, z)
    with pytest.raises(InputError, match="feedback gains must be finite and >= 0"):
        simulate_robot(robot, t, x, z, z, feedback=(-1.0, 0.0))


def test_the_api_takes_a_robot_file_path():
    """build_robot_mjcf and simulate_robot take the file's path as well as its Robot."""
    path = ROBOTS / "scherbot.toml"
    assert build_robot_mjcf(path) == build_robot_mjcf(_robot("scherbot"))
    t = np.array([0.0, 0.01])
    x = np.array([[0.06, 0.08], [0.06, 0.08]])
    run = simulate_robot(str(path), t, x, np.zeros_like(x), np.zeros_like(x))
    assert (
        run.robot == "scherbot" and run.completed and run.peak_position_error < 1e-9
    )  # held at rest (4e-11 m: the soft connect)


def test_a_3prr_with_prismatic_actuators_in_mujoco(tmp_path, rng):
    """Slides in the MJCF: the 3-PRR of tests/test_robots_pinocchio.py (prismatic actuators, two
    carriages with turned frames, gravity, 2 N s/m viscous friction) has MuJoCo's KKT efforts
    equal to the model's at random regular states, and MuJoCo driven by them tracks its motion."""
    path = tmp_path / "3prr.toml"
    path.write_text(pytest.importorskip("test_robots_pinocchio").PRR)
    robot = load_robot(path)
    m = mujoco.MjModel.from_xml_string(build_robot_mjcf(robot))
    assert sorted(m.jnt_type.tolist()).count(mujoco.mjtJoint.mjJNT_SLIDE) == 3
    data = mujoco.MjData(m)
    index = mujoco_index(m, robot)
    t, x, xd, xdd = random_motion(robot, rng, samples=21, amplitude=(0.01, 0.01, 0.05))
    theirs = np.array(
        [robot_kkt_torques(m, data, robot, index, *s).tau for s in zip(x, xd, xdd, strict=True)]
    )
    ours = robot.inverse_dynamics(x, xd, xdd).tau
    assert np.abs(theirs).max() > 1.0  # not vacuous: gravity and friction on the carriages (N)
    assert (np.abs(ours - theirs).max(-1) / np.abs(theirs).max(-1)).max() < RTOL
    run = simulate_robot(robot, t[:6], x[:6], xd[:6], xdd[:6])  # 0.5 s
    assert run.completed and run.peak_position_error < 1e-6 and run.peak_angle_error < 1e-6
