"""Identification of a robot's kinematic parameters and actuated-joint friction from its readings.

The least-squares half of a calibration (:mod:`.calibration` runs the motion and reads it; its docstring
and ``docs/control.md`` say what is identifiable from what):

* kinematics: p = (R, L1_1, L1_2, L1_3, L2_1, L2_2, L2_3, xO2, xO3, yO3) with leg 3 closed at every
  sample k,

      g_k(p) = |C_k + R e(phi_k) - O3 - L1_3 e(q13_k)| - L2_3 = 0,

  C_k the five-bar's direct geometry of (q11, q12)_k, e(a) = (cos a, sin a), under the gauge
  ``sum(p) = sum(p_nominal)`` (:data:`GAUGE`: angles cannot tell a robot from the same robot scaled);
* friction: u_i - tau_i(x, xd, xdd) = f_v,i qd_i + f_c,i sign(qd_i) per actuated joint.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..design import Design
from ..errors import InputError
from ..geometry import circle_intersection

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

__all__ = [
    "KINEMATIC_PARAMETERS",
    "GAUGE",
    "SEARCH",
    "kinematic_vector",
    "with_kinematics",
    "in_gauge",
    "five_bar_point",
    "closure_residual",
    "closure_jacobian",
    "identify_kinematics",
    "identify_friction",
]

KINEMATIC_PARAMETERS = ("R", "L1[0]", "L1[1]", "L1[2]", "L2[0]", "L2[1]", "L2[2]", "xO2", "xO3", "yO3")
"""The identified kinematic parameters (m), in the order of :func:`kinematic_vector`."""

GAUGE = "sum(p) = sum(p_nominal)"
"""The gauge of the identification: the robot's size (the sum of its ten lengths and base coordinates,
m) is the nominal design's. Every reading is an angle, and angles do not change when the whole robot is
scaled about O1 (the frame itself, O1 at the origin and O2 on its x axis, is the design's convention):
the readings give the robot's shape, the gauge its size."""

SEARCH = 0.02
"""How far (m) an identified kinematic parameter may be from the nominal one: the least squares' bounds
(a solution on them is refused)."""


def kinematic_vector(design: Design) -> np.ndarray:
    """p = (R, L1_1..3, L2_1..3, xO2, xO3, yO3), shape (10,), m (:data:`KINEMATIC_PARAMETERS`)."""
    return np.array([design.R, *design.L1, *design.L2, design.xO2, design.xO3, design.yO3], dtype=float)


def with_kinematics(design: Design, p: ArrayLike) -> Design:
    """``design`` with the kinematic parameters ``p`` (10,), m; masses and inertias kept."""
    p = np.asarray(p, dtype=float)
    return design.replace(
        R=float(p[0]),
        L1=tuple(map(float, p[1:4])),
        L2=tuple(map(float, p[4:7])),
        xO2=float(p[7]),
        xO3=float(p[8]),
        yO3=float(p[9]),
    )


def in_gauge(design: Design, nominal: Design) -> Design:
    """``design`` scaled about O1 to the size of ``nominal`` (:data:`GAUGE`): the robot a calibration
    identifies from noiseless readings of ``design``, with the same angles everywhere."""
    p = kinematic_vector(design)
    return with_kinematics(design, p * kinematic_vector(nominal).sum() / p.sum())


# ---- the closure of leg 3 and its Jacobian ---------------------------------------------------------
def five_bar_point(p: ArrayLike, q: ArrayLike, mu: int) -> tuple:
    """The five-bar's direct geometry at readings ``q`` (M, 3), rad, with parameters ``p`` (10,), m, in
    assembly mode ``mu``: (C (M, 2), u_i = C - A_i (M, 2, 2) for legs 1 and 2, e(q1i) (M, 3, 2), h2 (M,):
    C is valid where h2 >= 0)."""
    p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
    L1, L2 = p[1:4], p[4:7]
    O = np.array([[0.0, 0.0], [p[7], 0.0], [p[8], p[9]]])
    e = np.stack([np.cos(q), np.sin(q)], axis=-1)  # (M, 3, 2)
    A = O[None, :, :] + L1[None, :, None] * e
    cx, cy, h2 = circle_intersection(A[:, 0, 0], A[:, 0, 1], L2[0], A[:, 1, 0], A[:, 1, 1], L2[1], float(mu))
    C = np.stack([cx, cy], axis=-1)
    return C, C[:, None, :] - A[:, :2, :], e, h2


def closure_residual(p: ArrayLike, q: ArrayLike, phi: ArrayLike, *, mu: int) -> np.ndarray:
    """g_k(p) = |C_k + R e(phi_k) - O3 - L1_3 e(q13_k)| - L2_3 (m), shape (M,).

    Parameters
    ----------
    p : array_like, shape (10,)
        :data:`KINEMATIC_PARAMETERS` (m); O1 = (0, 0), O2 = (xO2, 0), O3 = (xO3, yO3).
    q : array_like, shape (M, 3)
        Actuated joint readings (rad).
    phi : array_like, shape (M,)
        Platform readings (rad).
    mu : int
        The five-bar's assembly mode (+1 or -1) along the readings.
    """
    p = np.asarray(p, dtype=float)
    phi = np.asarray(phi, dtype=float)
    C, _, e, _ = five_bar_point(p, q, mu)
    w = C + p[0] * np.stack([np.cos(phi), np.sin(phi)], -1) - p[8:10] - p[3] * e[:, 2]
    return np.hypot(w[:, 0], w[:, 1]) - p[6]


def closure_jacobian(p: ArrayLike, q: ArrayLike, phi: ArrayLike, *, mu: int) -> np.ndarray:
    """dg/dp (M, 10) of :func:`closure_residual` in closed form.

    C's derivative follows from |C - A_i|^2 = L2_i^2 (i = 1, 2), A_i = O_i + L1_i e(q1i), O2 = (xO2, 0):
    u_i . dC = L2_i dL2_i + (u_i . e(q1i)) dL1_i (+ u_2,x dxO2 for leg 2), a 2 x 2 solve per sample
    (u_i = C - A_i); then with n = (B3 - A3) / |B3 - A3|:
    dg = n . (dC + e(phi) dR - e(q13) dL1_3 - dO3) - dL2_3.
    """
    p = np.asarray(p, dtype=float)
    phi = np.asarray(phi, dtype=float)
    C, u, e, _ = five_bar_point(p, q, mu)
    ephi = np.stack([np.cos(phi), np.sin(phi)], -1)
    w = C + p[0] * ephi - p[8:10] - p[3] * e[:, 2]
    n = w / np.hypot(w[:, 0], w[:, 1])[:, None]
    M = len(phi)
    rhs = np.zeros((M, 2, 5))  # columns: L1_1, L1_2, L2_1, L2_2, xO2
    rhs[:, 0, 0] = np.einsum("mj,mj->m", u[:, 0], e[:, 0])
    rhs[:, 1, 1] = np.einsum("mj,mj->m", u[:, 1], e[:, 1])
    rhs[:, 0, 2] = p[4]
    rhs[:, 1, 3] = p[5]
    rhs[:, 1, 4] = u[:, 1, 0]
    dC = np.linalg.solve(u, rhs)  # (M, 2, 5): U dC = rhs, U's rows u_1, u_2
    ndC = np.einsum("mj,mjk->mk", n, dC)
    J = np.zeros((M, 10))
    J[:, 0] = np.einsum("mj,mj->m", n, ephi)
    J[:, 1], J[:, 2] = ndC[:, 0], ndC[:, 1]
    J[:, 3] = -np.einsum("mj,mj->m", n, e[:, 2])
    J[:, 4], J[:, 5] = ndC[:, 2], ndC[:, 3]
    J[:, 6] = -1.0
    J[:, 7] = ndC[:, 4]
    J[:, 8], J[:, 9] = -n[:, 0], -n[:, 1]
    return J


def identify_kinematics(
    design: Design, q: ArrayLike, phi: ArrayLike, *, mu: int, xtol: float = 1e-15
) -> tuple[Design, float]:
    """The kinematic parameters that close leg 3 at every reading, in the gauge :data:`GAUGE` (least
    squares, trust-region reflective within :data:`SEARCH` of the nominal ``design``, the gauge as one
    more residual sqrt(M) (sum(p) - sum(p0))); returns (identified design, RMS closure residual in m).

    Raises
    ------
    InputError
        When the readings do not determine the parameters (rank of [dg/dp; gauge] below 10 at the
        nominal design: too few or too similar poses), or the solution is on the bounds.
    """
    from scipy.optimize import least_squares

    q, phi = np.asarray(q, dtype=float), np.asarray(phi, dtype=float)
    p0 = kinematic_vector(design)
    weight = math.sqrt(len(phi))

    def residual(p):
        return np.append(closure_residual(p, q, phi, mu=mu), weight * (p.sum() - p0.sum()))

    def jacobian(p):
        return np.vstack([closure_jacobian(p, q, phi, mu=mu), np.full((1, len(p)), weight)])

    J0 = jacobian(p0)
    rank = int(np.linalg.matrix_rank(J0 / np.linalg.norm(J0, axis=0), tol=1e-8 * math.sqrt(len(phi))))
    if rank < len(p0):
        raise InputError(
            f"calibration: the {len(phi)} readings determine only {rank} of the {len(p0)} kinematic "
            "parameters (a richer motion is needed: raise calibration.amplitude, calibration.rotation "
            "or duration)"
        )
    sol = least_squares(
        residual,
        p0,
        jac=jacobian,
        bounds=(p0 - SEARCH, p0 + SEARCH),
        method="trf",
        x_scale=1e-3,
        xtol=xtol,
        ftol=1e-15,
        gtol=1e-15,
    )
    at = np.isclose(np.abs(sol.x - p0), SEARCH, rtol=1e-6)
    if at.any():
        raise InputError(
            f"calibration: the identified {KINEMATIC_PARAMETERS[int(np.argmax(at))]} is "
            f"{SEARCH * 1e3:g} mm or more from the nominal design's (the readings are too noisy for the "
            "motion: lower calibration.noise or widen the motion)"
        )
    return with_kinematics(design, sol.x), float(np.sqrt(np.mean(sol.fun[:-1] ** 2)))


# ---- the friction ------------------------------------------------------------------------------------
def identify_friction(
    design: Design, time: ArrayLike, x: ArrayLike, q: ArrayLike, tau: ArrayLike, *, window: float = 0.05
) -> tuple[np.ndarray, np.ndarray]:
    """Viscous (N m s/rad) and Coulomb (N m) friction of each actuated joint, shape (3,) each.

    The pose estimate ``x`` (M, 3) and the readings ``q`` (M, 3) at the control instants ``time`` (M,)
    are smoothed and differentiated by a Savitzky-Golay filter (cubic, ``window`` s); ``tau`` (M, 3) is
    the torque applied over [t_k, t_k+1), so the rates are taken at the middle of each period. Then, per
    joint, linear least squares of r_i = u_i - tau_i(x, xd, xdd) (inverse dynamics of ``design``,
    Eqs. 3-4) on [qd_i, sign(qd_i)].
    """
    from scipy.signal import savgol_filter

    from ..dynamics.inverse import inverse_dynamics

    t, x, q, u = (np.asarray(v, dtype=float) for v in (time, x, q, tau))
    T = float(t[1] - t[0])
    n = max(5, int(round(window / T)) | 1)

    def rates(v, order):
        return savgol_filter(v, n, 3, deriv=order, delta=T, axis=0)

    def mid(v):
        return 0.5 * (v[:-1] + v[1:])

    xs, xd, xdd = (mid(rates(x, k)) for k in range(3))
    qd = mid(rates(q, 1))
    r = u[:-1] - inverse_dynamics(design, xs, xd, xdd).tau
    keep = slice(n, len(r) - n)  # the filter's edges are poor
    viscous, coulomb = np.zeros(3), np.zeros(3)
    for i in range(3):
        X = np.column_stack([qd[keep, i], np.sign(qd[keep, i])])
        (viscous[i], coulomb[i]), *_ = np.linalg.lstsq(X, r[keep, i], rcond=None)
    return viscous, coulomb
