"""Robots other tools load: the URDF and its closures' sidecar in Pinocchio, the ROS 2 trajectory.

The URDF (:mod:`decoupled_rrr.formats.urdf`) is checked against an independent engine: Pinocchio
builds the spanning tree from the URDF text alone, its rigid constraints from the sidecar YAML
alone (``pinocchio.RigidConstraintModel``, ``CONTACT_3D`` between each pair of closure frames, as
Gepetto's toolbox-parallel-robots builds them), and its constrained forward dynamics
(``pinocchio.constraintDynamics``) driven by the toolkit's torques must give back the joint
accelerations the toolkit planned, on a regular trajectory (away from both singularities).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from decoupled_rrr.formats.urdf import closures_yaml, robot_urdf, sidecar_path
from decoupled_rrr.robots import Robot, load_robot, robot_from_design

pin = pytest.importorskip("pinocchio")

ROBOTS = Path(__file__).resolve().parents[1] / "examples" / "robots"
CLI = [sys.executable, "-m", "decoupled_rrr"]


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


CASES = {
    "scherbot": (lambda: load_robot(ROBOTS / "scherbot.toml"), [0.02, 0.015]),
    "symmetric_3rrr": (lambda: load_robot(ROBOTS / "symmetric_3rrr.toml"), [0.02, 0.015, 0.2]),
    "paper": (lambda: Robot(robot_from_design()), [0.01, 0.01, 0.2]),
}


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
