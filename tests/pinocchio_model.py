"""The 3-RRR decoupled robot built in Pinocchio: an independent oracle for the inverse dynamics.

Pinocchio is a test dependency only, so this builder lives beside the tests; the benchmark imports
it from here (``benchmarks/bench_dynamics.py`` puts ``tests/`` on ``sys.path``).

The closed-loop robot is cut into a kinematic TREE of 7 revolute joints about z0:

    universe -(q11 at O1)-> link 11 -(q21 - q11 at A1)-> link 21 -(phi - q21 at C)-> platform
    universe -(q12 at O2)-> link 12 -(q22 - q12 at A2)-> link 22        (its end must be C)
    universe -(q13 at O3)-> link 13 -(q23 - q13 at A3)-> link 23        (its end must be B3)

Each body frame has its x axis along the link (O_i A_i, A_i B_i, C B3), so a joint's angle is the
relative angle between consecutive links and the platform angle is q[0] + q[1] + q[2] = phi.
The two cuts give 4 loop-closure equations (x, y of end 22 - C and of end 23 - B3), with the
Jacobian Jc (4 x 7) taken from Pinocchio's frame Jacobians (LOCAL_WORLD_ALIGNED, linear x, y
rows). The constrained inverse dynamics is the square KKT system

    rnea(q, v, a) = M(q) a + h(q, v) = S^T tau + Jc^T mu,                 (7 equations)

solved for tau (3 actuators: joints q11, q12, q13) and mu (4 cut forces, N).

Joint rates come from Pinocchio alone: the platform twist t = [xd, yd, phid] of the frame at C
(end of leg 1's chain) and Jc v = 0 give the 7 x 7 system K v = [0; t], K = [Jc; Jp]; the
accelerations solve K a = [-drift_c; td - drift_p], the drifts being the classical accelerations
of the frames computed by ``forwardKinematics(q, v, 0)``. Only the joint ANGLES come from the
package (its ``inverse_geometry``), and :meth:`PinocchioRobot.constraint_residual` checks them.

Inertias: Pinocchio takes each body's rotational inertia about its centre of mass. For the links
that is I1_i, I2_i; for the platform, whose Ip is about C, it is Ip - mp (rp R)^2, which must be
>= 0 for a physical body: :func:`build_model` raises ``ValueError`` otherwise (random test designs
draw Ip >= mp (rp R)^2). The out-of-plane diagonal entries are set to Izz/2 + 1e-6 kg m^2 so that
the 3-D inertia is valid (triangle inequality); with every joint axis along z they do not enter.
Gravity is Pinocchio's default, along -z0, normal to the plane: it does no work in the plane and
gives no torque about the z joint axes (the paper's convention), so it is left on.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

try:
    import pinocchio as pin
except ImportError:  # pragma: no cover - the tests skip, the benchmark reports it
    pin = None

from decoupled_rrr.design import Design
from decoupled_rrr.geometry import inverse_geometry

__all__ = ["ACTUATED", "PinocchioRobot", "KKTResult", "build_model", "tree_positions"]

ACTUATED = (0, 3, 5)
"""Indices in q and v of the actuated joints q11, q12, q13 (joints are added leg by leg)."""


def _inertia(mass: float, com_x: float, izz: float):
    if izz < 0:
        raise ValueError(f"rotational inertia about the centre of mass must be >= 0, got {izz!r} kg m^2")
    side = 0.5 * izz + 1e-6
    return pin.Inertia(mass, np.array([com_x, 0.0, 0.0]), np.diag([side, side, izz]))


def _x(d: float):
    return pin.SE3(np.eye(3), np.array([d, 0.0, 0.0]))


@dataclass(frozen=True)
class KKTResult:
    """Pinocchio's constrained inverse dynamics over N samples.

    Attributes
    ----------
    tau : ndarray, shape (N, 3)
        Actuator torques, N m.
    mu : ndarray, shape (N, 4)
        Cut forces: (x, y) on end 22 at C, (x, y) on end 23 at B3, N.
    q, v, a : ndarray, shape (N, 7)
        Tree joint positions (rad), velocities (rad/s), accelerations (rad/s^2).
    """

    tau: np.ndarray
    mu: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray


def tree_positions(joints, phi) -> np.ndarray:
    """Tree joint angles from absolute angles: [q11, q21-q11, phi-q21, q12, q22-q12, q13, q23-q13].

    Parameters
    ----------
    joints : decoupled_rrr.geometry.Joints
        With ``q`` and ``q2`` of shape (N, 3).
    phi : array_like, shape (N,)

    Returns
    -------
    ndarray, shape (N, 7)
    """
    q1, q2 = np.atleast_2d(joints.q), np.atleast_2d(joints.q2)
    phi = np.atleast_1d(phi)
    return np.stack(
        [
            q1[:, 0],
            q2[:, 0] - q1[:, 0],
            phi - q2[:, 0],
            q1[:, 1],
            q2[:, 1] - q1[:, 1],
            q1[:, 2],
            q2[:, 2] - q1[:, 2],
        ],
        axis=-1,
    )


class PinocchioRobot:
    """Pinocchio model (description) and data (workspace) of one design. See the module docstring."""

    def __init__(self, design: Design):
        if pin is None:
            raise ImportError("pinocchio is not installed (pip install pin)")
        self.design = design
        self.model = build_model(design)
        self.data = self.model.createData()
        f = self.model.getFrameId
        self.frame_C, self.frame_B3 = f("C"), f("B3")
        self.frame_end2, self.frame_end3 = f("end22"), f("end23")
        self._lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        self._zero = np.zeros(self.model.nv)
        # workspaces: K = [Jc; Jp], the KKT matrix [S^T, Jc^T] (S^T fixed, Jc^T filled per sample)
        self._K = np.zeros((7, 7))
        self._rhs = np.zeros(7)
        self._kkt = np.zeros((7, 7))
        self._kkt[list(ACTUATED), [0, 1, 2]] = 1.0

    # --- kinematics -----------------------------------------------------------------------
    def _jacobians(self, q):
        """Fill self._K = [Jc; Jp] (7, 7) at q (also leaves the frame placements in data)."""
        m, d, lwa, K = self.model, self.data, self._lwa, self._K
        pin.computeJointJacobians(m, d, q)
        pin.updateFramePlacements(m, d)
        JC = pin.getFrameJacobian(m, d, self.frame_C, lwa)
        JB3 = pin.getFrameJacobian(m, d, self.frame_B3, lwa)
        K[0:2] = pin.getFrameJacobian(m, d, self.frame_end2, lwa)[:2] - JC[:2]
        K[2:4] = pin.getFrameJacobian(m, d, self.frame_end3, lwa)[:2] - JB3[:2]
        K[4:6] = JC[:2]  # platform twist at C: xd, yd
        K[6] = JC[5]  # phid
        return K

    def constraint_jacobian(self, q) -> np.ndarray:
        """Jc (4, 7): rows d/dt of (end22 - C)_x,y and (end23 - B3)_x,y."""
        return self._jacobians(np.asarray(q, dtype=float))[:4].copy()

    def constraint_residual(self, q) -> np.ndarray:
        """(end22 - C, end23 - B3) in the plane, shape (4,), m: zero when the tree is assembled."""
        m, d = self.model, self.data
        pin.framesForwardKinematics(m, d, np.asarray(q, dtype=float))
        p = {k: d.oMf[k].translation for k in (self.frame_C, self.frame_B3, self.frame_end2, self.frame_end3)}
        return np.concatenate(
            [(p[self.frame_end2] - p[self.frame_C])[:2], (p[self.frame_end3] - p[self.frame_B3])[:2]]
        )

    def platform_pose(self, q) -> np.ndarray:
        """[x_C, y_C, phi] of the platform frame at C, shape (3,) (phi from its rotation matrix)."""
        m, d = self.model, self.data
        pin.framesForwardKinematics(m, d, np.asarray(q, dtype=float))
        M = d.oMf[self.frame_C]
        return np.array([M.translation[0], M.translation[1], np.arctan2(M.rotation[1, 0], M.rotation[0, 0])])

    def _rates(self, q, t, td):
        """v, a at q, with self._K filled; see :meth:`joint_state`."""
        m, d, lwa, rhs = self.model, self.data, self._lwa, self._rhs
        Kinv = np.linalg.inv(self._jacobians(q))
        rhs[:4] = 0.0
        rhs[4:] = t
        v = Kinv @ rhs
        pin.forwardKinematics(m, d, q, v, self._zero)
        aC = pin.getFrameClassicalAcceleration(m, d, self.frame_C, lwa)
        aB3 = pin.getFrameClassicalAcceleration(m, d, self.frame_B3, lwa).linear
        a2 = pin.getFrameClassicalAcceleration(m, d, self.frame_end2, lwa).linear
        a3 = pin.getFrameClassicalAcceleration(m, d, self.frame_end3, lwa).linear
        lin = aC.linear
        rhs[0:2] = lin[:2] - a2[:2]
        rhs[2:4] = aB3[:2] - a3[:2]
        rhs[4:6] = td[:2] - lin[:2]
        rhs[6] = td[2] - aC.angular[2]
        return v, Kinv @ rhs

    def joint_state(self, q, t, td):
        """Tree velocities and accelerations (7,) from the platform twist t and its derivative td.

        Solves [Jc; Jp] v = [0; t] and [Jc; Jp] a = [-drift_c; td - drift_p], the drifts being the
        classical accelerations of the frames at a = 0 (d(Jc)/dt v and d(Jp)/dt v). K is inverted
        once per sample and used for both right-hand sides.
        """
        return self._rates(
            np.asarray(q, dtype=float), np.asarray(t, dtype=float), np.asarray(td, dtype=float)
        )

    # --- dynamics -------------------------------------------------------------------------
    def kkt_torques(self, q, v, a, *, Jc=None):
        """(tau (3,), mu (4,)) from rnea(q, v, a) = S^T tau + Jc^T mu (Jc computed if not given)."""
        q = np.asarray(q, dtype=float)
        if Jc is None:
            Jc = self.constraint_jacobian(q)
        rhs = pin.rnea(self.model, self.data, q, np.asarray(v, dtype=float), np.asarray(a, dtype=float))
        self._kkt[:, 3:] = Jc.T
        sol = np.linalg.solve(self._kkt, rhs)
        return sol[:3], sol[3:]

    def mass_matrix(self, q) -> np.ndarray:
        """Joint-space mass matrix M(q) (7, 7) of the tree (crba, symmetrised)."""
        M = pin.crba(self.model, self.data, np.asarray(q, dtype=float))
        return np.triu(M) + np.triu(M, 1).T

    def kinetic_energy(self, q, v) -> float:
        """0.5 v^T M(q) v, J."""
        v = np.asarray(v, dtype=float)
        return 0.5 * float(v @ self.mass_matrix(q) @ v)

    def inverse_dynamics(self, x, xd, xdd) -> KKTResult:
        """Torques along a platform motion: x, xd, xdd of shape (N, 3) (or (3,)) as for the package.

        Joint angles from the package's inverse geometry (batched), everything else per sample in
        Pinocchio (it has no batch API).
        """
        x, xd, xdd = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (x, xd, xdd))
        Q = tree_positions(inverse_geometry(self.design, x), x[:, 2])
        n = len(x)
        tau, mu, V, A = np.empty((n, 3)), np.empty((n, 4)), np.empty((n, 7)), np.empty((n, 7))
        for k in range(n):
            V[k], A[k] = self._rates(Q[k], xd[k], xdd[k])
            tau[k], mu[k] = self.kkt_torques(Q[k], V[k], A[k], Jc=self._K[:4])
        return KKTResult(tau=tau, mu=mu, q=Q, v=V, a=A)


def build_model(design: Design):
    """The tree model (``pinocchio.Model``) of a design, with frames C, B3, end22, end23.

    Raises
    ------
    ValueError
        If the platform's inertia about its centre of mass, Ip - mp (rp R)^2, is negative.
    """
    if pin is None:
        raise ImportError("pinocchio is not installed (pip install pin)")
    d = design
    model = pin.Model()
    model.name = "decoupled_3rrr_tree"
    base = d.base
    RZ = pin.JointModelRZ
    for i in range(3):
        j1 = model.addJoint(
            0, RZ(), pin.SE3(np.eye(3), np.array([base[i, 0], base[i, 1], 0.0])), f"q1{i + 1}"
        )
        model.appendBodyToJoint(j1, _inertia(d.m1[i], d.r1[i] * d.L1[i], d.I1[i]), pin.SE3.Identity())
        j2 = model.addJoint(j1, RZ(), _x(d.L1[i]), f"q2{i + 1}")
        model.appendBodyToJoint(j2, _inertia(d.m2[i], d.r2[i] * d.L2[i], d.I2[i]), pin.SE3.Identity())
        if i == 0:
            jp = model.addJoint(j2, RZ(), _x(d.L2[0]), "phi_rel")
            rc = d.rp * d.R
            model.appendBodyToJoint(jp, _inertia(d.mp, rc, d.Ip - d.mp * rc**2), pin.SE3.Identity())
            model.addFrame(pin.Frame("C", jp, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
            model.addFrame(pin.Frame("B3", jp, _x(d.R), pin.FrameType.OP_FRAME))
        else:
            model.addFrame(pin.Frame(f"end2{i + 1}", j2, _x(d.L2[i]), pin.FrameType.OP_FRAME))
    idx_v = [model.joints[j].idx_v for j in range(1, model.njoints)]
    assert model.nv == 7 and idx_v == list(range(7)), idx_v
    return model
