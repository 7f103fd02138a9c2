"""Robots other tools load: the URDF and its closures' sidecar in Pinocchio, the ROS 2 trajectory.

The URDF (:mod:`decoupled_rrr.formats.urdf`) is checked against an independent engine: Pinocchio
builds the spanning tree from the URDF text alone, its rigid constraints from the sidecar YAML
alone (``pinocchio.RigidConstraintModel``, ``CONTACT_3D`` between each pair of closure frames, as
Gepetto's toolbox-parallel-robots builds them), and its constrained forward dynamics
(``pinocchio.constraintDynamics``) driven by the toolkit's torques must give back the joint
accelerations the toolkit planned, on a regular trajectory (away from both singularities).
"""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from decoupled_rrr.errors import InputError
from decoupled_rrr.formats.plans import read_plan
from decoupled_rrr.formats.ros2 import JointTrajectory, duration, trajectory_yaml
from decoupled_rrr.formats.urdf import closures_yaml, robot_urdf, sidecar_path
from decoupled_rrr.robots import Robot, load_robot, robot_from_design

pin = pytest.importorskip("pinocchio")

ROBOTS = Path(__file__).resolve().parents[1] / "examples" / "robots"
EXAMPLES = ROBOTS.parent
CLI = [sys.executable, "-m", "decoupled_rrr"]


def run(*args, cwd):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    return subprocess.run(
        [*CLI, *map(str, args)], cwd=cwd, env=env, capture_output=True, text=True, timeout=300
    )


def regular_motion(robot, amplitude, *, n=30):
    """A smooth closed motion around the robot's home over 1 s: x = home + a sin(2 pi t + phase),
    with its exact rates and accelerations, (n, d) each."""
    home = np.asarray(robot.description.home)
    t = np.linspace(0.0, 1.0, n)[:, None]
    w, phase = 2 * np.pi, np.arange(robot.dof) * 0.7
    a = np.asarray(amplitude)
    return (
        home + a * np.sin(w * t + phase),
        a * w * np.cos(w * t + phase),
        -a * w * w * np.sin(w * t + phase),
    )


class PinocchioExport:
    """A robot's URDF and sidecar read by Pinocchio alone (module docstring)."""

    def __init__(self, urdf: str, sidecar: str):
        self.model = pin.buildModelFromXML(urdf)
        side = yaml.safe_load(sidecar)
        self.side = side
        self.model.gravity.linear = np.array(side["gravity"], dtype=float)
        self.constraints = pin.StdVec_RigidConstraintModel()
        for (f1, f2), kind in zip(side["closed_loop"], side["type"], strict=True):
            assert kind == "3D"
            a, b = (self.model.frames[self.model.getFrameId(f)] for f in (f1, f2))
            self.constraints.append(
                pin.RigidConstraintModel(
                    pin.ContactType.CONTACT_3D,
                    self.model,
                    a.parentJoint,
                    a.placement,
                    b.parentJoint,
                    b.placement,
                    pin.ReferenceFrame.LOCAL,
                )
            )
        self.data = self.model.createData()
        self.cdata = pin.StdVec_RigidConstraintData()
        for c in self.constraints:
            self.cdata.append(c.createData())
        pin.initConstraintDynamics(self.model, self.data, self.constraints, self.cdata)
        self.motors = [self.model.joints[self.model.getJointId(n)].idx_v for n in side["name_mot"]]

    def state(self, names, q, qd):
        """Pinocchio's (q, v) from the toolkit's q, qd (n,): a continuous joint's q is (cos, sin)."""
        m = self.model
        qp, v = np.zeros(m.nq), np.zeros(m.nv)
        for name, qk, qdk in zip(names, q, qd, strict=True):
            j = m.joints[m.getJointId(name)]
            if j.nq == 2:
                qp[j.idx_q : j.idx_q + 2] = np.cos(qk), np.sin(qk)
            else:
                qp[j.idx_q] = qk
            v[j.idx_v] = qdk
        return qp, v

    def gaps(self, qp) -> float:
        """The largest distance between paired closure frames (m)."""
        pin.framesForwardKinematics(self.model, self.data, qp)
        ids = [[self.model.getFrameId(f) for f in pair] for pair in self.side["closed_loop"]]
        return max(
            np.linalg.norm(self.data.oMf[a].translation - self.data.oMf[b].translation) for a, b in ids
        )

    def accelerations(self, qp, v, tau) -> np.ndarray:
        """Pinocchio's constrained forward dynamics: a (nv,) under the motors' efforts tau (d,)."""
        full = np.zeros(self.model.nv)
        full[self.motors] = tau
        prox = pin.ProximalSettings(1e-14, 1e-10, 200)
        return pin.constraintDynamics(self.model, self.data, qp, v, full, self.constraints, self.cdata, prox)

    def index(self, names):
        return [self.model.joints[self.model.getJointId(n)].idx_v for n in names]


CASES = {  # every robot file of examples/robots/, and the paper's robot built from its Design
    "decoupled_3rrr": (lambda: load_robot(ROBOTS / "decoupled_3rrr.toml"), [0.01, 0.01, 0.2]),
    "scherbot": (lambda: load_robot(ROBOTS / "scherbot.toml"), [0.02, 0.015]),
    "symmetric_3rrr": (lambda: load_robot(ROBOTS / "symmetric_3rrr.toml"), [0.02, 0.015, 0.2]),
    "paper": (lambda: Robot(robot_from_design()), [0.01, 0.01, 0.2]),
}


def test_every_robot_file_is_exported():
    """Not one robot only: each file of examples/robots/ goes through the Pinocchio check below."""
    files = {f.stem for f in ROBOTS.glob("*.toml")}
    assert files and files <= set(CASES), files - set(CASES)


@pytest.mark.parametrize("name", sorted(CASES))
def test_pinocchio_constrained_dynamics_of_the_urdf_gives_the_planned_accelerations(name):
    """The toolkit's torques (friction taken off: Pinocchio's dynamics has none) drive Pinocchio's
    model of the URDF and sidecar to the toolkit's joint accelerations, to 1e-8."""
    make, amplitude = CASES[name]
    robot = make()
    X, Xd, Xdd = regular_motion(robot, amplitude)
    s = robot.singularities(X)
    assert np.min(s["type2"]) > 0.1  # not vacuous: the motion stays regular
    ours = robot.inverse_dynamics(X, Xd, Xdd, fast=False)
    assert np.isfinite(ours.tau).all()
    pe = PinocchioExport(robot_urdf(robot), closures_yaml(robot))
    assert pe.side["name_mot"] == list(robot.actuated_names)
    assert pe.model.nv == robot.model.tree.n
    idx = pe.index(robot.coordinate_names)
    tau = ours.tau - robot.model.friction(ours.qd_a)
    worst = 0.0
    for k in range(len(X)):
        qp, v = pe.state(robot.coordinate_names, ours.q[k], ours.qd[k])
        assert pe.gaps(qp) < 1e-12  # the URDF's closure frames meet where the toolkit closes the loops
        a = pe.accelerations(qp, v, tau[k])
        worst = max(worst, np.abs(a[idx] - ours.qdd[k]).max() / np.abs(ours.qdd[k]).max())
    assert worst < 1e-8
    assert np.abs(ours.qdd).max() > 1.0 and np.abs(tau).max() > 1e-2  # not vacuous: it moves, under load


def test_prismatic_actuators_through_the_urdf(tmp_path):
    """A 3-PRR (sliders along turned axes, viscous friction in N s/m, gravity): the URDF's prismatic
    joints give back its planned accelerations in Pinocchio too."""
    from test_robots_pinocchio import PRR

    path = tmp_path / "3prr.toml"
    path.write_text(PRR)
    robot = load_robot(path)
    X, Xd, Xdd = regular_motion(robot, [0.003, 0.003, 0.02], n=12)
    assert np.min(robot.singularities(X)["type2"]) > 0.05
    ours = robot.inverse_dynamics(X, Xd, Xdd, fast=False)
    pe = PinocchioExport(robot_urdf(robot), closures_yaml(robot))
    idx = pe.index(robot.coordinate_names)
    tau = ours.tau - robot.model.friction(ours.qd_a)
    for k in range(len(X)):
        qp, v = pe.state(robot.coordinate_names, ours.q[k], ours.qd[k])
        assert pe.gaps(qp) < 1e-12
        a = pe.accelerations(qp, v, tau[k])
        assert np.abs(a[idx] - ours.qdd[k]).max() < 1e-8 * np.abs(ours.qdd[k]).max()
    assert np.abs(ours.qdd).max() > 0.05 and 'type="prismatic"' in robot_urdf(robot)  # not vacuous


def test_a_wrong_torque_gives_other_accelerations():
    """The check can fail: the Scherbot's torques with 1 % off one motor miss the planned qdd."""
    robot = load_robot(ROBOTS / "scherbot.toml")
    X, Xd, Xdd = regular_motion(robot, [0.02, 0.015], n=3)
    ours = robot.inverse_dynamics(X, Xd, Xdd)
    pe = PinocchioExport(robot_urdf(robot), closures_yaml(robot))
    qp, v = pe.state(robot.coordinate_names, ours.q[1], ours.qd[1])
    tau = (ours.tau - robot.model.friction(ours.qd_a))[1] * np.array([1.01, 1.0])
    a = pe.accelerations(qp, v, tau)[pe.index(robot.coordinate_names)]
    assert np.abs(a - ours.qdd[1]).max() > 1e-3


def test_the_urdf_holds_the_files_inertias_limits_and_actuators():
    """Pinocchio reads back each body's mass, centre of mass and axial inertia, the limits and
    friction of the actuated joints; the sidecar is in Gepetto's form."""
    robot = load_robot(ROBOTS / "symmetric_3rrr.toml")
    text = robot_urdf(robot)
    model = pin.buildModelFromXML(text)
    d = robot.description
    total = sum(b.mass for b in d.bodies)
    data = model.createData()
    pin.computeTotalMass(model, data)
    assert data.mass[0] == pytest.approx(total, rel=1e-14)
    for j in d.actuated:
        jm = model.joints[model.getJointId(j.name)]
        assert model.effortLimit[jm.idx_v] == j.effort_limit
        assert model.velocityLimit[jm.idx_v] == j.speed_limit
        assert model.damping[jm.idx_v] == j.viscous
    # proximal1 hangs on q11 at its start: its inertia about the joint = I + m (L/2)^2
    inertia = model.inertias[model.getJointId("q11")]
    p1 = d.body("proximal1")
    assert inertia.mass == p1.mass
    assert inertia.inertia[2, 2] == pytest.approx(p1.inertia, rel=1e-14)
    assert np.allclose(inertia.lever, [*p1.com, 0.0])
    assert text.count("<transmission ") == 3
    side = yaml.safe_load(closures_yaml(robot))
    assert side["closed_loop"] == [["B2_child", "B2_parent"], ["B3_child", "B3_parent"]]
    assert side["type"] == ["3D", "3D"] and side["name_mot"] == ["q11", "q12", "q13"]


def test_sidecar_path():
    assert sidecar_path("out/robot.urdf") == Path("out/robot.closures.yaml")
    assert sidecar_path("robot.xml") == Path("robot.xml.closures.yaml")


# ---- the ROS 2 trajectory -----------------------------------------------------------------------


@pytest.fixture(scope="module")
def plans(tmp_path_factory):
    """A plan folder of the paper's robot (Case 2) and one of the Scherbot crossing its singularity."""
    tmp = tmp_path_factory.mktemp("plans")
    p = run("plan", "--output", "case2", cwd=tmp)
    assert p.returncode == 0, p.stderr
    p = run(
        "plan",
        "--robot",
        ROBOTS / "scherbot.toml",
        "--spec",
        EXAMPLES / "scherbot_crossing.toml",
        "--output",
        "scherbot",
        cwd=tmp,
    )
    assert p.returncode == 0, p.stderr
    return tmp


def _check_message(msg, names, time, columns):
    """The message holds ``names`` and, point by point, exactly the plan's ``columns``."""
    assert msg["joint_names"] == names
    assert msg["header"]["stamp"] == {"sec": 0, "nanosec": 0}
    points = msg["points"]
    assert len(points) == len(time)
    fields = {"positions", "velocities", "accelerations", "effort", "time_from_start"}
    assert all(set(p) == fields for p in points)  # a JointTrajectoryPoint's fields, all of them
    stamps = np.array([p["time_from_start"]["sec"] * 10**9 + p["time_from_start"]["nanosec"] for p in points])
    assert (np.diff(stamps) > 0).all()  # strictly increasing, as the controller needs
    assert all(0 <= p["time_from_start"]["nanosec"] < 10**9 for p in points)
    assert np.abs(stamps * 1e-9 - time).max() <= 0.5e-9
    for key, values in columns.items():
        assert np.array_equal(np.array([p[key] for p in points]), values), key


def test_export_trajectory_of_the_papers_plan(plans):
    """The paper's Case 2: the three actuated angles, their rates, accelerations and torques as
    the plan folder reads back, every sample."""
    out = plans / "case2.yaml"
    p = run("export-trajectory", "--plan", "case2", "--format", "ros2", "--output", out, cwd=plans)
    assert p.returncode == 0, p.stderr
    plan = read_plan(plans / "case2")
    dyn = plan.dynamics
    msg = yaml.safe_load(out.read_text())
    cols = {"positions": dyn.q, "velocities": dyn.qd, "accelerations": dyn.qdd, "effort": dyn.tau}
    _check_message(msg, ["q11", "q12", "q13"], plan.trajectory.time, cols)
    assert np.abs(dyn.tau).max() > 0.1 and len(plan.trajectory.time) > 100  # not vacuous


def test_export_trajectory_of_a_robot_plan(plans):
    """A Scherbot plan through its Type 2 singularity: the columns of its trajectory.csv, read here
    by the csv module, are the message's."""
    p = run("export-trajectory", "--plan", "scherbot", "--output", "-", cwd=plans)
    assert p.returncode == 0, p.stderr
    msg = yaml.safe_load(p.stdout)
    with open(plans / "scherbot" / "trajectory.csv", newline="") as f:
        rows = list(csv.DictReader(f))

    def col(*names):
        return np.array([[float(r[n]) for n in names] for r in rows])

    cols = {
        "positions": col("q11_rad", "q12_rad"),
        "velocities": col("q11d_rad_s", "q12d_rad_s"),
        "accelerations": col("q11dd_rad_s2", "q12dd_rad_s2"),
        "effort": col("tau1_Nm", "tau2_Nm"),
    }
    _check_message(msg, ["q11", "q12"], col("time_s")[:, 0], cols)
    assert np.abs(cols["effort"]).max() > 0.1


def test_a_robot_plan_with_an_unbounded_effort_is_refused_naming_the_sample(plans, tmp_path):
    import shutil

    bad = tmp_path / "bad"
    shutil.copytree(plans / "scherbot", bad)
    lines = (bad / "trajectory.csv").read_text().splitlines()
    header = lines[0].split(",")
    row = lines[5].split(",")
    row[header.index("tau2_Nm")] = "inf"
    lines[5] = ",".join(row)
    (bad / "trajectory.csv").write_text("\n".join(lines) + "\n")
    p = run("export-trajectory", "--plan", bad, "--output", tmp_path / "x.yaml", cwd=tmp_path)
    assert p.returncode == 2
    assert len(p.stderr.strip().splitlines()) == 1
    assert "sample 4" in p.stderr and "effort" in p.stderr, p.stderr
    assert not (tmp_path / "x.yaml").exists()


def test_durations_and_samples_within_a_nanosecond():
    """time_from_start: sec and nanosec, carried; two samples in the same nanosecond are one point;
    a time going back is refused."""
    assert duration(0.0) == (0, 0) and duration(2.25) == (2, 250_000_000)
    assert duration(0.9999999999) == (1, 0)
    z = np.zeros((3, 1))
    traj = JointTrajectory(("q",), np.array([0.0, 0.5, 0.5 + 1e-12]), z, z, z, z)
    assert len(yaml.safe_load(trajectory_yaml(traj))["points"]) == 2
    back = JointTrajectory(("q",), np.array([0.0, 0.5, 0.4]), z, z, z, z)
    with pytest.raises(InputError, match="sample 2"):
        trajectory_yaml(back)


# ---- the command line ---------------------------------------------------------------------------


@pytest.mark.parametrize("command", ["export-urdf", "export-trajectory"])
def test_help(command, tmp_path):
    p = run(command, "--help", cwd=tmp_path)
    assert p.returncode == 0 and "Example" in p.stdout and "--output" in p.stdout


def test_export_urdf_writes_the_urdf_and_its_sidecar(tmp_path):
    """The files written are the library's text; Pinocchio loads the paper's robot's URDF too."""
    p = run("export-urdf", "--robot", ROBOTS / "symmetric_3rrr.toml", "--output", "sym.urdf", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    robot = load_robot(ROBOTS / "symmetric_3rrr.toml")
    assert (tmp_path / "sym.urdf").read_text() == robot_urdf(robot)
    assert (tmp_path / "sym.closures.yaml").read_text() == closures_yaml(robot)
    p = run("export-urdf", "--output", "paper.urdf", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    model = pin.buildModelFromUrdf(str(tmp_path / "paper.urdf"))
    assert model.nv == 7 and model.nq == 14  # seven continuous joints: (cos, sin) each
    assert yaml.safe_load((tmp_path / "paper.closures.yaml").read_text())["name_mot"] == ["q11", "q12", "q13"]


@pytest.mark.parametrize(
    "args, message",
    [
        (["export-urdf", "--robot", "missing.toml", "--output", "a.urdf"], "missing.toml"),
        (["export-urdf", "--output", "-"], "standard output"),
        (
            ["export-urdf", "--robot", ROBOTS / "scherbot.toml", "--design", "d.toml", "--output", "a.urdf"],
            "exclude each other",
        ),
        (["export-trajectory", "--plan", "nowhere", "--output", "a.yaml"], "nowhere does not exist"),
        (["export-trajectory", "--plan", ".", "--format", "ros1", "--output", "a.yaml"], "ros1"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(args, message, tmp_path):
    p = run(*args, cwd=tmp_path)
    assert p.returncode == 2
    assert len(p.stderr.strip().splitlines()) == 1 and message in p.stderr, p.stderr
    assert not list(tmp_path.glob("a.*"))
