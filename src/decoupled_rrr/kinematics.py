"""Kinematics: the matrices A and B of A t + B qd = 0, joint rates and their derivatives (Eq. 7).

With x = [x, y, phi], t = xdot = [xd, yd, phid] and q = [q11, q12, q13], the loop-closure
constraints are f_i = (|B_i - A_i|^2 - L2_i^2) / 2 = 0 with B_1 = B_2 = C, B_3 = C + R e(phi).
Their time derivative gives A t + B qd = 0 with

    A = [[u1x, u1y, 0], [u2x, u2y, 0], [u3x, u3y, R cross(e, u3)]],   u_i = B_i - A_i,
    B = diag(-L1_i cross(e_qi, u_i)),                               e_qi = (cos q1i, sin q1i).

B is diagonal, so qd_i = u_i . v_Bi / (L1_i cross(e_qi, u_i)), and each further derivative
follows from differentiating u_i . (v_Bi - v_Ai) = 0 once more (:func:`leg_rates`). These are
Eq. (7) of the paper leg by leg; :func:`joint_accelerations_eq7` evaluates Eq. (7) literally.

Arrays carry a leading sample axis: poses and twists ``(N, 3)``, matrices ``(N, 3, 3)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from . import checks
from .design import Design
from .errors import SingularityError
from .geometry import Joints, inverse_geometry
from .kernels.source import end_point_jerk, end_point_motion, leg_jerk, leg_rates

if TYPE_CHECKING:
    from collections.abc import Sequence

    from numpy.typing import ArrayLike

__all__ = [
    "JointMotion",
    "end_point_motion",
    "end_point_jerk",
    "leg_rates",
    "leg_jerk",
    "kinematic_matrices",
    "kinematic_matrices_rate",
    "joint_motion",
    "joint_accelerations_eq7",
    "platform_twist",
]


@dataclass(frozen=True)
class JointMotion:
    """Joint-space motion along a platform trajectory. Leading axes ``...`` are the samples'.

    Attributes
    ----------
    joints : Joints
        Inverse geometry (q, passive angles, elbows, leg ends).
    qd, qdd : ndarray, shape (..., 3)
        rad/s, rad/s^2.
    qddd : ndarray, shape (..., 3) or None
        rad/s^3, when the platform jerk was given.
    """

    joints: Joints
    qd: np.ndarray
    qdd: np.ndarray
    qddd: np.ndarray | None

    @property
    def q(self) -> np.ndarray:
        """The actuated angles q1i, shape (..., 3), rad (``joints.q``)."""
        return self.joints.q


def _split(arr):
    arr = np.asarray(arr, dtype=float)
    return arr[..., 0], arr[..., 1], arr[..., 2]


def joint_motion(
    design: Design,
    x: ArrayLike,
    xd: ArrayLike,
    xdd: ArrayLike,
    xddd: ArrayLike | None = None,
    *,
    joints: Joints | None = None,
    working: Sequence[int] | None = None,
) -> JointMotion:
    """Joint positions, rates, accelerations (and jerks) for a platform motion.

    Parameters
    ----------
    x, xd, xdd : array_like, shape (..., 3)
        Pose [x, y, phi], twist t = xd = [xd, yd, phid] and its derivative [xdd, ydd, phidd] (SI, rad).
    xddd : array_like, shape (..., 3), optional
        Platform jerk [xddd, yddd, phiddd]; gives ``qddd``.
    joints : Joints, optional
        Inverse geometry already computed for ``pose``.

    Examples
    --------
    >>> from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE
    >>> m = joint_motion(PAPER_DESIGN, PAPER_START_POSE, [0, 0, 1.0], [0, 0, 0])
    >>> A, B = kinematic_matrices(PAPER_DESIGN, PAPER_START_POSE)
    >>> bool(np.allclose(A @ [0, 0, 1.0] + B @ m.qd, 0))
    True
    """
    j = inverse_geometry(design, x, working=working) if joints is None else joints
    xd, xdd = checks.samples("xd", xd), checks.samples("xdd", xdd)
    if xddd is not None:
        xddd = checks.samples("xddd", xddd)
    L1 = np.asarray(design.L1)
    phi = np.asarray(x, dtype=float)[..., 2]
    twist, twist_rate, jerk = xd, xdd, xddd
    xd, yd, phid = _split(twist)
    xdd, ydd, phidd = _split(twist_rate)
    cp, sp = np.cos(phi), np.sin(phi)
    v3, a3 = end_point_motion(design.R, cp, sp, (xd, yd), (xdd, ydd), phid, phidd)
    vB = (np.stack([xd, xd, v3[0]], -1), np.stack([yd, yd, v3[1]], -1))
    aB = (np.stack([xdd, xdd, a3[0]], -1), np.stack([ydd, ydd, a3[1]], -1))
    u = j.B - j.A
    c, s = np.cos(j.q), np.sin(j.q)
    qd, qdd = leg_rates(L1, c, s, u[..., 0], u[..., 1], vB, aB)
    qddd = None
    if jerk is not None:
        xddd, yddd, phiddd = _split(jerk)
        j3 = end_point_jerk(design.R, cp, sp, (xddd, yddd), phid, phidd, phiddd)
        jB = (np.stack([xddd, xddd, j3[0]], -1), np.stack([yddd, yddd, j3[1]], -1))
        qddd = leg_jerk(L1, c, s, u[..., 0], u[..., 1], vB, aB, jB, qd, qdd)
    return JointMotion(joints=j, qd=qd, qdd=qdd, qddd=qddd)


def kinematic_matrices(
    design: Design, pose: ArrayLike, *, joints: Joints | None = None, working: Sequence[int] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The matrices A and B of A t + B qd = 0.

    Parameters
    ----------
    pose : array_like, shape (..., 3)

    Returns
    -------
    A, B : ndarray, shape (..., 3, 3)
        A in m (third column m^2: R cross(e, u3)), B diagonal in m^2.
    """
    j = inverse_geometry(design, pose, working=working) if joints is None else joints
    phi = np.asarray(pose, dtype=float)[..., 2]
    u = j.B - j.A
    ex, ey = np.cos(phi), np.sin(phi)
    A = np.zeros(u.shape[:-2] + (3, 3))
    A[..., :, 0] = u[..., 0]
    A[..., :, 1] = u[..., 1]
    A[..., 2, 2] = design.R * (ex * u[..., 2, 1] - ey * u[..., 2, 0])
    L1 = np.asarray(design.L1)
    c, s = np.cos(j.q), np.sin(j.q)
    B = np.zeros_like(A)
    idx = np.arange(3)
    B[..., idx, idx] = -L1 * (c * u[..., 1] - s * u[..., 0])
    return A, B


def kinematic_matrices_rate(design: Design, pose, xd, *, motion: JointMotion | None = None):
    """Time derivatives Adot, Bdot of the kinematic matrices along the motion (for Eq. 7).

    Returns
    -------
    Adot, Bdot : ndarray, shape (..., 3, 3)
    """
    t = np.asarray(xd, dtype=float)
    if motion is None:
        motion = joint_motion(design, pose, t, np.zeros_like(t))
    j, qd = motion.joints, motion.qd
    phi = np.asarray(pose, dtype=float)[..., 2]
    phid = t[..., 2]
    L1 = np.asarray(design.L1)
    u = j.B - j.A
    ex, ey = np.cos(phi), np.sin(phi)
    vB = np.stack([t[..., :2]] * 2 + [t[..., :2] + design.R * phid[..., None] * np.stack([-ey, ex], -1)], -2)
    c, s = np.cos(j.q), np.sin(j.q)
    vA = L1[:, None] * qd[..., None] * np.stack([-s, c], -1)
    w = vB - vA  # du/dt, shape (..., 3, 2)
    Ad = np.zeros(u.shape[:-2] + (3, 3))
    Ad[..., :, 0] = w[..., 0]
    Ad[..., :, 1] = w[..., 1]
    # d/dt [R cross(e, u3)] = R (cross(phid e_perp, u3) + cross(e, w3)), e_perp = (-ey, ex)
    Ad[..., 2, 2] = design.R * (
        phid * (-ey * u[..., 2, 1] - ex * u[..., 2, 0]) + ex * w[..., 2, 1] - ey * w[..., 2, 0]
    )
    Bd = np.zeros_like(Ad)
    idx = np.arange(3)
    # d/dt [-L1 cross(e_q, u)] = -L1 (qd cross(n, u) + cross(e_q, w)), n = (-s, c)
    Bd[..., idx, idx] = -L1 * (qd * (-s * u[..., 1] - c * u[..., 0]) + c * w[..., 1] - s * w[..., 0])
    return Ad, Bd


def joint_accelerations_eq7(design: Design, pose, xd, xdd):
    """qdd from Eq. (7) literally: qdd = -B^-1 (A tdot + Adot t + Bdot qd), qd = -B^-1 A t, t = xd,
    tdot = xdd.

    Shapes (..., 3). Used to check :func:`joint_motion`; that function is the fast path.
    """
    A, B = kinematic_matrices(design, pose)
    t = np.asarray(xd, dtype=float)
    qd = -np.linalg.solve(B, (A @ t[..., None]))[..., 0]
    Ad, Bd = kinematic_matrices_rate(design, pose, t)
    rhs = A @ np.asarray(xdd, dtype=float)[..., None] + Ad @ t[..., None] + Bd @ qd[..., None]
    return -np.linalg.solve(B, rhs)[..., 0]


def platform_twist(design: Design, pose: ArrayLike, qd: ArrayLike) -> np.ndarray:
    """Platform twist t = -A^-1 B qd from actuated rates (direct kinematics; A must be regular).

    Parameters
    ----------
    pose, qd : array_like, shape (..., 3)

    Returns
    -------
    ndarray, shape (..., 3)
        [xd, yd, phid] in m/s, m/s, rad/s.
    """
    A, B = kinematic_matrices(design, pose)
    qd = checks.samples("qd", qd)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.linalg.solve(A, B @ qd[..., None])[..., 0]
    if not np.isfinite(t).all():
        raise SingularityError(
            "A is singular at the pose (a Type 2 singularity): the twist is not defined by qd there"
        )
    return -t
