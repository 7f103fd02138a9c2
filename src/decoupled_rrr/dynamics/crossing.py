"""The singularity-crossing condition (Eqs. 5-6) and the finite limit of the torques at a crossing.

At the orientation singularity A's entry a33 = R cross(e, u3) vanishes and t_s = [0, 0, 1] spans
ker A (Eq. 5): lam_3 = w_p,3 / a33 stays finite only if t_s^T w_p = w_p,3 = 0 there (Eq. 6, with
the moving-C term I_r4 (a_C . e_perp)); its value is then the limit (d w_p,3/dt) / (d a33/dt),
which needs the platform jerk (:func:`singular_lam3`).
"""

from __future__ import annotations

import numpy as np

from ..design import Design
from ..kinematics import joint_motion
from .kernel import check_samples, constants, evaluate
from .parameters import reduced_parameters

__all__ = ["crossing_residual", "crossing_acceleration", "singular_lam3"]


def singular_lam3(design: Design, X, Xd, Xdd, Xddd):
    """lam_3 = (d w_p,3 / dt) / (d a33 / dt) at samples where w_p,3 = a33 = 0 (l'Hopital).

    X, Xd, Xdd, Xddd have shape (N, 3); returns shape (N,). A platform at rest (xd = xdd = xddd = 0)
    carries no load: its limit is lam_3 = 0. Where d a33/dt = 0 otherwise (a motion that stops on
    the singularity: the higher-order case) the limit is not resolved here and lam_3 is inf.
    """
    m = joint_motion(design, X, Xd, Xdd, Xddd)
    p = reduced_parameters(design)
    j = m.joints
    phi, phid, phidd, phiddd = X[:, 2], Xd[:, 2], Xdd[:, 2], Xddd[:, 2]
    q3, qd3, qdd3, qddd3 = j.q[:, 2], m.qd[:, 2], m.qdd[:, 2], m.qddd[:, 2]
    d, dd = q3 - phi, qd3 - phid
    c, s = np.cos(phi), np.sin(phi)
    aC, jC = Xdd[:, :2], Xddd[:, :2]
    wp3_dot = (
        p.I_rp * phiddd
        + p.I_r3 * (qddd3 * np.cos(d) - qdd3 * np.sin(d) * dd - 2 * qd3 * qdd3 * np.sin(d) - qd3**2 * np.cos(d) * dd)
        + p.I_r4 * (-jC[:, 0] * s + jC[:, 1] * c - phid * (aC[:, 0] * c + aC[:, 1] * s))
    )
    u3 = j.B[:, 2] - j.A[:, 2]
    L13 = design.L1[2]
    vB3 = Xd[:, :2] + design.R * phid[:, None] * np.stack([-s, c], -1)
    vA3 = L13 * qd3[:, None] * np.stack([-np.sin(q3), np.cos(q3)], -1)
    w3 = vB3 - vA3
    a33_dot = design.R * (phid * (-s * u3[:, 1] - c * u3[:, 0]) + c * w3[:, 1] - s * w3[:, 0])
    at_rest = ~np.any(Xd != 0, axis=1) & ~np.any(Xdd != 0, axis=1) & ~np.any(Xddd != 0, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(at_rest, 0.0, np.where(np.abs(a33_dot) > 0, wp3_dot / a33_dot, np.inf))


def crossing_residual(design: Design, x, xd, xdd):
    """t_s^T w_p with t_s = [0, 0, 1] (Eq. 5; Eq. 6 with the moving-C term I_r4 (a_C . e_perp)).

    Shapes (..., 3) in, (...) out, N m.
    """
    x, xd, xdd = (check_samples(n, v) for n, v in (("x", x), ("xd", xd), ("xdd", xdd)))
    X, Xd, Xdd = (a.reshape(-1, 3) for a in (x, xd, xdd))
    return evaluate(constants(design), X, Xd, Xdd).wp3.reshape(x.shape[:-1])


def crossing_acceleration(design: Design, x, xd, xdd):
    """phidd that makes t_s^T w_p = 0 at a singular pose, for the given xd and C's acceleration.

    At an orientation singularity qdd_3 does not depend on phidd (u3 is parallel to e), so w_p,3
    is affine in phidd with slope I_rp: phidd* = phidd - w_p,3 / I_rp. The phidd component of
    ``xdd`` is ignored. Shapes (..., 3) in, (...) out, rad/s^2.

    Examples
    --------
    >>> from decoupled_rrr.design import PAPER_DESIGN
    >>> from decoupled_rrr.singularities import orientation_singularities
    >>> phi_s = orientation_singularities(PAPER_DESIGN, (-0.1, 0.45)).phi[0]
    >>> x = [-0.1, 0.45, phi_s]
    >>> a = crossing_acceleration(PAPER_DESIGN, x, [0, 0, 1.0], [0, 0, 0])
    >>> bool(abs(crossing_residual(PAPER_DESIGN, x, [0, 0, 1.0], [0, 0, float(a)])) < 1e-12)
    True
    """
    xdd0 = np.array(xdd, dtype=float)
    xdd0[..., 2] = 0.0
    return -crossing_residual(design, x, xd, xdd0) / reduced_parameters(design).I_rp
