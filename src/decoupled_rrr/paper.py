"""The seed paper's printed values, held once, and the small computations they imply.

Seed: S. Briot, V. Arakelian, D. Chablat, P. Wenger, RoManSy 19 (2012), hal-00687694. These are
the paper's results as printed, not inputs of the model: the report and the tests compare them
with the model's values, computed at run time. Numbers only: this module imports numpy and nothing
of the package (it sits below every other layer).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from typing import Any

__all__ = [
    "PAPER_CITATION",
    "PAPER_SINGULAR_DEG",
    "PAPER_S_COEFFICIENTS",
    "PAPER_SEGMENT_TIMES",
    "PAPER_PHI_START_DEG",
    "PAPER_PHI_END_DEG",
    "printed_s_coefficients",
    "poly_value",
    "implied_singular_angles",
    "s3_high_order_from_printed_low_order",
    "segment_coefficients",
]

# the seed's title block
PAPER_CITATION = (
    'S. Briot, V. Arakelian, D. Chablat, P. Wenger, "Optimal Force Generation of 3-RRR Decoupled Planar '
    'Robots for Ensuring Unlimited Platform Rotation", RoManSy 19, Springer, 2012, pp. 109-116 (hal-00687694)'
)
"""The seed paper, as the report and the summaries cite it."""

# seed, Section 3.2 (text after Eq. 9)
PAPER_SINGULAR_DEG = (269.0, 328.0)
"""Section 3.2: "Singularities will appear for phi_s1 ~ 269 deg and phi_s2 ~ 328 deg"."""

# seed, Section 3.2, the three polynomials printed after Eq. (9)
PAPER_S_COEFFICIENTS = (
    {4: 441.8819, 5: -2074.5386, 6: 3411.5717, 7: -1932.0441},
    {1: 0.1690, 2: 0.0159, 4: 443.8291, 5: -2116.1982, 6: 3521.1306, 7: -2011.4236},
    {1: 2.4400, 2: 3.8429, 4: 15.8838, 5: -316.3353, 6: 746.8231, 7: -506.5084},
)
"""Section 3.2, the polynomials s_1, s_2, s_3 printed after Eq. (9): coefficient of (t - t_k)^n by n,
t_k = 0, 0.5, 1 s (the printed "0.1690t" of s_2 is 0.1690 (t - t_f1)); powers not printed are 0."""

# seed, Section 3.2 (the knots of Eq. 9)
PAPER_SEGMENT_TIMES = (0.0, 0.5, 1.0, 1.5)
"""Section 3.2: t_0 = 0, t_f1 = 0.5 s, t_f2 = 1 s, t_f3 = 1.5 s."""

# seed, Eq. (9)
PAPER_PHI_START_DEG, PAPER_PHI_END_DEG = 90.0, 450.0
"""Eq. (9): phi runs from 90 deg to 450 deg."""


def printed_s_coefficients() -> np.ndarray:
    """:data:`PAPER_S_COEFFICIENTS` as a dense array: row k, column n is the coefficient of (t - t_k)^n.

    Examples
    --------
    >>> printed_s_coefficients()[1, :3].tolist()
    [0.0, 0.169, 0.0159]
    """
    out = np.zeros((len(PAPER_S_COEFFICIENTS), 8))
    for k, row in enumerate(PAPER_S_COEFFICIENTS):
        for n, v in row.items():
            out[k, n] = v
    return out


def poly_value(coeffs, h, derivative: int = 0) -> float:
    """d^k/dt^k of sum_n c_n t^n at t = h."""
    out = 0.0
    for n, cn in enumerate(coeffs):
        if n < derivative:
            continue
        out += cn * math.perm(n, derivative) * h ** (n - derivative)
    return out


def implied_singular_angles(
    s2_rate: float, s3_rate: float, *, start_deg: float = 90.0, turn_deg: float = 360.0
) -> tuple[float, float]:
    """Singular angles implied by the printed s_2'(t_f1) and s_3'(t_f2) (deg).

    The paper's rule s_k'(t_fk) = 1 with phid continuous at the knots gives
    s_2'(t_f1) = Delta_1 / Delta_2 and s_3'(t_f2) = Delta_2 / Delta_3, with
    Delta_1 + Delta_2 + Delta_3 = 360 deg, so Delta_2 = 360 / (s_2' + 1 + 1 / s_3').
    """
    d2 = turn_deg / (s2_rate + 1.0 + 1.0 / s3_rate)
    phi1 = start_deg + s2_rate * d2
    return phi1, phi1 + d2


def s3_high_order_from_printed_low_order() -> list[float]:
    """s_3's degree-4..7 coefficients implied by its printed degree-1 and -2 ones.

    Solves s_3(t_f3) = 1 and s_3' = s_3'' = s_3''' = 0 at t_f3 for the four higher coefficients,
    given the printed s_3'(t_f2) and s_3''(t_f2) / 2 (and no degree-0 or -3 term).

    Examples
    --------
    >>> np.allclose(s3_high_order_from_printed_low_order(), printed_s_coefficients()[2, 4:], rtol=1e-4)
    True
    """
    printed = printed_s_coefficients()
    h = np.diff(PAPER_SEGMENT_TIMES)
    low = [0.0, printed[2, 1], printed[2, 2], 0.0]
    A = np.array([[math.perm(n, d) * h[2] ** (n - d) for n in range(4, 8)] for d in range(4)])
    b = np.array([1.0, 0.0, 0.0, 0.0]) - np.array([poly_value(low, h[2], d) for d in range(4)])
    return np.linalg.solve(A, b).tolist()


def segment_coefficients(plan: Any) -> tuple[np.ndarray, np.ndarray]:
    """The plan's phi law as the paper's s_k: coefficients of (t - t_k)^n, n = 0..7, shape (K, 8).

    phi(t) = phi_k + Delta_k s_k(t) on segment k (Eq. 9), so s_k's coefficients are the power
    coefficients of phi on that segment divided by the segment's angle Delta_k, with the constant
    term phi_k removed. Returns ``(coefficients, Delta)`` with Delta in rad, shape (K,).
    """
    c = np.array(plan.motion.phi.power_coefficients(), dtype=float)
    knots = plan.motion.phi.knots
    phi_knots = plan.motion.phi.evaluate(knots)[0]
    delta = np.diff(phi_knots)
    s = c / delta[:, None]
    s[:, 0] = (c[:, 0] - phi_knots[:-1]) / delta
    return s, delta
