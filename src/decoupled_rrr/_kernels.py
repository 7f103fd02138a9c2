"""Per-sample model kernels, written once and run by three backends (see :mod:`_backends`).

The source uses only arithmetic and the functions of the global ``xp``: ``sin``, ``cos``,
``sqrt``, ``atan2`` and ``maximum``. Imported normally, ``xp`` is numpy and the kernels vectorise
over arrays; :mod:`_backends` executes this same source again with ``xp`` bound to :mod:`math`
(single samples without numpy's per-call overhead) and, when numba is installed, compiles that
copy (fused loops over a batch).

No kernel may branch on values: the numpy backend evaluates every branch element-wise.
"""

import numpy as xp  # noqa: N813  (rebound by _backends)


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


N_OUT = 41
"""Length of the tuple returned by :func:`model`."""


def leg(Ox, Oy, L1, L2, gam, Bx, By, vB, aB):
    """One leg: IGM for end point (Bx, By), then its rates.

    Returns ``(c, s, ux, uy, qd, qdd, h2, Bii)``: cos and sin of q, u = B - A, the rates, h2 of
    :func:`circle_intersection` (< 0: unreachable) and B's diagonal entry -L1 cross(e_q, u).
    """
    ax, ay, h2 = circle_intersection(Ox, Oy, L1, Bx, By, L2, gam)
    c = (ax - Ox) / L1
    s = (ay - Oy) / L1
    ux = Bx - ax
    uy = By - ay
    qd, qdd = leg_rates(L1, c, s, ux, uy, vB, aB)
    return c, s, ux, uy, qd, qdd, h2, -L1 * (c * uy - s * ux)


def model(k, x, y, phi, xd, yd, phid, xdd, ydd, phidd):
    """The whole per-sample model: IGM, joint rates, w_b, w_p (Eq. 4), lambda and tau (Eq. 3).

    ``k`` holds the design's constants (``dynamics._constants``). Returns a flat tuple of
    :data:`N_OUT` values, named in ``dynamics.KERNEL_FIELDS``: q, qd, qdd, w_b, w_p, lam, tau
    (3 each), u_x, u_y, B_ii (3 each), a33, det5, h2 of each leg, the scale of w_p,3, and the
    singularity sines (orientation, five-bar, Type 1 of each leg; see ``InverseDynamics``). lam and
    tau use lam_3 = w_p,3 / a33 (infinite or NaN at an orientation singularity, where the caller
    takes the limit). Tuples only (no lists): the compiled backend then allocates nothing.
    """
    Ox, Oy, L1, L2, gam, R, J, K, m_rp, I_rp, I_r3, I_r4 = k
    c = xp.cos(phi)
    s = xp.sin(phi)
    vB3, aB3 = end_point_motion(R, c, s, (xd, yd), (xdd, ydd), phid, phidd)
    g1 = leg(Ox[0], Oy[0], L1[0], L2[0], gam[0], x, y, (xd, yd), (xdd, ydd))
    g2 = leg(Ox[1], Oy[1], L1[1], L2[1], gam[1], x, y, (xd, yd), (xdd, ydd))
    g3 = leg(Ox[2], Oy[2], L1[2], L2[2], gam[2], x + R * c, y + R * s, vB3, aB3)
    # cos, sin of q13 - phi
    cd = g3[0] * c + g3[1] * s
    sd = g3[1] * c - g3[0] * s
    wb1 = J[0] * g1[5] + K[0] * (-xdd * g1[1] + ydd * g1[0])
    wb2 = J[1] * g2[5] + K[1] * (-xdd * g2[1] + ydd * g2[0])
    wb3 = J[2] * g3[5] + K[2] * (-xdd * g3[1] + ydd * g3[0]) + I_r3 * (phidd * cd + phid * phid * sd)
    wp1 = (m_rp * xdd - I_r4 * (phidd * s + phid * phid * c)
           - K[0] * (g1[5] * g1[1] + g1[4] * g1[4] * g1[0])
           - K[1] * (g2[5] * g2[1] + g2[4] * g2[4] * g2[0])
           - K[2] * (g3[5] * g3[1] + g3[4] * g3[4] * g3[0]))
    wp2 = (m_rp * ydd + I_r4 * (phidd * c - phid * phid * s)
           + K[0] * (g1[5] * g1[0] - g1[4] * g1[4] * g1[1])
           + K[1] * (g2[5] * g2[0] - g2[4] * g2[4] * g2[1])
           + K[2] * (g3[5] * g3[0] - g3[4] * g3[4] * g3[1]))
    t3a = I_r3 * (g3[5] * cd - g3[4] * g3[4] * sd)
    t3b = I_r4 * (-xdd * s + ydd * c)
    wp3 = I_rp * phidd + t3a + t3b
    scale = xp.sqrt((I_rp * phidd) ** 2 + t3a * t3a + t3b * t3b)
    a33 = R * (c * g3[3] - s * g3[2])
    det5 = g1[2] * g2[3] - g2[2] * g1[3]
    lam3 = wp3 / a33
    ux = (g1[2], g2[2], g3[2])
    uy = (g1[3], g2[3], g3[3])
    Bii = (g1[7], g2[7], g3[7])
    lam1, lam2, tau1, tau2, tau3 = multipliers(ux, uy, Bii, (wb1, wb2, wb3), wp1, wp2, det5, lam3)
    n1 = xp.sqrt(ux[0] * ux[0] + uy[0] * uy[0])
    n2 = xp.sqrt(ux[1] * ux[1] + uy[1] * uy[1])
    n3 = xp.sqrt(ux[2] * ux[2] + uy[2] * uy[2])
    return (
        xp.atan2(g1[1], g1[0]), xp.atan2(g2[1], g2[0]), xp.atan2(g3[1], g3[0]),
        g1[4], g2[4], g3[4], g1[5], g2[5], g3[5],
        wb1, wb2, wb3, wp1, wp2, wp3, lam1, lam2, lam3, tau1, tau2, tau3,
        ux[0], ux[1], ux[2], uy[0], uy[1], uy[2], Bii[0], Bii[1], Bii[2],
        a33, det5, g1[6], g2[6], g3[6], scale,
        a33 / (R * n3), det5 / (n1 * n2), -Bii[0] / (L1[0] * n1), -Bii[1] / (L1[1] * n2), -Bii[2] / (L1[2] * n3),
    )


def multipliers(ux, uy, Bii, wb, wp1, wp2, det5, lam3):
    """lam_1, lam_2 from rows 1-2 of A^T lam = w_p given lam_3; then tau = w_b - B^T lam (Eq. 3)."""
    r1 = wp1 - ux[2] * lam3
    r2 = wp2 - uy[2] * lam3
    lam1 = (r1 * uy[1] - ux[1] * r2) / det5
    lam2 = (ux[0] * r2 - uy[0] * r1) / det5
    return lam1, lam2, wb[0] - Bii[0] * lam1, wb[1] - Bii[1] * lam2, wb[2] - Bii[2] * lam3


def model_batch(k, X, Xd, Xdd, out):
    """:func:`model` at each row of X, Xd, Xdd (N, 3) into ``out`` (N_OUT, N); for the compiled backend."""
    for n in range(X.shape[0]):
        r = model(k, X[n, 0], X[n, 1], X[n, 2], Xd[n, 0], Xd[n, 1], Xd[n, 2], Xdd[n, 0], Xdd[n, 1], Xdd[n, 2])
        for m in range(N_OUT):
            out[m, n] = r[m]
