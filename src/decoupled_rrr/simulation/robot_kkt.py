"""MuJoCo's own inverse dynamics of any robot from its file: Jacobians, the assembled state, KKT.

The same check :mod:`.kkt` makes for the paper's robot, on the model of
:func:`.mjcf_robot.build_robot_mjcf`: only the joint angles come from the package (its inverse
geometry); the joint rates, the constraint and task Jacobians and their drifts, the mass matrix,
the bias forces (Coriolis, centrifugal, gravity) and the joints' damping are MuJoCo's.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .mjcf_robot import MujocoIndex
from .settings import import_mujoco

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from ..robots.robot import Robot

__all__ = [
    "RobotKKT",
    "robot_jacobians",
    "robot_assembled_state",
    "robot_kkt_torques",
    "robot_closure_errors",
]


def _site(model, data, sid, rate: bool):
    mujoco = import_mujoco()
    jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    if rate:
        mujoco.mj_jacDot(model, data, jp, jr, data.site_xpos[sid], model.site_bodyid[sid])
    else:
        mujoco.mj_jacSite(model, data, jp, jr, sid)
    return jp, jr


def _body_rotation(model, data, bid, rate: bool):
    mujoco = import_mujoco()
    jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    if rate:
        mujoco.mj_jacDot(model, data, jp, jr, data.xpos[bid], bid)
    else:
        mujoco.mj_jacBody(model, data, jp, jr, bid)
    return jr[2:3]


def robot_jacobians(model, data, index: MujocoIndex, *, rates: bool = False):
    """(J_c (m, nv), J_t (d, nv)) at ``data``'s state: the planar rows of the closures (site1 -
    site2 of each connect: the file's Phi_q) and of the task [x, y(, phi)]; with ``rates`` their
    time derivatives (``mj_jacDot``) instead."""
    rows = []
    for s1, s2 in index.cuts:
        rows.append((_site(model, data, s1, rates)[0] - _site(model, data, s2, rates)[0])[:2])
    Jc = np.vstack(rows) if rows else np.zeros((0, model.nv))
    Jt = [_site(model, data, index.task_site, rates)[0][:2]]
    if index.angle_body is not None:
        Jt.append(_body_rotation(model, data, index.angle_body, rates))
    return Jc, np.vstack(Jt)


def robot_assembled_state(
    model: Any,
    data: Any,
    robot: Robot,
    index: MujocoIndex,
    x: ArrayLike,
    xd: ArrayLike,
    *,
    working: str | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Set ``data`` to the assembled state at task pose ``x`` (d,) with task rate ``xd`` (d,).

    Joint values from the model's inverse geometry; joint rates from MuJoCo's Jacobians alone,
    ``[J_c; J_t] v = [0; xd]``. Calls ``mj_forward``; returns ``(qpos, qvel)``.
    """
    mujoco = import_mujoco()
    data.qpos[:] = model.qpos0
    data.qpos[index.qpos] = robot.inverse_geometry(np.asarray(x, dtype=float), working=working)
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    Jc, Jt = robot_jacobians(model, data, index)
    rhs = np.concatenate([np.zeros(len(Jc)), np.asarray(xd, dtype=float)])
    data.qvel[:] = np.linalg.solve(np.vstack([Jc, Jt]), rhs)
    mujoco.mj_forward(model, data)
    return data.qpos.copy(), data.qvel.copy()


def robot_closure_errors(data: Any, index: MujocoIndex) -> np.ndarray:
    """Distance (m) between the two sites of each loop's connect, shape (loops,)."""
    xp = data.site_xpos
    return np.array([np.linalg.norm(xp[a] - xp[b]) for a, b in index.cuts])


@dataclass(frozen=True)
class RobotKKT:
    """Result of :func:`robot_kkt_torques`.

    Attributes
    ----------
    tau : ndarray, shape (d,)
        The motors' efforts (N m, or N), in the file's order of actuated joints.
    qacc, qvel : ndarray, shape (nv,)
        Joint accelerations and rates in MuJoCo's order (``MujocoIndex.dof`` maps them to q).
    force : ndarray, shape (m,)
        The cut forces (N), x and y of each connect on its site1 (the cut joint's child), world
        frame: the model's lam.
    residual : float
        Inf-norm of the KKT system's residual.
    """

    tau: np.ndarray
    qacc: np.ndarray
    qvel: np.ndarray
    force: np.ndarray
    residual: float


def robot_kkt_torques(
    model: Any,
    data: Any,
    robot: Robot,
    index: MujocoIndex,
    x: ArrayLike,
    xd: ArrayLike,
    xdd: ArrayLike,
    *,
    working: str | None = None,
) -> RobotKKT:
    """The motors' efforts implied by MuJoCo's own model at a regular state, by one KKT solve.

    With M = ``mj_fullM``, c = ``qfrc_bias`` (Coriolis, centrifugal and gravity), p =
    ``qfrc_passive`` (the joints' damping, -b qd), J_c the closures' planar rows (checked equal to
    the connects' ``efc_J``), S the motors' selection and J_t the task Jacobian::

        [ M    -S^T  -J_c^T ] [ a   ]   [ p - c          ]
        [ J_c   0     0     ] [ tau ] = [ -Jdot_c v      ]
        [ J_t   0     0     ] [ f   ]   [ xdd - Jdot_t v ]

    Parameters
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
        A model of :func:`~.mjcf_robot.build_robot_mjcf` (any assembly pose) and a data to work in.
    robot : Robot
    index : MujocoIndex
    x, xd, xdd : array_like, shape (d,)
        Task pose (m, m[, rad]), its rate and acceleration.
    working : str, optional
        The working mode of the joint values (default the file's).
    """
    mujoco = import_mujoco()
    robot_assembled_state(model, data, robot, index, x, xd, working=working)
    nv = model.nv
    Jc, Jt = robot_jacobians(model, data, index)
    Jcd, Jtd = robot_jacobians(model, data, index, rates=True)
    eq = np.nonzero(data.efc_type[: data.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY)[0]
    efc = np.asarray(data.efc_J).reshape(-1, nv)[eq].reshape(len(index.cuts), 3, nv)[:, :2].reshape(-1, nv)
    if efc.shape != Jc.shape or not np.allclose(efc, Jc, rtol=0, atol=1e-12):
        raise RuntimeError("MuJoCo's efc_J differs from the site Jacobians of the connect constraints")
    M = np.zeros((nv, nv))
    mujoco.mj_fullM(model, data, M)
    v = data.qvel.copy()
    d, m = len(index.actuated), len(Jc)
    S = np.zeros((d, nv))
    S[np.arange(d), index.actuated] = 1.0
    K = np.zeros((nv + d + m, nv + d + m))
    K[:nv, :nv], K[:nv, nv : nv + d], K[:nv, nv + d :] = M, -S.T, -Jc.T
    K[nv : nv + m, :nv] = Jc
    K[nv + m :, :nv] = Jt
    rhs = np.concatenate(
        [data.qfrc_passive - data.qfrc_bias, -Jcd @ v, np.asarray(xdd, dtype=float) - Jtd @ v]
    )
    z = np.linalg.solve(K, rhs)
    res = float(np.max(np.abs(K @ z - rhs)))
    return RobotKKT(tau=z[nv : nv + d], qacc=z[:nv], qvel=v, force=z[nv + d :], residual=res)
