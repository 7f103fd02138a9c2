"""Per-sample model kernels, written once and run by three backends (see :mod:`.backends`).

The source uses only arithmetic and the names of the global ``xp``: ``sin``, ``cos``, ``sqrt``,
``atan2``, ``maximum``, ``minimum`` and ``nan``. Imported normally, ``xp`` is numpy and the kernels vectorise
over arrays; :mod:`.backends` executes this same source again with ``xp`` bound to :mod:`math`
(single samples without numpy's per-call overhead); :mod:`.codegen` traces it with CasADi into C
(``kernels/c/``, built with the package: the default backend).

No kernel may branch on values: the numpy backend evaluates every branch element-wise.
"""

from collections import namedtuple

import numpy as xp  # noqa: N813  (rebound by backends)

__all__ = [
    "circle_intersection", "end_point_motion", "end_point_jerk", "leg_rates", "leg_jerk", "Leg",
    "Constants", "Output", "N_OUT", "NEAR_SINGULAR_SINE", "BIG", "INPUT_LIMIT", "alignment_sine",
    "orientation_sine", "annulus_margin", "leg", "legs", "Wrenches", "wrenches", "model", "multipliers",
    "model_batch", "N_CONSTANTS", "constants_from", "torques_only", "torque_row", "torques_batch",
    "torques_sample",
]  # fmt: skip


def circle_intersection(p1x, p1y, r1, p2x, p2y, r2, sign):
    """Intersection X of circle (P1, r1) with circle (P2, r2) with sign cross(P1P2, P1X) = sign.

    Returns ``(X_x, X_y, h2)`` where ``h2 = (h / |P1P2|)^2`` and ``h`` is the distance of X from
    the line P1P2; the circles meet only where ``h2 >= 0`` (X is then exact). Where ``h2 < 0``
    X is the foot point on the line (h clipped to 0) and the caller must reject it.
    """
    dx = p2x - p1x
    dy = p2y - p1y
    d2 = dx * dx + dy * dy
    a = (r1 * r1 - r2 * r2 + d2) / (2.0 * d2)
    h2 = r1 * r1 / d2 - a * a
    h = sign * xp.sqrt(xp.maximum(h2, 0.0))
    return p1x + a * dx - h * dy, p1y + a * dy + h * dx, h2


def end_point_motion(R, c, s, vC, aC, phid, phidd):
    """Velocity and acceleration of B3 = C + R e(phi), ``c, s = cos phi, sin phi``.

    ``vC``, ``aC`` are pairs (x, y) of C's derivatives; returns two such pairs.
    """
    v = (vC[0] - R * phid * s, vC[1] + R * phid * c)
    a = (aC[0] - R * (phidd * s + phid * phid * c), aC[1] + R * (phidd * c - phid * phid * s))
    return v, a


def end_point_jerk(R, c, s, jC, phid, phidd, phiddd):
    """Jerk of B3 = C + R e(phi) from C's jerk ``jC`` (a pair) and phi's derivatives."""
    k1 = phiddd - phid * phid * phid
    k2 = 3.0 * phid * phidd
    return (jC[0] - R * (k1 * s + k2 * c), jC[1] + R * (k1 * c - k2 * s))


def leg_rates(L1, c, s, ux, uy, vB, aB):
    """Rate and acceleration of one leg's actuated angle from the motion of its end point B.

    Differentiating u . (v_B - v_A) = 0, u = B - A, v_A = L1 qd n, n = (-sin q, cos q), e_q =
    (cos q, sin q), with den = L1 cross(e_q, u) = L1 u.n (zero at a Type 1 singularity):

        qd  = u.v_B / den
        qdd = (u.a_B + L1 qd^2 u.e_q + |w|^2) / den,                 w = v_B - v_A

    Parameters are the leg's link length ``L1`` (m), ``c, s = cos q, sin q``, ``u = (ux, uy)``
    (m) and pairs (x, y) for the end point's velocity and acceleration. Returns ``(qd, qdd)``.
    """
    un = -ux * s + uy * c
    ue = ux * c + uy * s
    den = L1 * un
    qd = (ux * vB[0] + uy * vB[1]) / den
    wx = vB[0] + L1 * qd * s
    wy = vB[1] - L1 * qd * c
    qdd = (ux * aB[0] + uy * aB[1] + L1 * qd * qd * ue + wx * wx + wy * wy) / den
    return qd, qdd


def leg_jerk(L1, c, s, ux, uy, vB, aB, jB, qd, qdd):
    """Third derivative of one leg's actuated angle (continuing :func:`leg_rates`):

    qddd = (u.j_B + 3 w.(a_B - a_A) + L1 qd^3 u.n + 3 L1 qd qdd u.e_q) / den,
    a_A = L1 qdd n - L1 qd^2 e_q.
    """
    un = -ux * s + uy * c
    ue = ux * c + uy * s
    wx = vB[0] + L1 * qd * s
    wy = vB[1] - L1 * qd * c
    aax = -L1 * (qdd * s + qd * qd * c)
    aay = L1 * (qdd * c - qd * qd * s)
    return (
        ux * jB[0]
        + uy * jB[1]
        + 3.0 * (wx * (aB[0] - aax) + wy * (aB[1] - aay))
        + L1 * qd * qd * qd * un
        + 3.0 * L1 * qd * qdd * ue
    ) / (L1 * un)


Leg = namedtuple("Leg", ["c", "s", "ux", "uy", "qd", "qdd", "h2", "b"])
"""One leg's state (:func:`leg`): c, s = cos q_1i, sin q_1i; u = B_i - A_i (m); qd_i, qdd_i; h2 of
:func:`circle_intersection` (< 0: unreachable); b = B_ii = -L1_i cross(e_qi, u_i) (m^2)."""

Constants = namedtuple(
    "Constants", ["Ox", "Oy", "L1", "L2", "gamma", "R", "J", "K", "m_rp", "I_rp", "I_r3", "I_r4"]
)
"""A design's constants for :func:`model`: base joints Ox, Oy, lengths L1, L2, working modes gamma
(3 each), R, and the reduced parameters of Eq. (2) (J = I_r1i, K = I_r2i; ``dynamics.reduced_parameters``)."""

Output = namedtuple(
    "Output",
    [
        "q1",
        "q2",
        "q3",
        "qd1",
        "qd2",
        "qd3",
        "qdd1",
        "qdd2",
        "qdd3",
        "wb1",
        "wb2",
        "wb3",
        "wp1",
        "wp2",
        "wp3",
        "lam1",
        "lam2",
        "lam3",
        "tau1",
        "tau2",
        "tau3",
        "ux1",
        "ux2",
        "ux3",
        "uy1",
        "uy2",
        "uy3",
        "b1",
        "b2",
        "b3",
        "a33",
        "det5",
        "h21",
        "h22",
        "h23",
        "scale",
        "sine",
        "fivebar_sine",
        "type1_sine1",
        "type1_sine2",
        "type1_sine3",
        "regular",
    ],
)
"""What :func:`model` returns at one sample, all floats: q, qd, qdd, w_b, w_p, lam, tau (3 each,
Eqs. 3-4), u_x, u_y, B_ii (3 each), a33 = R cross(e, u3), det5 = cross(u1, u2), h2 of each leg,
the scale of w_p,3 (root sum of squares of its terms), and the singularity sines: orientation
(C B3, A3 B3), five-bar (A1 C, A2 C) and Type 1 of each leg (O_i A_i, A_i B_i); ``regular``: every
leg reaches, no sine is within :data:`NEAR_SINGULAR_SINE` of zero and tau is finite (1.0, else 0.0;
in a batch also 0.0 where an input is not finite), so a caller that finds every sample regular has
nothing more to check."""

N_OUT = len(Output._fields)
"""The number of per-sample outputs of the kernel, the fields of :class:`Output`."""

NEAR_SINGULAR_SINE = 2e-9
"""|alignment sine| below which :func:`model` and :func:`torques_only` call a sample not regular: twice the
package's exactly-singular threshold (``singularities.SINGULAR_SINE``), so every sample that the
full model treats as singular is flagged (the caller then runs the full model there)."""

BIG = 1.7976931348623157e308
"""The largest double: |v| <= BIG is False for inf and NaN (comparisons, not ``isfinite``, so the
test also holds in code compiled with fast-math flags)."""

INPUT_LIMIT = 1e100
"""Largest |input| of a regular sample of the torque-only batch (``decoupled_rrr.checks.MAX_MAGNITUDE``,
the same value: the model's squares overflow above about 1e154); the test is False for inf and NaN."""


def alignment_sine(ax, ay, bx, by):
    """sin of the angle from vector a to vector b: cross(a, b) / (|a| |b|); zero where they align.

    Every singularity indicator of the robot is one of these (``singularities.alignment_sines``).
    """
    return (ax * by - ay * bx) / (xp.sqrt(ax * ax + ay * ay) * xp.sqrt(bx * bx + by * by))


def orientation_sine(k, x, y, phi):
    """Leg 3's orientation sine at a pose: sin of the angle from C B3 to A3 B3 (zero at the
    orientation singularity, Type 2), as ``geometry.alignment_sines(...).orientation`` of the
    inverse geometry with ``mask=True`` computes it: NaN where leg 1 or leg 3 does not reach (and
    where the inverse geometry has no answer). ``k`` is a :data:`Constants`."""
    c = xp.cos(phi)
    s = xp.sin(phi)
    b3x = x + k.R * c
    b3y = y + k.R * s
    h21 = circle_intersection(k.Ox[0], k.Oy[0], k.L1[0], x, y, k.L2[0], k.gamma[0])[2]
    a3x, a3y, h23 = circle_intersection(k.Ox[2], k.Oy[2], k.L1[2], b3x, b3y, k.L2[2], k.gamma[2])
    reach = (0.0 * xp.sqrt(h21) + 1.0) * (0.0 * xp.sqrt(h23) + 1.0)  # 1.0, or NaN where an h2 < 0
    return alignment_sine(b3x - x, b3y - y, b3x - a3x, b3y - a3y) * reach


def annulus_margin(L1, L2, d):
    """Signed distance of d inside the open interval (|L1 - L2|, L1 + L2): > 0 where a leg of links
    L1, L2 reaches a point at distance d from its base without a Type 1 singularity (m)."""
    return xp.minimum(d - abs(L1 - L2), L1 + L2 - d)


def leg(Ox, Oy, L1, L2, gam, Bx, By, vB, aB):
    """One leg: IGM for end point (Bx, By) in working mode ``gam``, then its rates. Returns a :data:`Leg`."""
    ax, ay, h2 = circle_intersection(Ox, Oy, L1, Bx, By, L2, gam)
    c = (ax - Ox) / L1
    s = (ay - Oy) / L1
    ux = Bx - ax
    uy = By - ay
    qd, qdd = leg_rates(L1, c, s, ux, uy, vB, aB)
    return Leg(c, s, ux, uy, qd, qdd, h2, -L1 * (c * uy - s * ux))


Wrenches = namedtuple("Wrenches", ["wb1", "wb2", "wb3", "wp1", "wp2", "wp3", "leg3_term", "moving_C_term"])
"""Eq. (4) at one sample (:func:`wrenches`): w_b, w_p, and the two terms of w_p,3 beside I_rp phidd."""


def legs(k, x, y, c, s, xd, yd, phid, xdd, ydd, phidd):
    """The three legs (:data:`Leg`) for the platform pose (x, y, phi), ``c, s = cos phi, sin phi``, and
    its rates: legs 1 and 2 end at C, leg 3 at B3 = C + R e(phi)."""
    vB3, aB3 = end_point_motion(k.R, c, s, (xd, yd), (xdd, ydd), phid, phidd)
    l1 = leg(k.Ox[0], k.Oy[0], k.L1[0], k.L2[0], k.gamma[0], x, y, (xd, yd), (xdd, ydd))
    l2 = leg(k.Ox[1], k.Oy[1], k.L1[1], k.L2[1], k.gamma[1], x, y, (xd, yd), (xdd, ydd))
    l3 = leg(k.Ox[2], k.Oy[2], k.L1[2], k.L2[2], k.gamma[2], x + k.R * c, y + k.R * s, vB3, aB3)
    return l1, l2, l3


def wrenches(k, c, s, phid, phidd, xdd, ydd, l1, l2, l3):
    """Eq. (4): w_b and w_p at one sample from the legs' states (see :func:`model`). Returns a
    :data:`Wrenches`."""
    J, K = k.J, k.K
    cos_d = l3.c * c + l3.s * s  # d = q13 - phi
    sin_d = l3.s * c - l3.c * s
    # Eq. (4), w_b: a_C . n_i = -xdd sin q_1i + ydd cos q_1i
    wb1 = J[0] * l1.qdd + K[0] * (-xdd * l1.s + ydd * l1.c)
    wb2 = J[1] * l2.qdd + K[1] * (-xdd * l2.s + ydd * l2.c)
    wb3 = J[2] * l3.qdd + K[2] * (-xdd * l3.s + ydd * l3.c) + k.I_r3 * (phidd * cos_d + phid * phid * sin_d)
    # Eq. (4), w_p
    wp1 = (
        k.m_rp * xdd
        - k.I_r4 * (phidd * s + phid * phid * c)
        - K[0] * (l1.qdd * l1.s + l1.qd * l1.qd * l1.c)
        - K[1] * (l2.qdd * l2.s + l2.qd * l2.qd * l2.c)
        - K[2] * (l3.qdd * l3.s + l3.qd * l3.qd * l3.c)
    )
    wp2 = (
        k.m_rp * ydd
        + k.I_r4 * (phidd * c - phid * phid * s)
        + K[0] * (l1.qdd * l1.c - l1.qd * l1.qd * l1.s)
        + K[1] * (l2.qdd * l2.c - l2.qd * l2.qd * l2.s)
        + K[2] * (l3.qdd * l3.c - l3.qd * l3.qd * l3.s)
    )
    leg3_term = k.I_r3 * (l3.qdd * cos_d - l3.qd * l3.qd * sin_d)
    moving_C_term = k.I_r4 * (-xdd * s + ydd * c)
    wp3 = k.I_rp * phidd + leg3_term + moving_C_term  # t_s^T w_p (Eqs. 5-6)
    return Wrenches(wb1, wb2, wb3, wp1, wp2, wp3, leg3_term, moving_C_term)


def model(k, x, y, phi, xd, yd, phid, xdd, ydd, phidd):
    """The whole per-sample model: IGM, joint rates, w_b, w_p (Eq. 4), lambda and tau (Eq. 3).

    ``k`` is a :data:`Constants`. Returns an :data:`Output`. With n_i = (-sin q_1i, cos q_1i),
    e_perp = (-sin phi, cos phi), d = q_13 - phi and a_C = (xdd, ydd) (``dynamics`` docstring)::

        w_b,i = J_i qdd_i + K_i (a_C . n_i)   [+ I_r3 (phidd cos d + phid^2 sin d) for i = 3]
        w_p,1 = m_rp xdd - sum_i K_i (qdd_i sin q_1i + qd_i^2 cos q_1i)
                - I_r4 (phidd sin phi + phid^2 cos phi)
        w_p,2 = m_rp ydd + sum_i K_i (qdd_i cos q_1i - qd_i^2 sin q_1i)
                + I_r4 (phidd cos phi - phid^2 sin phi)
        w_p,3 = I_rp phidd + I_r3 (qdd_3 cos d - qd_3^2 sin d) + I_r4 (a_C . e_perp)
        A^T lam = w_p,   tau = w_b - B^T lam                                      (Eq. 3)

    lam and tau use lam_3 = w_p,3 / a33 (infinite or NaN at an orientation singularity, where the
    caller takes the limit). Named tuples only (no lists): the compiled backend allocates nothing.
    """
    c = xp.cos(phi)
    s = xp.sin(phi)
    l1, l2, l3 = legs(k, x, y, c, s, xd, yd, phid, xdd, ydd, phidd)
    w = wrenches(k, c, s, phid, phidd, xdd, ydd, l1, l2, l3)
    wb1, wb2, wb3, wp1, wp2, wp3 = w.wb1, w.wb2, w.wb3, w.wp1, w.wp2, w.wp3
    leg3_term, moving_C_term = w.leg3_term, w.moving_C_term
    scale = xp.sqrt((k.I_rp * phidd) ** 2 + leg3_term * leg3_term + moving_C_term * moving_C_term)
    a33 = k.R * (c * l3.uy - s * l3.ux)
    det5 = l1.ux * l2.uy - l2.ux * l1.uy
    lam3 = wp3 / a33
    ux = (l1.ux, l2.ux, l3.ux)
    uy = (l1.uy, l2.uy, l3.uy)
    b = (l1.b, l2.b, l3.b)
    lam1, lam2, tau1, tau2, tau3 = multipliers(ux, uy, b, (wb1, wb2, wb3), wp1, wp2, det5, lam3)
    n1 = xp.sqrt(l1.ux * l1.ux + l1.uy * l1.uy)
    n2 = xp.sqrt(l2.ux * l2.ux + l2.uy * l2.uy)
    n3 = xp.sqrt(l3.ux * l3.ux + l3.uy * l3.uy)
    sine, fivebar = a33 / (k.R * n3), det5 / (n1 * n2)
    t1, t2, t3 = -b[0] / (k.L1[0] * n1), -b[1] / (k.L1[1] * n2), -b[2] / (k.L1[2] * n3)
    e = NEAR_SINGULAR_SINE
    regular = (
        (l1.h2 >= 0.0)
        & (l2.h2 >= 0.0)
        & (l3.h2 >= 0.0)
        & (abs(sine) > e)
        & (abs(fivebar) > e)
        & (abs(t1) > e)
        & (abs(t2) > e)
        & (abs(t3) > e)
        & (abs(tau1) <= BIG)
        & (abs(tau2) <= BIG)
        & (abs(tau3) <= BIG)
    )
    return Output(
        xp.atan2(l1.s, l1.c),
        xp.atan2(l2.s, l2.c),
        xp.atan2(l3.s, l3.c),
        l1.qd,
        l2.qd,
        l3.qd,
        l1.qdd,
        l2.qdd,
        l3.qdd,
        wb1,
        wb2,
        wb3,
        wp1,
        wp2,
        wp3,
        lam1,
        lam2,
        lam3,
        tau1,
        tau2,
        tau3,
        ux[0],
        ux[1],
        ux[2],
        uy[0],
        uy[1],
        uy[2],
        b[0],
        b[1],
        b[2],
        a33,
        det5,
        l1.h2,
        l2.h2,
        l3.h2,
        scale,
        sine,
        fivebar,
        t1,
        t2,
        t3,
        1.0 * regular,
    )


def multipliers(ux, uy, b, wb, wp1, wp2, det5, lam3):
    """Eq. (3) given lam_3: lam_1, lam_2 from rows 1-2 of A^T lam = w_p, then tau = w_b - B^T lam.

    A's first two columns are (u_x, u_y) of the legs and B = diag(b); returns (lam1, lam2, tau1, tau2, tau3).
    """
    r1 = wp1 - ux[2] * lam3
    r2 = wp2 - uy[2] * lam3
    lam1 = (r1 * uy[1] - ux[1] * r2) / det5
    lam2 = (ux[0] * r2 - uy[0] * r1) / det5
    return lam1, lam2, wb[0] - b[0] * lam1, wb[1] - b[1] * lam2, wb[2] - b[2] * lam3


def model_batch(a, X, Xd, Xdd, out):
    """:func:`model` at each row of X, Xd, Xdd (N, 3) into ``out`` (N_OUT, N), rows in :data:`Output`
    order; ``a`` is the flat constants (:func:`constants_from`). For the compiled backend."""
    k = constants_from(a)
    for n in range(X.shape[0]):
        r = model(k, X[n, 0], X[n, 1], X[n, 2], Xd[n, 0], Xd[n, 1], Xd[n, 2], Xdd[n, 0], Xdd[n, 1], Xdd[n, 2])
        for m in range(N_OUT):
            out[m, n] = r[m]
        for j in range(3):
            if not (abs(X[n, j]) <= BIG and abs(Xd[n, j]) <= BIG and abs(Xdd[n, j]) <= BIG):
                out[N_OUT - 1, n] = 0.0


N_CONSTANTS = 26
"""Length of a design's constants as one flat array (:func:`constants_from`): the compiled batches
take that array, cheaper to pass than the named tuple."""


def constants_from(a):
    """The :data:`Constants` held in the flat array ``a`` (length :data:`N_CONSTANTS`, fields in order)."""
    return Constants(
        (a[0], a[1], a[2]),
        (a[3], a[4], a[5]),
        (a[6], a[7], a[8]),
        (a[9], a[10], a[11]),
        (a[12], a[13], a[14]),
        a[15],
        (a[16], a[17], a[18]),
        (a[19], a[20], a[21]),
        a[22],
        a[23],
        a[24],
        a[25],
    )


def torques_only(k, x, y, phi, xd, yd, phid, xdd, ydd, phidd):
    """tau of Eq. (3) alone at one sample (no joint angles, no singularity sines), and whether the
    sample is regular. Returns ``(tau1, tau2, tau3, regular)``.

    The same Eqs. (3)-(4) as :func:`model`: the legs, w_b and w_p, lam_3 = w_p,3 / a33 and
    :func:`multipliers`. ``regular`` is False where a leg does not reach, where the platform
    (C B3, A3 B3), the five-bar (A1 C, A2 C) or a leg (O_i A_i, A_i B_i) is within
    :data:`NEAR_SINGULAR_SINE` of aligned, or where a torque is not finite: there the caller takes
    the full model's answer (the finite limit, inf, or an error). The tests compare squares, so no
    square root is taken.
    """
    c = xp.cos(phi)
    s = xp.sin(phi)
    l1, l2, l3 = legs(k, x, y, c, s, xd, yd, phid, xdd, ydd, phidd)
    w = wrenches(k, c, s, phid, phidd, xdd, ydd, l1, l2, l3)
    a33 = k.R * (c * l3.uy - s * l3.ux)
    det5 = l1.ux * l2.uy - l2.ux * l1.uy
    lam1, lam2, tau1, tau2, tau3 = multipliers(
        (l1.ux, l2.ux, l3.ux),
        (l1.uy, l2.uy, l3.uy),
        (l1.b, l2.b, l3.b),
        (w.wb1, w.wb2, w.wb3),
        w.wp1,
        w.wp2,
        det5,
        w.wp3 / a33,
    )
    e2 = NEAR_SINGULAR_SINE * NEAR_SINGULAR_SINE
    n1 = l1.ux * l1.ux + l1.uy * l1.uy  # |u_i|^2
    n2 = l2.ux * l2.ux + l2.uy * l2.uy
    n3 = l3.ux * l3.ux + l3.uy * l3.uy
    regular = (
        (l1.h2 >= 0.0)
        & (l2.h2 >= 0.0)
        & (l3.h2 >= 0.0)
        & (a33 * a33 > e2 * k.R * k.R * n3)
        & (det5 * det5 > e2 * n1 * n2)
        & (l1.b * l1.b > e2 * k.L1[0] * k.L1[0] * n1)
        & (l2.b * l2.b > e2 * k.L1[1] * k.L1[1] * n2)
        & (l3.b * l3.b > e2 * k.L1[2] * k.L1[2] * n3)
        & (abs(tau1) <= BIG)
        & (abs(tau2) <= BIG)
        & (abs(tau3) <= BIG)
    )
    return tau1, tau2, tau3, regular


def torque_row(a, X, Xd, Xdd, out, n):
    """:func:`torques_only` at row n of X, Xd, Xdd into row n of ``out`` (``a``: the flat constants);
    NaN torques and 1 returned where the sample is not regular or an input is not finite or above
    :data:`INPUT_LIMIT` in size, else 0."""
    k = constants_from(a)
    finite = True
    for j in range(3):
        finite = (
            finite
            and abs(X[n, j]) <= INPUT_LIMIT
            and abs(Xd[n, j]) <= INPUT_LIMIT
            and abs(Xdd[n, j]) <= INPUT_LIMIT
        )
    r = torques_only(
        k, X[n, 0], X[n, 1], X[n, 2], Xd[n, 0], Xd[n, 1], Xd[n, 2], Xdd[n, 0], Xdd[n, 1], Xdd[n, 2]
    )
    if finite and r[3]:
        out[n, 0] = r[0]
        out[n, 1] = r[1]
        out[n, 2] = r[2]
        return 0
    out[n, 0] = out[n, 1] = out[n, 2] = xp.nan
    return 1


def torques_batch(a, X, Xd, Xdd, out):
    """:func:`torques_only` at each row of X, Xd, Xdd (N, 3) into ``out`` (N, 3); ``a`` is the flat
    constants (:func:`constants_from`). A sample that is not regular, or whose inputs are not all
    finite, gets NaN torques. Returns the number of such samples. For the compiled backend."""
    flagged = 0
    for n in range(X.shape[0]):
        flagged += torque_row(a, X, Xd, Xdd, out, n)
    return flagged


def torques_sample(a, x, y, phi, xd, yd, phid, xdd, ydd, phidd):
    """:func:`torques_only` at one sample with the flat constants ``a``; for the compiled backend."""
    return torques_only(constants_from(a), x, y, phi, xd, yd, phid, xdd, ydd, phidd)
