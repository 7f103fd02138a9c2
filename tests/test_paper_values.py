"""The seed's printed values against the model (published values; see docs/paper-notes.md).

Each printed number is a constant with its source; the model's values are computed here. Where the
seed and the model agree the test asserts agreement to the stated tolerance; where they disagree
it asserts the disagreement, so that a change in the model that hides it fails.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from decoupled_rrr import paper
from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE
from decoupled_rrr.planning import Method, plan_paper
from decoupled_rrr.singularities import orientation_singularities

PAPER_S = paper.printed_s_coefficients()  # seed, Section 3.2, after Eq. (9)


def test_design_defaults_are_section_3_2():
    d = PAPER_DESIGN  # Section 3.2, from Chablat et al. (ARK 2012)
    assert (d.R, d.L1, d.L2, d.xO2, d.xO3, d.yO3) == (0.1, (0.33,) * 3, (0.33,) * 3, 0.1, 0.05, 0.6)
    assert (d.m1, d.m2, d.mp, d.I1, d.I2, d.Ip) == (
        (1.0,) * 3,
        (1.0,) * 3,
        0.5,
        (0.009,) * 3,
        (0.009,) * 3,
        0.0017,
    )
    assert np.allclose(PAPER_START_POSE, [-0.1, 0.45, math.pi / 2])


def test_printed_singular_angles_disagree_with_the_model():
    # Section 3.2: "phi_s1 ~ 269 deg and phi_s2 ~ 328 deg"; no working mode of leg 3 gives them.
    for w3 in (1, -1):
        phi = np.degrees(orientation_singularities(PAPER_DESIGN, (-0.1, 0.45), working=(1, -1, w3)).phi)
        assert np.min(np.abs(phi[:, None] - np.array(paper.PAPER_SINGULAR_DEG)[None])) > 5.0


def test_printed_singular_angles_are_q13_at_the_singularities():
    # the printed 269 and 328 deg are actuator 3's angle there (Fig. 3b plots q13), not phi
    q13 = np.degrees(orientation_singularities(PAPER_DESIGN, (-0.1, 0.45)).q13) % 360
    assert np.allclose(q13, paper.PAPER_SINGULAR_DEG, atol=0.25)


def test_printed_coefficients_imply_the_models_singular_angles():
    d1, d2 = PAPER_S[1][1], PAPER_S[2][1]  # s2'(tf1) = Delta1/Delta2, s3'(tf2) = Delta2/Delta3
    b = 360.0 / (d1 + 1 + 1 / d2)
    implied = np.array([90 + d1 * b, 90 + d1 * b + b])
    model = np.degrees(orientation_singularities(PAPER_DESIGN, (-0.1, 0.45)).phi)
    assert np.allclose(implied, model, atol=0.02)


def test_case2_coefficients_agree_with_the_printed_ones(case2):
    cs, _ = paper.segment_coefficients(case2)
    nz = PAPER_S != 0
    rel = np.abs(cs[nz] - PAPER_S[nz]) / np.abs(PAPER_S[nz])
    # s1 to 1e-5; all but s3's t^4 term to 2.5e-3; that one (a small difference of large terms) to 1.5 %
    assert np.all(rel[: np.count_nonzero(nz[0])] < 1e-5)
    assert np.sort(rel)[-2] < 2.5e-3 and rel.max() < 0.015
    # terms the conditions make zero are zero
    assert np.allclose(cs[~nz], 0, atol=1e-9)


def test_crossing_accelerations_against_the_printed_ones(case2):
    _, delta = paper.segment_coefficients(case2)
    s_dd = case2.motion.phi.evaluate(case2.singular_times)[2] / delta[:2]
    assert s_dd[0] == pytest.approx(0.0318 / 0.1690, rel=2e-3)  # printed 2 * 0.0159 / 0.1690
    # second crossing: 0.11 % below what the printed s3 implies (2 * 3.8429 / 2.44), unexplained
    assert s_dd[1] == pytest.approx(2 * 3.8429 / 2.44, rel=2e-3)
    assert s_dd[1] < 2 * 3.8429 / 2.44


def test_case1_unbounded_case2_finite(case2):
    case1 = plan_paper(method=Method.POLYNOMIAL)
    assert case1.unbounded and case1.max_condition_residual > 0.1  # Fig. 2a
    assert not case2.unbounded and np.all(np.isfinite(case2.dynamics.tau))  # Fig. 2b


def test_q13_oscillates_while_the_platform_turns(case2):
    # Fig. 3b: actuator 3 oscillates; its extremes are at the singular instants
    q3 = np.unwrap(case2.dynamics.q[:, 2])
    idx = np.searchsorted(case2.trajectory.time, case2.singular_times)
    assert np.isclose(q3[idx].min(), q3.min(), atol=1e-9) and np.isclose(q3[idx].max(), q3.max(), atol=1e-9)
    assert q3.max() - q3.min() < math.pi


def test_printed_s3_follows_from_its_own_crossing_data():
    # The reconstructed conditions of Eq. (9) (at tf2: s3 = 0, s3' and s3" given, zero jerk; at tf3:
    # s3 = 1 with zero velocity, acceleration and jerk) turn the printed s3'(tf2) = 2.44 and
    # s3"(tf2) = 2 x 3.8429 into the printed t^4..t^7 coefficients: the seed is self-consistent.
    from scipy.interpolate import BPoly, PPoly

    b = BPoly.from_derivatives(
        [0.0, 0.5], [[0.0, PAPER_S[2][1], 2 * PAPER_S[2][2], 0.0], [1.0, 0.0, 0.0, 0.0]]
    )
    c = PPoly.from_bernstein_basis(b).c[::-1, 0]
    assert np.allclose(c[4:], PAPER_S[2][4:], rtol=2e-5)
