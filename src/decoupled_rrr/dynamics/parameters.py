"""Dynamic parameters and kinetic energy: Eq. (1) point masses, Eq. (2) reduced parameters and T.

Kinetic energy (Eq. 2, with I_ji about the link's centre of mass and I_p about C)::

    2T = sum_i [ J_i qd_i^2 + 2 K_i qd_i (v_C . n_i) ] + m_rp |v_C|^2 + I_rp phid^2
         + 2 I_r3 qd_3 phid cos(q_3 - phi) + 2 I_r4 phid (v_C . e_perp)

with n_i = (-sin q_1i, cos q_1i), e_perp = (-sin phi, cos phi); J_i, K_i are the paper's I_r1i, I_r2i.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..design import Design
from ..errors import InputError
from ..kinematics import joint_motion

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

__all__ = ["ReducedParameters", "reduced_parameters", "point_masses", "kinetic_energy", "kinetic_energy_rate"]


@dataclass(frozen=True)
class ReducedParameters:
    """Dynamic parameters of Eq. (2). SI units.

    Attributes
    ----------
    J : ndarray, shape (3,)
        I_r1i: inertia seen by actuator i, kg m^2.
    K : ndarray, shape (3,)
        I_r2i: coupling of qd_i with v_C (or v_B3's C part), kg m (the paper prints L1i^2; the
        units of Eq. 2 require L1i, see docs/paper-notes.md).
    m_rp : float
        Mass seen at C, kg.
    I_rp : float
        Platform rotational inertia seen at phi, kg m^2.
    I_r3 : float
        Coupling of qd_3 with phid, kg m^2.
    I_r4 : float
        Coupling of phid with v_C, kg m.
    """

    J: np.ndarray
    K: np.ndarray
    m_rp: float
    I_rp: float
    I_r3: float
    I_r4: float


def point_masses(design: Design) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Point masses of Eq. (1) for the distal links 2i: (m_2i1, m_2i2, m_2i3), each shape (3,), kg.

    m_2i1 sits at A_i, m_2i2 at the centre of mass S_2i, m_2i3 at B_i. They reproduce the link's
    mass, centre of mass and inertia exactly; they need 0 < r2_i < 1 (at the ends Eq. 1 is singular,
    which is why :func:`reduced_parameters` uses the equivalent form without them).
    """
    r, L, m, I = (np.asarray(v) for v in (design.r2, design.L2, design.m2, design.I2))
    if np.any((r <= 0) | (r >= 1)):
        k = int(np.argmax((r <= 0) | (r >= 1)))
        raise InputError(f"Eq. (1) point masses need 0 < r2 < 1; leg {k + 1} has r2 = {r[k]}")
    m1 = I / (r * L**2)
    m3 = I / ((1 - r) * L**2)
    return m1, m - m1 - m3, m3


def reduced_parameters(design: Design) -> ReducedParameters:
    """Reduced parameters of Eq. (2), valid for every centre-of-mass ratio in [0, 1].

    Eq. (1)'s point masses enter Eq. (2) only through m_2i1 + m_2i2 (1-r)^2 = m (1-r)^2 + I/L^2,
    m_2i3 + m_2i2 r^2 = m r^2 + I/L^2 and m_2i2 r (1-r) = m r (1-r) - I/L^2 (L = L2_i, I = I2_i),
    which are used here so that r = 0 and r = 1 need no division.

    Examples
    --------
    >>> from decoupled_rrr.design import PAPER_DESIGN
    >>> p = reduced_parameters(PAPER_DESIGN)
    >>> round(p.I_rp, 6), round(p.m_rp, 6)
    (0.005026, 1.497934)
    """
    L1, L2 = design.lengths
    m1, m2, I1, I2, r1, r2 = (
        np.asarray(v) for v in (design.m1, design.m2, design.I1, design.I2, design.r1, design.r2)
    )
    g = I2 / L2**2
    a_AA = m2 * (1 - r2) ** 2 + g  # coefficient of |v_A|^2 in 2 T_2i
    a_BB = m2 * r2**2 + g  # of |v_B|^2
    a_AB = m2 * r2 * (1 - r2) - g  # of 2 v_A . v_B
    J = I1 + m1 * r1**2 * L1**2 + a_AA * L1**2
    K = a_AB * L1
    R = design.R
    return ReducedParameters(
        J=J,
        K=K,
        m_rp=float(design.mp + a_BB.sum()),
        I_rp=float(design.Ip + a_BB[2] * R**2),
        I_r3=float(a_AB[2] * R * L1[2]),
        I_r4=float((design.mp * design.rp + a_BB[2]) * R),
    )


def kinetic_energy(design: Design, x: ArrayLike, xd: ArrayLike) -> np.ndarray:
    """Kinetic energy T of Eq. (2) at poses x with twists xd (..., 3), J; shape (...)."""
    x = np.asarray(x, dtype=float)
    xd = np.asarray(xd, dtype=float)
    m = joint_motion(design, x, xd, np.zeros_like(xd))
    p = reduced_parameters(design)
    q, qd = m.q, m.qd
    phi, phid = x[..., 2], xd[..., 2]
    vx, vy = xd[..., 0], xd[..., 1]
    vn = -vx[..., None] * np.sin(q) + vy[..., None] * np.cos(q)
    ve = -vx * np.sin(phi) + vy * np.cos(phi)
    return 0.5 * (
        np.sum(p.J * qd**2 + 2 * p.K * qd * vn, axis=-1)
        + p.m_rp * (vx**2 + vy**2)
        + p.I_rp * phid**2
        + 2 * p.I_r3 * qd[..., 2] * phid * np.cos(q[..., 2] - phi)
        + 2 * p.I_r4 * phid * ve
    )


def kinetic_energy_rate(design: Design, x: ArrayLike, xd: ArrayLike, xdd: ArrayLike) -> np.ndarray:
    """dT/dt by differentiating Eq. (2) term by term (independent of w_b, w_p), W; shape (...)."""
    x, xd, xdd = (np.asarray(a, dtype=float) for a in (x, xd, xdd))
    m = joint_motion(design, x, xd, xdd)
    p = reduced_parameters(design)
    q, qd, qdd = m.q, m.qd, m.qdd
    phi, phid, phidd = x[..., 2], xd[..., 2], xdd[..., 2]
    vx, vy, ax, ay = xd[..., 0, None], xd[..., 1, None], xdd[..., 0, None], xdd[..., 1, None]
    c, s = np.cos(q), np.sin(q)
    vn = -vx * s + vy * c
    vn_dot = -ax * s + ay * c - qd * (vx * c + vy * s)
    d = q[..., 2] - phi
    dd = qd[..., 2] - phid
    cp, sp = np.cos(phi), np.sin(phi)
    ve = -xd[..., 0] * sp + xd[..., 1] * cp
    ve_dot = -xdd[..., 0] * sp + xdd[..., 1] * cp - phid * (xd[..., 0] * cp + xd[..., 1] * sp)
    return (
        np.sum(p.J * qd * qdd + p.K * (qdd * vn + qd * vn_dot), axis=-1)
        + p.m_rp * (xd[..., 0] * xdd[..., 0] + xd[..., 1] * xdd[..., 1])
        + p.I_rp * phid * phidd
        + p.I_r3
        * ((qdd[..., 2] * phid + qd[..., 2] * phidd) * np.cos(d) - qd[..., 2] * phid * np.sin(d) * dd)
        + p.I_r4 * (phidd * ve + phid * ve_dot)
    )
