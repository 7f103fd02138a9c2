"""C from three circles: the platform point estimated near the five-bar's singularity.

From the actuated encoders alone, C is the intersection of two circles, (A1, L2_1) and (A2, L2_2),
in a chosen branch (the five-bar's assembly mode mu). Near the five-bar's Type 2 singularity (A1, C,
A2 aligned) the two circles are nearly tangent: their common tangent there is n, the one direction
in which C moves with the actuators locked, and an error dL on a length moves the nominal
intersection along n by about sqrt(L dL) (the circles' offset grows like h^2): measured on
``examples/fivebar_crossing.toml`` under the default conditions, 7 mm 25 mm before the curve and
20 mm on it, for length errors of 0.5 mm (``docs/control.md``). The mirror branch is 2h away.

With the platform sensor, leg 3 gives a third circle: B3 = C + R e(phi) lies on (A3, L2_3), so C lies
on the circle of centre P3 = A3 - R e(phi_m) and radius L2_3, which crosses the five-bar's circles
along u3 = B3 - A3: C is pinned along n whenever u3 . n is not 0 (the five-bar's t_s then has a
phi part, -u3.n / a33). :func:`three_circle_point` fits C to the three circles by Gauss-Newton from a
prediction (the previous estimate moved on by the estimated velocity over one period): continuity
chooses the branch, and the fit's error is of the order of the length errors, with no square root.

    r_i(C) = |C - P_i| - L_i,  i = 1, 2, 3;   J_i = (C - P_i)^T / |C - P_i|
    C <- C - (J^T J)^-1 J^T r                                         (Gauss-Newton step)

Plain floats (a control step's budget is tens of microseconds).
"""

from __future__ import annotations

import math

__all__ = ["three_circle_point", "GAUSS_NEWTON_STEPS"]

GAUSS_NEWTON_STEPS = 4
"""Gauss-Newton steps of :func:`three_circle_point` from the prediction (one period of motion away,
some 0.1 mm: two steps reach the fit to rounding; four leave margin)."""


def three_circle_point(centres, radii, start, *, steps: int = GAUSS_NEWTON_STEPS) -> tuple[float, float]:
    """The point (x, y), m, nearest in least squares to three circles, by Gauss-Newton from ``start``.

    Parameters
    ----------
    centres : sequence of 3 pairs of float
        The circles' centres P_i (m): A1, A2 and A3 - R e(phi) for the robot's C.
    radii : sequence of 3 float
        Their radii L_i (m): L2_1, L2_2, L2_3.
    start : pair of float
        The first iterate (m): the prediction of C (continuity picks the five-bar's branch).
    steps : int
        Gauss-Newton steps.

    Returns
    -------
    (x, y) : tuple of float
        The point minimising sum_i (|C - P_i| - L_i)^2 (m) near ``start``; ``start`` itself where
        the normal equations are singular (every centre on one line through it).

    Examples
    --------
    >>> x, y = three_circle_point([(0.0, 0.0), (2.0, 0.0), (2.0, 2.0)], [math.sqrt(2)] * 3, (1.1, 0.9))
    >>> round(x, 12), round(y, 12)
    (1.0, 1.0)
    """
    cx, cy = float(start[0]), float(start[1])
    for _ in range(steps):
        jxx = jxy = jyy = gx = gy = 0.0
        for (px, py), radius in zip(centres, radii, strict=True):
            dx, dy = cx - px, cy - py
            rho = math.hypot(dx, dy)
            if rho == 0.0:
                continue
            ux, uy, r = dx / rho, dy / rho, rho - radius
            jxx, jxy, jyy = jxx + ux * ux, jxy + ux * uy, jyy + uy * uy
            gx, gy = gx + ux * r, gy + uy * r
        det = jxx * jyy - jxy * jxy
        if not det > 1e-12:
            break
        cx -= (jyy * gx - jxy * gy) / det
        cy -= (jxx * gy - jxy * gx) / det
    return cx, cy
