"""Kinematics and torques from MuJoCo's own model: site and constraint Jacobians, the assembled
state, the loop-closure error and the KKT inverse dynamics."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..design import Design
from .mjcf import assembly_angles
from .settings import ACTUATED, SITES, import_mujoco

if TYPE_CHECKING:
    import mujoco
    from numpy.typing import ArrayLike

__all__ = ["assembled_state", "closure_errors", "KKTTorques", "kkt_torques", "site_ids"]


def site_ids(model):
    """{site name: MuJoCo id} of the recorded sites (:data:`~.settings.SITES`) of a model."""
    mujoco = import_mujoco()
    return {s: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, s) for s in SITES}


def _constraint_jacobian(model, data):
    """Planar rows (4, nv) of the loop-closure Jacobian, taken from ``efc_J`` (x, y of each connect)."""
    mujoco = import_mujoco()
    eq = np.nonzero(data.efc_type[: data.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY)[0]
    if len(eq) != 6:
        raise RuntimeError(f"expected 6 equality rows (2 connects), MuJoCo made {len(eq)}")
    J = np.asarray(data.efc_J).reshape(-1, model.nv)[eq]
    return J.reshape(2, 3, model.nv)[:, :2].reshape(4, model.nv)


def _site_jacobians(model, data, site_id):
    mujoco = import_mujoco()
    jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jp, jr, site_id)
    return jp, jr


def _site_jacobian_rates(model, data, site_id):
    mujoco = import_mujoco()
    jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    mujoco.mj_jacDot(model, data, jp, jr, data.site_xpos[site_id], model.site_bodyid[site_id])
    return jp, jr


def _task_and_constraint(model, data, sites):
    """J_c (4, nv), J_c_dot (4, nv), task Jacobian J_t (3, nv) = [v_C; phid] and J_t_dot (3, nv)."""
    jp, jr, jpd, jrd = {}, {}, {}, {}
    for s in ("C", "B3", "leg2_end", "leg3_end"):
        jp[s], jr[s] = _site_jacobians(model, data, sites[s])
        jpd[s], jrd[s] = _site_jacobian_rates(model, data, sites[s])
    Jc = np.vstack([(jp["leg2_end"] - jp["C"])[:2], (jp["leg3_end"] - jp["B3"])[:2]])
    Jcd = np.vstack([(jpd["leg2_end"] - jpd["C"])[:2], (jpd["leg3_end"] - jpd["B3"])[:2]])
    Jt = np.vstack([jp["C"][:2], jr["C"][2:3]])
    Jtd = np.vstack([jpd["C"][:2], jrd["C"][2:3]])
    return Jc, Jcd, Jt, Jtd


def assembled_state(
    model: mujoco.MjModel, data: mujoco.MjData, design: Design, x: ArrayLike, xd: ArrayLike
) -> tuple[np.ndarray, np.ndarray]:
    """Set ``data`` to the assembled state at pose ``x`` with platform twist ``xd``.

    Joint angles come from the inverse geometry; joint RATES from MuJoCo's Jacobians alone:
    ``[J_c; J_t] v = [0; t]`` with J_c the loop-closure Jacobian and J_t the Jacobian of
    [v_C, phid]. Calls ``mj_forward``. Returns ``(qpos, qvel)``, each shape (7,).
    """
    mujoco = import_mujoco()
    data.qpos[:] = assembly_angles(design, x)
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    sites = site_ids(model)
    Jc, _, Jt, _ = _task_and_constraint(model, data, sites)
    K = np.vstack([Jc, Jt])
    v = np.linalg.solve(K, np.concatenate([np.zeros(4), np.asarray(xd, dtype=float)]))
    data.qvel[:] = v
    mujoco.mj_forward(model, data)
    return data.qpos.copy(), data.qvel.copy()


def closure_errors(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """Distances (m) between the two pairs of connect sites, shape (2,): |leg2_end - C|, |leg3_end - B3|."""
    s = site_ids(model)
    xp = data.site_xpos
    return np.array(
        [np.linalg.norm(xp[s["leg2_end"]] - xp[s["C"]]), np.linalg.norm(xp[s["leg3_end"]] - xp[s["B3"]])]
    )


@dataclass(frozen=True)
class KKTTorques:
    """Result of :func:`kkt_torques`.

    Attributes
    ----------
    tau : ndarray, shape (3,)
        Actuator torques on q11, q12, q13 (N m).
    qacc : ndarray, shape (7,)
        Joint accelerations in :data:`JOINTS` order (rad/s^2).
    qvel : ndarray, shape (7,)
        Joint rates (rad/s).
    force : ndarray, shape (4,)
        Cut forces (N): on site ``leg2_end`` (x, y), then on ``leg3_end`` (x, y), world frame.
    residual : float
        Inf-norm of the KKT system's residual.
    """

    tau: np.ndarray
    qacc: np.ndarray
    qvel: np.ndarray
    force: np.ndarray
    residual: float


def kkt_torques(
    model: mujoco.MjModel, data: mujoco.MjData, design: Design, x: ArrayLike, xd: ArrayLike, xdd: ArrayLike
) -> KKTTorques:
    """Torques implied by MuJoCo's own model at a regular state, by one KKT solve.

    With M = ``mj_fullM`` (7 x 7), c = ``qfrc_bias`` (Coriolis, centrifugal; gravity is normal to
    the plane and gives none), J_c the 4 planar rows of the connect constraints' ``efc_J``, S the
    selection of q11, q12, q13, and J_t the Jacobian of [v_C, phid]::

        [ M    -S^T  -J_c^T ] [ a   ]   [ -c                 ]
        [ J_c   0     0     ] [ tau ] = [ -Jdot_c v          ]
        [ J_t   0     0     ] [ f   ]   [ td - Jdot_t v      ]

    The first block row is Lagrange's equations with multipliers f; the others fix the joint
    accelerations a from the platform acceleration td = xdd. Joint rates v come from
    :func:`assembled_state` (MuJoCo's Jacobians), the drifts Jdot v from ``mj_jacDot``. Only the
    joint angles come from the package (its inverse geometry). Singular where det A = 0 (Type 2).

    Parameters
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
        A model from :func:`build_mjcf` (any assembly pose) and a data to work in (overwritten).
    design : Design
        The design the model was built from (for the joint angles at ``x``).
    x, xd, xdd : array_like, shape (3,)
        Pose, twist and its derivative.
    """
    mujoco = import_mujoco()
    assembled_state(model, data, design, x, xd)
    sites = site_ids(model)
    nv = model.nv
    Jc_efc = _constraint_jacobian(model, data)
    Jc, Jcd, Jt, Jtd = _task_and_constraint(model, data, sites)
    if not np.allclose(Jc_efc, Jc, rtol=0, atol=1e-12):
        raise RuntimeError("MuJoCo's efc_J differs from the site Jacobians of the connect constraints")
    M = np.zeros((nv, nv))
    mujoco.mj_fullM(model, data, M)
    c = data.qfrc_bias.copy()
    v = data.qvel.copy()
    S = np.zeros((3, nv))
    S[np.arange(3), ACTUATED] = 1.0
    n = nv + 3 + 4
    K = np.zeros((n, n))
    K[:nv, :nv] = M
    K[:nv, nv : nv + 3] = -S.T
    K[:nv, nv + 3 :] = -Jc_efc.T
    K[nv : nv + 4, :nv] = Jc_efc
    K[nv + 4 :, :nv] = Jt
    rhs = np.concatenate([-c, -Jcd @ v, np.asarray(xdd, dtype=float) - Jtd @ v])
    z = np.linalg.solve(K, rhs)
    res = float(np.max(np.abs(K @ z - rhs)))
    return KKTTorques(tau=z[nv : nv + 3], qacc=z[:nv], qvel=v, force=z[nv + 3 :], residual=res)
