"""Print every number that docs/paper-notes.md quotes: the model's values beside the seed's.

Run: ``.venv/bin/python docs/paper_numbers.py``. tests/test_paper_values.py asserts the same.
"""

from __future__ import annotations

import math

import numpy as np

from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE
from decoupled_rrr.dynamics import point_masses, reduced_parameters
from decoupled_rrr.paper import PAPER_SINGULAR_DEG as PAPER_PHI_S_DEG
from decoupled_rrr.paper import printed_s_coefficients
from decoupled_rrr.planning import Method, plan_paper
from decoupled_rrr.singularities import full_rotation, orientation_singularities

# the seed's printed values (decoupled_rrr.paper): coefficients of s_k in powers of (t - t_{k-1}), shape (3,
# 8)
PAPER_S = printed_s_coefficients()


def model_s_coefficients(plan):
    """Power coefficients of s_k = (phi - phi_{k-1}) / Delta_k per segment, shape (3, 8)."""
    c = plan.motion.phi.power_coefficients().copy()
    knots_phi = np.concatenate(
        [[plan.spec.phi_start], plan.singular_phi, [plan.spec.phi_start + 2 * math.pi]]
    )
    delta = np.diff(knots_phi)
    c[:, 0] -= knots_phi[:-1]
    return c / delta[:, None], delta


def main():
    d = PAPER_DESIGN
    C = PAPER_START_POSE[:2]
    s = orientation_singularities(d, C)
    print("singular angles (deg), model:", np.round(np.degrees(s.phi), 4), " paper:", PAPER_PHI_S_DEG)
    print(
        "q13 at the singular configurations (deg, in [0, 360)):",
        np.round(np.degrees(s.q13) % 360, 2),
        " <- the seed's printed 'phi_s'",
    )
    alt = orientation_singularities(d, C, working=(1, -1, -1))
    print("  other leg-3 working mode (deg):", np.round(np.degrees(alt.phi), 4))
    fr = full_rotation(d, C)
    print("q13 range (deg):", np.round(np.degrees(fr.q13_range), 4), " margin (m):", round(fr.margin, 6))
    p = reduced_parameters(d)
    print(
        "reduced parameters:",
        {k: np.round(getattr(p, k), 6).tolist() for k in ("J", "K", "m_rp", "I_rp", "I_r3", "I_r4")},
    )
    print("point masses m_2i1, m_2i2, m_2i3:", [np.round(m, 6).tolist() for m in point_masses(d)])
    case2 = plan_paper(method=Method.CROSSING)
    cs, delta = model_s_coefficients(case2)
    print("segment angles Delta_k (deg):", np.round(np.degrees(delta), 4))
    np.set_printoptions(suppress=True, linewidth=150)
    for k in range(3):
        print(f"s{k + 1} model:", np.round(cs[k], 4))
        print(f"s{k + 1} paper:", PAPER_S[k])
        nz = PAPER_S[k] != 0
        print("   relative diff:", np.round((cs[k][nz] - PAPER_S[k][nz]) / np.abs(PAPER_S[k][nz]), 6))
    # the phi acceleration the crossing condition sets at each crossing, as s_k''
    acc = case2.motion.phi.evaluate(case2.singular_times)[2]
    print(
        "phidd at crossings (rad/s^2):",
        np.round(acc, 6),
        " as s1''(tf1), s2''(tf2):",
        np.round(acc / delta[:2], 6),
    )
    print(
        "  paper: s1''(tf1) = 0.0318 / 0.1690 =",
        round(0.0318 / 0.1690, 5),
        ", s2''(tf2) = 2 * 3.8429 / 2.44 =",
        round(2 * 3.8429 / 2.44, 5),
    )
    # singular angles implied by the paper's printed coefficients (velocity continuity)
    d1, d2 = PAPER_S[1][1], PAPER_S[2][1]  # Delta1/Delta2 and Delta2/Delta3
    b = 360.0 / (d1 + 1 + 1 / d2)
    print(
        "angles implied by the printed s2'(tf1)=0.1690, s3'(tf2)=2.44 (deg):",
        round(90 + d1 * b, 3),
        round(90 + d1 * b + b, 3),
    )
    for m in (Method.POLYNOMIAL, Method.CROSSING, Method.OPTIMAL):
        pl = plan_paper(method=m)
        print(
            f"{m.value}: singular times {np.round(pl.singular_times, 6)},"
            f" peak |tau| {np.round(pl.peak_tau, 4)}, unbounded {pl.unbounded},"
            f" residual {pl.max_condition_residual:.2e}"
        )
        if m is Method.OPTIMAL:
            v = pl.motion.phi.evaluate(pl.singular_times)[1]
            print(f"  optimal crossing speeds (rad/s): {np.round(v, 3)}")
    print("Case 2 peak |tau1|, |tau2| with C fixed (N m):", np.round(case2.peak_tau[:2], 4))


if __name__ == "__main__":
    main()
