"""Every robot of examples/robots/ against an independent engine: its spanning tree in Pinocchio.

:func:`build_pinocchio` builds the tree of any robot description in Pinocchio (revolute joints
about z, prismatic ones along their axis, fixed bodies merged into their parent's joint, gravity
the file's) with a frame at every named point. :class:`PinocchioRobot` then solves the
constrained inverse dynamics per sample with Pinocchio alone, from the joint angles of the
package's inverse geometry (checked: the closures vanish in Pinocchio):

    K v = [0; t],  K = [Jc; Jx] (cut points' and task frame's Jacobians, LOCAL_WORLD_ALIGNED),
    K a = [-drift_c; xdd - drift_x] (drifts: classical accelerations at a = 0),
    rnea(q, v, a) = S^T tau + Jc^T mu   (the KKT system, n x n), plus the file's friction.

``benchmarks/bench_robots.py`` imports this module as the baseline it times.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from decoupled_rrr.robots import load_robot
from decoupled_rrr.robots.description import JointType

pin = pytest.importorskip("pinocchio")

ROBOTS = Path(__file__).resolve().parents[1] / "examples" / "robots"
RTOL = 1e-9


def _se3(x=0.0, y=0.0, angle=0.0):
    c, s = np.cos(angle), np.sin(angle)
    return pin.SE3(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), np.array([x, y, 0.0]))


def build_pinocchio(robot):
    """(model, index of each coordinate of q in Pinocchio's q, frame id of each body's named points).

    Pinocchio's joint frame of a body is at the joint (its point r_c), so the body's own frame is
    that joint frame moved by -r_c; a fixed body hangs on its parent's joint at its placement."""
    d, tree = robot.description, robot.model.tree
    model = pin.Model()
    model.gravity.linear = np.array([*d.gravity, 0.0])
    where = {"base": (0, pin.SE3.Identity())}  # body -> (Pinocchio joint, the body's frame in it)
    coordinate = {}
    for link in tree.links:
        name = tree.names[link.body]
        jid, M = where[tree.names[link.parent]]
        rpx, rpy = link.r_parent
        rcx, rcy = link.r_child
        if link.kind is JointType.FIXED:
            where[name] = (jid, M * _se3(rpx, rpy, link.angle) * _se3(-rcx, -rcy))
        else:
            if link.kind is JointType.REVOLUTE:
                joint, place = pin.JointModelRZ(), M * _se3(rpx, rpy)
            else:
                c, s = np.cos(-link.angle), np.sin(-link.angle)
                ax, ay = link.axis
                joint = pin.JointModelPrismaticUnaligned(np.array([c * ax - s * ay, s * ax + c * ay, 0.0]))
                place = M * _se3(rpx, rpy, link.angle)
            jid = model.addJoint(jid, joint, place, link.joint)
            coordinate[link.coordinate] = model.joints[jid].idx_q
            where[name] = (jid, _se3(-rcx, -rcy))
        body = d.body(name)
        side = 0.5 * body.inertia + 1e-6  # out-of-plane inertia: any valid value (joints turn about z only)
        inertia = pin.Inertia(body.mass, np.array([*body.com, 0.0]), np.diag([side, side, body.inertia]))
        model.appendBodyToJoint(where[name][0], inertia, where[name][1])
    frames = {}
    for b in d.bodies:
        jid, M = where[b.name]
        for p, (x, y) in b.points:
            frames[(b.name, p)] = model.addFrame(
                pin.Frame(f"{b.name}.{p}", jid, M * _se3(x, y), pin.FrameType.OP_FRAME)
            )
    return model, np.array([coordinate[k] for k in range(tree.n)]), frames


class PinocchioRobot:
    """A robot's constrained inverse dynamics in Pinocchio, per sample (module docstring)."""

    def __init__(self, robot):
        self.robot = robot
        self.model, self.index, self.frames = build_pinocchio(robot)
        self.data = self.model.createData()
        d = robot.description
        self.cuts = [
            (self.frames[(j.parent, j.parent_point)], self.frames[(j.child, j.child_point)]) for j in d.loops
        ]
        self.task = self.frames[(d.task.body, d.task.point)]
        self.angle = None  # any frame of the angle body gives its angular velocity
        if d.task.angle_body is not None:
            self.angle = self.frames[(d.task.angle_body, d.body(d.task.angle_body).point_names[0])]
        self.actuated = self.index[robot.model.tree.actuated]
        self.lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def _q(self, q):
        out = np.zeros(self.model.nq)
        out[self.index] = q
        return out

    def closures(self, q) -> np.ndarray:
        """The cut points' distances in Pinocchio (m), (m,)."""
        m, d = self.model, self.data
        pin.framesForwardKinematics(m, d, self._q(q))
        return np.concatenate([(d.oMf[c].translation - d.oMf[p].translation)[:2] for p, c in self.cuts])

    def _K(self, qp):
        m, d = self.model, self.data
        pin.computeJointJacobians(m, d, qp)
        pin.updateFramePlacements(m, d)
        J = lambda f: pin.getFrameJacobian(m, d, f, self.lwa)  # noqa: E731
        rows = [(J(c) - J(p))[:2] for p, c in self.cuts] + [J(self.task)[:2]]
        if self.angle is not None:
            rows.append(J(self.angle)[5:6])
        return np.concatenate(rows)

    def _drift(self):
        m, d = self.model, self.data
        a = lambda f: pin.getFrameClassicalAcceleration(m, d, f, self.lwa)  # noqa: E731
        rows = [(a(c).linear - a(p).linear)[:2] for p, c in self.cuts] + [a(self.task).linear[:2]]
        if self.angle is not None:
            rows.append([a(self.angle).angular[2]])
        return np.concatenate(rows)

    def inverse_dynamics(self, q, xd, xdd) -> np.ndarray:
        """tau (N, d) (friction included) from tree angles q (N, n) and the task motion (N, d)."""
        m, d = self.model, self.data
        tree = self.robot.model.tree
        nv = m.nv
        out = np.empty((len(q), tree.d))
        kkt = np.zeros((nv, nv))
        kkt[self.actuated, np.arange(tree.d)] = 1.0
        for k in range(len(q)):
            qp = self._q(q[k])
            K = self._K(qp)
            Kinv = np.linalg.inv(K)
            rhs = np.zeros(nv)
            rhs[tree.m :] = xd[k]
            v = Kinv @ rhs
            pin.forwardKinematics(m, d, qp, v, np.zeros(nv))
            rhs = -self._drift()
            rhs[tree.m :] += xdd[k]
            a = Kinv @ rhs
            kkt[:, tree.d :] = K[: tree.m].T
            sol = np.linalg.solve(kkt, pin.rnea(m, d, qp, v, a))
            out[k] = sol[: tree.d] + self.robot.model.friction(v[self.actuated])
        return out


def regular_states(robot, rng, n, *, spread, min_ratio=0.1, candidates=400):
    """n random task states (x, xd, xdd) (n, d) reachable and away from both singularities: the
    Type 2 ratio >= min_ratio, the Type 1 ratio (of the n x n matrix K, small even when regular)
    >= min_ratio times its value at home."""
    home = np.asarray(robot.description.home)
    type1_home = robot.singularities(home)["type1"]
    out = []
    for _ in range(candidates):
        x = home + rng.uniform(-1, 1, robot.dof) * spread
        try:
            s = robot.singularities(x)
        except ValueError:
            continue
        if s["type1"] >= min_ratio * type1_home and s["type2"] >= min_ratio:
            out.append(x)
        if len(out) == n:
            break
    X = np.array(out)
    scale = np.array([0.3, 0.3, 3.0][: robot.dof])
    return X, rng.normal(0, 1, X.shape) * scale, rng.normal(0, 1, X.shape) * 10 * scale


SPREAD = {"scherbot": [0.1, 0.1], "symmetric_3rrr": [0.08, 0.08, 0.6], "decoupled_3rrr": [0.3, 0.2, np.pi]}


@pytest.mark.parametrize("name", sorted(SPREAD))
def test_torques_equal_pinocchio_kkt(name, rng):
    """Random regular states of each robot: tau of the general model = Pinocchio's KKT on its tree."""
    robot = load_robot(ROBOTS / f"{name}.toml")
    X, Xd, Xdd = regular_states(robot, rng, 25, spread=np.array(SPREAD[name]))
    assert len(X) == 25  # not vacuous: the states exist
    ours = robot.inverse_dynamics(X, Xd, Xdd, fast=False)
    pr = PinocchioRobot(robot)
    assert max(np.abs(pr.closures(q)).max() for q in ours.q) < 1e-12
    theirs = pr.inverse_dynamics(ours.q, Xd, Xdd)
    scale = np.abs(theirs).max(-1, keepdims=True)
    assert (np.abs(ours.tau - theirs) / scale).max() < RTOL
    assert np.abs(theirs).max() > 1e-2  # not vacuous: the torques are not all zero


def test_gravity_and_friction_reach_pinocchio():
    """The five-bar at rest is held against gravity alone, and moving adds the viscous friction: both
    as Pinocchio."""
    robot = load_robot(ROBOTS / "scherbot.toml")
    x = np.array([[0.06, 0.08], [0.03, 0.1]])
    zero = np.zeros_like(x)
    pr = PinocchioRobot(robot)
    held = robot.inverse_dynamics(x, zero, zero)
    assert np.allclose(held.tau, pr.inverse_dynamics(held.q, zero, zero), rtol=1e-10, atol=1e-12)
    assert np.abs(held.tau).max(-1).min() > 0.4  # gravity loads the motors at both poses
    xd = np.array([[0.2, -0.1], [0.0, 0.3]])
    moving = robot.inverse_dynamics(x, xd, zero)
    assert np.allclose(moving.tau, pr.inverse_dynamics(moving.q, xd, zero), rtol=1e-10, atol=1e-12)


PRR = """
[robot]
name = "3prr"
source = "a test robot: three sliders at 120 deg, distal links of 0.25 m, a triangular platform"
[base]
points = { O1 = [0.0, 0.3], O2 = [-0.2598076211353316, -0.15], O3 = [0.2598076211353316, -0.15] }
[bodies.carriage1]
points = { pin = [0.0, 0.0] }
mass = 0.3
com = [0.0, 0.0]
inertia = 1e-4
[bodies.carriage2]
points = { pin = [0.0, 0.0] }
mass = 0.3
com = [0.0, 0.0]
inertia = 1e-4
[bodies.carriage3]
points = { pin = [0.0, 0.0] }
mass = 0.3
com = [0.0, 0.0]
inertia = 1e-4
[bodies.distal1]
length = 0.25
mass = 0.2
com = [0.12, 0.0]
inertia = 1e-3
[bodies.distal2]
length = 0.25
mass = 0.2
com = [0.12, 0.0]
inertia = 1e-3
[bodies.distal3]
length = 0.25
mass = 0.2
com = [0.12, 0.0]
inertia = 1e-3
[bodies.platform]
mass = 0.5
com = [0.01, 0.0]
inertia = 9e-4
[bodies.platform.points]
c = [0.0, 0.0]
B1 = [0.0, 0.06]
B2 = [-0.05196152422706632, -0.03]
B3 = [0.05196152422706632, -0.03]
[joints.s1]
type = "prismatic"
parent = "base.O1"
child = "carriage1.pin"
axis = [1.0, 0.0]
actuated = true
viscous = 2.0
[joints.r1]
type = "revolute"
parent = "carriage1.pin"
child = "distal1.start"
[joints.p1]
type = "revolute"
parent = "distal1.end"
child = "platform.B1"
[joints.s2]
type = "prismatic"
parent = "base.O2"
child = "carriage2.pin"
axis = [-0.5, 0.8660254037844386]
angle_deg = 120.0
actuated = true
[joints.r2]
type = "revolute"
parent = "carriage2.pin"
child = "distal2.start"
[joints.s3]
type = "prismatic"
parent = "base.O3"
child = "carriage3.pin"
axis = [-0.5, -0.8660254037844386]
angle_deg = 240.0
actuated = true
[joints.r3]
type = "revolute"
parent = "carriage3.pin"
child = "distal3.start"
[joints.B2]
type = "revolute"
parent = "distal2.end"
child = "platform.B2"
closes_loop = true
[joints.B3]
type = "revolute"
parent = "distal3.end"
child = "platform.B3"
closes_loop = true
[gravity]
vector = [0.0, -9.81]
[task]
point = "platform.c"
angle = "platform"
[home]
x = 0.0
y = 0.0
phi_deg = 10.0
[working_modes]
default = "a"
a = { r1 = -1, r2 = -1, r3 = -1 }
"""


def test_a_3prr_with_prismatic_actuators(tmp_path, rng):
    """A 3-PRR (prismatic actuators, one with a turned frame, gravity, viscous friction in N s/m):
    its inverse geometry by the PR dyads closes the loops, and its forces equal Pinocchio's."""
    path = tmp_path / "3prr.toml"
    path.write_text(PRR)
    robot = load_robot(path)
    assert robot.model.tree.n == 7 and robot.model.tree.m == 4
    X, Xd, Xdd = regular_states(robot, rng, 10, spread=np.array([0.03, 0.03, 0.2]), min_ratio=0.05)
    assert len(X) == 10
    ours = robot.inverse_dynamics(X, Xd, Xdd)
    assert np.abs(robot.model.closures(ours.q)).max() < 1e-12
    task = robot.model.task(ours.q)
    assert np.allclose(task[:, :2], X[:, :2], atol=1e-13) and np.allclose(np.cos(task[:, 2] - X[:, 2]), 1.0)
    sines = robot.model.mode_sines(ours.q, ["r1", "r2", "r3"])
    assert (sines < 0).all()  # the working mode's branch of every PR dyad
    theirs = PinocchioRobot(robot).inverse_dynamics(ours.q, Xd, Xdd)
    assert (np.abs(ours.tau - theirs).max(-1) / np.abs(theirs).max(-1)).max() < RTOL
    # the carriage's frame left at 0 deg while it slides at 240 deg: sin(r3) no longer splits the branches
    path.write_text(PRR.replace("angle_deg = 240.0\n", ""))
    with pytest.raises(ValueError, match="sign at joint 'r3' does not tell the dyad's two branches apart"):
        load_robot(path)
