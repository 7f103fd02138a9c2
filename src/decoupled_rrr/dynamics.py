"""Inverse dynamic model (Eqs. 1-4) and the singularity-crossing condition (Eqs. 5-6).

Kinetic energy (Eq. 2, with I_ji about the link's centre of mass and I_p about C)::

    2T = sum_i [ J_i qd_i^2 + 2 K_i qd_i (v_C . n_i) ] + m_rp |v_C|^2 + I_rp phid^2
         + 2 I_r3 qd_3 phid cos(q_3 - phi) + 2 I_r4 phid (v_C . e_perp)

with n_i = (-sin q_1i, cos q_1i), e_perp = (-sin phi, cos phi) and the reduced parameters of
:func:`reduced_parameters` (the paper's I_r1i = J_i, I_r2i = K_i). Gravity is along z0 and does
no work. Lagrange's equations with multipliers give (Eq. 3, 4)::

    tau = w_b - B^T lam,   A^T lam = w_p,
    w_b = d/dt dT/dqd - dT/dq,   w_p = d/dt dT/dt - dT/dx,

which in closed form are::

    w_b,i = J_i qdd_i + K_i (a_C . n_i)     [+ I_r3 (phidd cos d + phid^2 sin d) for i = 3]
    w_p,1 = m_rp xdd - sum_i K_i (qdd_i sin q_i + qd_i^2 cos q_i) - I_r4 (phidd sin phi + phid^2 cos phi)
    w_p,2 = m_rp ydd + sum_i K_i (qdd_i cos q_i - qd_i^2 sin q_i) + I_r4 (phidd cos phi - phid^2 sin phi)
    w_p,3 = I_rp phidd + I_r3 (qdd_3 cos d - qd_3^2 sin d) + I_r4 (a_C . e_perp)          (Eq. 6)

with d = q_13 - phi. At the orientation singularity A's entry a33 = R cross(e, u3) vanishes and
t_s = [0, 0, 1] (Eq. 5): lam_3 = w_p,3 / a33 stays finite only if w_p,3 = 0 there; its value is
then the limit (d w_p,3/dt) / (d a33/dt), which needs the platform jerk.

Arrays carry a leading sample axis, ``(N, 3)``; one sample is the same call on ``(3,)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import _backends, _kernels
from .design import Design
from .errors import InputError, SingularityError, UnreachableError
from .kinematics import joint_motion

__all__ = [
    "ReducedParameters",
    "reduced_parameters",
    "point_masses",
    "InverseDynamics",
    "inverse_dynamics",
    "kinetic_energy",
    "kinetic_energy_rate",
    "crossing_residual",
    "crossing_acceleration",
    "DynamicModel",
    "SINGULAR_SINE",
]

SINGULAR_SINE = 1e-9
"""|sin| of the angle between C B3 and A3 B3 below which a sample counts as exactly singular."""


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


def point_masses(design: Design):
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
    m1, m2, I1, I2, r1, r2 = (np.asarray(v) for v in (design.m1, design.m2, design.I1, design.I2, design.r1, design.r2))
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


# ----------------------------------------------------------------------------------------------
# The per-sample model lives in _kernels.model (one source, three backends: see _backends).
# ----------------------------------------------------------------------------------------------

KERNEL_FIELDS = (
    "q1", "q2", "q3", "qd1", "qd2", "qd3", "qdd1", "qdd2", "qdd3",
    "wb1", "wb2", "wb3", "wp1", "wp2", "wp3", "lam1", "lam2", "lam3", "tau1", "tau2", "tau3",
    "ux1", "ux2", "ux3", "uy1", "uy2", "uy3", "B1", "B2", "B3", "a33", "det5", "h21", "h22", "h23", "scale",
    "sine", "fivebar_sine", "type1_sine1", "type1_sine2", "type1_sine3",
)
_F = {name: i for i, name in enumerate(KERNEL_FIELDS)}


def _constants(design: Design):
    p = reduced_parameters(design)
    O = design.base
    return (
        tuple(map(float, O[:, 0])),
        tuple(map(float, O[:, 1])),
        tuple(map(float, design.L1)),
        tuple(map(float, design.L2)),
        tuple(float(s) for s in design.working),
        float(design.R),
        tuple(map(float, p.J)),
        tuple(map(float, p.K)),
        p.m_rp,
        p.I_rp,
        p.I_r3,
        p.I_r4,
    )


def _evaluate(k, X, Xd, Xdd, *, backend=None):
    """Kernel outputs at samples (N, 3) -> array (len(KERNEL_FIELDS), N), one row per field.

    ``backend``: None (compiled if available, else numpy), "numpy" or "compiled".
    """
    jit = _backends.compiled() if backend in (None, "compiled") else None
    if backend == "compiled" and jit is None:
        raise RuntimeError("the compiled backend needs numba")
    if jit is not None:
        out = np.empty((len(KERNEL_FIELDS), len(X)))
        jit.model_batch(k, X, Xd, Xdd, out)
        return out
    with np.errstate(divide="ignore", invalid="ignore"):
        r = _kernels.model(k, *X.T, *Xd.T, *Xdd.T)
    return np.stack(np.broadcast_arrays(*r))


@dataclass(frozen=True)
class InverseDynamics:
    """Result of :func:`inverse_dynamics`. Leading axes ``...`` are the samples'.

    Attributes
    ----------
    tau : ndarray, shape (..., 3)
        Actuator torques (N m). ``inf`` where ``crossable`` is False (never NaN).
    lam : ndarray, shape (..., 3)
        Lagrange multipliers of Eq. (3) (N/m with the constraints scaled as in :mod:`kinematics`).
    w_b, w_p : ndarray, shape (..., 3)
        Eq. (4) (N m; w_p in N, N, N m).
    q, qd, qdd : ndarray, shape (..., 3)
        Actuated joint motion (rad, rad/s, rad/s^2).
    residual : ndarray, shape (...)
        Crossing-condition residual t_s^T w_p (N m) with t_s = [0, 0, 1] (Eq. 5).
    sine : ndarray, shape (...)
        sin of the angle from C B3 to A3 B3: zero at an orientation singularity (Type 2).
    fivebar_sine : ndarray, shape (...)
        sin of the angle from A1 C to A2 C: zero at the five-bar's Type 2 singularity.
    type1_sine : ndarray, shape (..., 3)
        sin of the angle from O_i A_i to A_i B_i: zero at a Type 1 singularity of leg i.
    singular : ndarray of bool, shape (...)
        Sample is at an orientation singularity (``|sine| < SINGULAR_SINE``).
    crossable : ndarray of bool, shape (...)
        False where a singular sample violates Eq. (5) or the five-bar/Type 1 is singular: there
        tau is ``inf``.
    """

    tau: np.ndarray
    lam: np.ndarray
    w_b: np.ndarray
    w_p: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    residual: np.ndarray
    sine: np.ndarray
    fivebar_sine: np.ndarray
    type1_sine: np.ndarray
    singular: np.ndarray
    crossable: np.ndarray


def _as3(name, v, shape=None):
    v = np.asarray(v, dtype=float)
    if v.shape[-1:] != (3,):
        raise InputError(f"{name} must have shape (..., 3), got {v.shape}")
    if shape is not None and v.shape != shape:
        raise InputError(f"{name} has shape {v.shape}, expected {shape} like x")
    if not np.all(np.isfinite(v)):
        bad = np.argwhere(~np.isfinite(v.reshape(-1, 3)))[0]
        raise InputError(f"{name} is not finite at sample {int(bad[0])}, component {int(bad[1])}")
    return v


def inverse_dynamics(
    design: Design, x, xd, xdd, *, xddd=None, time=None, condition_tol: float = 1e-7, backend: str | None = None
) -> InverseDynamics:
    """Actuator torques of all three legs along a platform motion (Eqs. 1-4).

    Parameters
    ----------
    design : Design
    x, xd, xdd : array_like, shape (..., 3)
        Pose [x, y, phi] (m, rad), twist t = [xd, yd, phid] and its derivative.
    xddd : array_like, shape (..., 3), optional
        Platform jerk. Needed for the exact limit of tau at a sample that is exactly at an
        orientation singularity.
    time : array_like, shape (N,), optional
        Sample times (1-D trajectories only). Without ``xddd``, a singular sample's tau is then the
        linear interpolation of lam_3 between its neighbours (second-order accurate).
    condition_tol : float
        A singular sample is crossable when |t_s^T w_p| <= condition_tol * scale, where scale is
        the root sum of squares of the terms of w_p,3.
    backend : {None, "numpy", "compiled"}
        Kernel backend (see ``_backends``); None takes the compiled one when numba is installed.

    Returns
    -------
    InverseDynamics
        At a crossable singular sample tau is the finite limit; at one that is not, tau is
        ``inf`` and ``crossable`` False. Unreachable poses raise :class:`UnreachableError`.

    Examples
    --------
    >>> from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE
    >>> r = inverse_dynamics(PAPER_DESIGN, PAPER_START_POSE, [0, 0, 0], [0, 0, 1.0])
    >>> r.tau.shape, bool(r.crossable)
    ((3,), True)
    """
    x = _as3("x", x)
    xd = _as3("xd", xd, x.shape)
    xdd = _as3("xdd", xdd, x.shape)
    shape = x.shape[:-1]
    X, Xd, Xdd = (a.reshape(-1, 3) for a in (x, xd, xdd))
    out = _evaluate(_constants(design), X, Xd, Xdd, backend=backend)
    F = _F
    cols = lambda name: slice(F[name + "1"], F[name + "3"] + 1)  # noqa: E731  (3 adjacent columns)
    h2 = out[cols("h2")].T
    if h2.min(initial=0.0) < 0:
        n, leg = np.argwhere(h2 < 0)[0]
        sample = None if x.ndim == 1 else int(n)
        where = "" if sample is None else f" at sample {sample}"
        p = X[n]
        raise UnreachableError(
            f"pose (x={p[0]:.6g} m, y={p[1]:.6g} m, phi={p[2]:.6g} rad){where} is out of reach of leg {leg + 1}",
            leg=int(leg) + 1, sample=sample,
        )
    sine, wp3 = out[F["sine"]], out[F["wp3"]]
    lam, tau = out[cols("lam")].T, out[cols("tau")].T
    singular = np.abs(sine) < SINGULAR_SINE
    ok = np.abs(out[F["fivebar_sine"]:F["type1_sine3"] + 1]).min(axis=0) >= SINGULAR_SINE
    if singular.any():
        ok &= ~singular | (np.abs(wp3) <= condition_tol * (out[F["scale"]] + 1e-300))
        fix = np.nonzero(singular & ok)[0]
        lam3 = np.where(singular, np.nan, lam[:, 2])
        if xddd is not None:
            Xddd = _as3("xddd", xddd, x.shape).reshape(-1, 3)
            lam3[fix] = _singular_lam3(design, X[fix], Xd[fix], Xdd[fix], Xddd[fix])
        elif time is not None and x.ndim == 2:
            tt = np.asarray(time, dtype=float)
            for n in fix:
                lo, hi = n - 1, n + 1
                if lo < 0 or hi >= len(tt) or singular[lo] or singular[hi]:
                    raise SingularityError(
                        f"sample {n} is exactly singular and has no regular neighbours on both sides; "
                        "give the platform jerk (xddd) for the exact limit"
                    )
                w = (tt[n] - tt[lo]) / (tt[hi] - tt[lo])
                lam3[n] = (1 - w) * lam3[lo] + w * lam3[hi]
        elif len(fix):
            raise SingularityError(
                f"sample {int(fix[0]) if x.ndim > 1 else 0} is exactly at an orientation singularity; the limit of "
                "tau there needs the platform jerk (xddd) or the sample times (time)"
            )
        ux, uy, Bii, wb = (out[cols(c)][:, fix] for c in ("ux", "uy", "B", "wb"))
        l1, l2, t1, t2, t3 = _kernels.multipliers(
            ux, uy, Bii, wb, out[F["wp1"], fix], out[F["wp2"], fix], out[F["det5"], fix], lam3[fix]
        )
        lam[fix] = np.stack([l1, l2, lam3[fix]], -1)
        tau[fix] = np.stack([t1, t2, t3], -1)
    if not ok.all():
        tau[~ok] = np.inf
        lam[~ok] = np.inf

    def o(a):
        return a.reshape(shape + a.shape[1:])

    return InverseDynamics(
        tau=o(tau), lam=o(lam), w_b=o(out[cols("wb")].T), w_p=o(out[cols("wp")].T), q=o(out[cols("q")].T),
        qd=o(out[cols("qd")].T), qdd=o(out[cols("qdd")].T), residual=o(wp3), sine=o(sine),
        fivebar_sine=o(out[F["fivebar_sine"]]), type1_sine=o(out[cols("type1_sine")].T),
        singular=o(singular), crossable=o(ok),
    )


def _singular_lam3(design: Design, X, Xd, Xdd, Xddd):
    """lam_3 = (d w_p,3 / dt) / (d a33 / dt) at samples where w_p,3 = a33 = 0 (l'Hopital)."""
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
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(np.abs(a33_dot) > 0, wp3_dot / a33_dot, np.inf)


def kinetic_energy(design: Design, x, xd):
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


def kinetic_energy_rate(design: Design, x, xd, xdd):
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
        + p.I_r3 * ((qdd[..., 2] * phid + qd[..., 2] * phidd) * np.cos(d) - qd[..., 2] * phid * np.sin(d) * dd)
        + p.I_r4 * (phidd * ve + phid * ve_dot)
    )


def crossing_residual(design: Design, x, xd, xdd):
    """t_s^T w_p with t_s = [0, 0, 1] (Eq. 5; Eq. 6 with the moving-C term I_r4 (a_C . e_perp)).

    Shapes (..., 3) in, (...) out, N m.
    """
    x, xd, xdd = (_as3(n, v) for n, v in (("x", x), ("xd", xd), ("xdd", xdd)))
    X, Xd, Xdd = (a.reshape(-1, 3) for a in (x, xd, xdd))
    return _evaluate(_constants(design), X, Xd, Xdd)[_F["wp3"]].reshape(x.shape[:-1])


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


class DynamicModel:
    """The inverse dynamics of one design with its constants prepared once (model/data split).

    ``model.torques(x, xd, xdd)`` on one sample runs the kernel on plain floats (compiled when
    numba is installed), for a controller calling it once per tick; batches go through
    :func:`inverse_dynamics`.

    Examples
    --------
    >>> from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE
    >>> model = DynamicModel(PAPER_DESIGN)
    >>> tau = model.torques(PAPER_START_POSE, (0.0, 0.0, 1.0), (0.0, 0.0, 0.5))
    >>> r = inverse_dynamics(PAPER_DESIGN, PAPER_START_POSE, [0, 0, 1.0], [0, 0, 0.5])
    >>> bool(np.allclose(tau, r.tau, rtol=1e-13, atol=1e-15))
    True
    """

    def __init__(self, design: Design, *, backend: str | None = None):
        self.design = design
        self._k = _constants(design)
        self._R = design.R
        jit = _backends.compiled() if backend in (None, "compiled") else None
        self._model = jit.model if jit is not None else _backends.SCALAR.model

    def torques(self, x, xd, xdd) -> tuple[float, float, float]:
        """tau (N m) at one sample; each argument a sequence of 3 floats."""
        try:
            r = self._model(self._k, float(x[0]), float(x[1]), float(x[2]), float(xd[0]), float(xd[1]),
                            float(xd[2]), float(xdd[0]), float(xdd[1]), float(xdd[2]))
        except ZeroDivisionError:  # a leg exactly stretched or unreachable: the batch path says which
            return tuple(inverse_dynamics(self.design, x, xd, xdd).tau.tolist())
        F = _F
        a33, un3 = r[F["a33"]], math.hypot(r[F["ux3"]], r[F["uy3"]])
        if (min(r[F["h21"]], r[F["h22"]], r[F["h23"]]) < 0 or not abs(a33) >= SINGULAR_SINE * self._R * un3
                or not abs(r[F["det5"]]) > 1e-14):
            return tuple(inverse_dynamics(self.design, x, xd, xdd).tau.tolist())
        return r[F["tau1"]], r[F["tau2"]], r[F["tau3"]]
