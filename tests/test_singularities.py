"""Singularities: Type 1 and Type 2 indicators, orientation singular angles, full rotation of the platform."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import random_design, random_poses, random_rotation_point, singularity_sines, wrap
from scipy.optimize import brentq

from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE
from decoupled_rrr.errors import UnreachableError
from decoupled_rrr.geometry import inverse_geometry
from decoupled_rrr.kinematics import kinematic_matrices
from decoupled_rrr.singularities import (
    full_rotation,
    full_rotation_region,
    orientation_singularities,
    singularity_indicators,
)

TWO_PI = 2.0 * math.pi
N_POINTS = 12
"""Random (design, C) pairs per test."""


def _turn(C, phi):
    """Poses with C fixed and the given platform angles, shape (len(phi), 3)."""
    phi = np.asarray(phi, dtype=float)
    return np.column_stack([np.full_like(phi, C[0]), np.full_like(phi, C[1]), phi])


def _rotation_cases(rng, n=N_POINTS):
    """n random (design, C) with C in the full-rotation region of a crank-rocker leg 3."""
    out = []
    for _ in range(n):
        d = random_design(rng, full_rotation=True)
        out.append((d, random_rotation_point(rng, d)))
    return out


def _dense_sign_changes(d, C, n=20000):
    """Angles (midpoints) where the orientation sine changes sign over a dense turn, in reach."""
    phi = np.linspace(0.0, TWO_PI, n, endpoint=False)
    _, _, o = singularity_sines(d, _turn(C, phi))
    o2 = np.roll(o, -1)
    ok = np.isfinite(o) & np.isfinite(o2) & (np.sign(o) != np.sign(o2))
    return (phi[ok] + 0.5 * TWO_PI / n) % TWO_PI


# --------------------------------------------------------------------------------------------
# orientation singularities
# --------------------------------------------------------------------------------------------
def test_each_singular_angle_is_an_alignment(rng):
    for d, C in _rotation_cases(rng):
        s = orientation_singularities(d, C)
        assert len(s.phi) == 2  # a crank-rocker has its two dead points per turn
        assert np.all(np.diff(s.phi) > 0) and np.all((s.phi >= 0) & (s.phi < TWO_PI))
        # alignment evaluated directly with A3 from the IGM: cross(C B3, A3 B3) ~ 0 (relative)
        j = inverse_geometry(d, _turn(C, s.phi))
        CB = j.B[:, 2] - j.B[:, 0]
        AB = j.B[:, 2] - j.A[:, 2]
        rel = (CB[:, 0] * AB[:, 1] - CB[:, 1] * AB[:, 0]) / (
            np.linalg.norm(CB, axis=-1) * np.linalg.norm(AB, axis=-1)
        )
        assert np.abs(rel).max() < 1e-12
        # q13 reported is the IGM's
        assert np.abs(wrap(j.q[:, 2] - s.q13)).max() < 1e-12


def test_det_A_changes_sign_across_each_singular_angle(rng):
    for d, C in _rotation_cases(rng):
        s = orientation_singularities(d, C)
        for phi_s in s.phi:
            A, _ = kinematic_matrices(d, _turn(C, [phi_s - 1e-7, phi_s + 1e-7]))
            det = np.linalg.det(A)
            assert det[0] * det[1] < 0, (phi_s, det)


def test_singular_angles_are_located_to_1e_12_rad(rng):
    for d, C in _rotation_cases(rng, 6):
        s = orientation_singularities(d, C)

        def f(phi):
            return float(singularity_sines(d, _turn(C, [phi]))[2][0])

        for phi_s in s.phi:
            root = brentq(f, phi_s - 1e-3, phi_s + 1e-3, xtol=1e-15, rtol=4 * np.finfo(float).eps)
            assert abs(root - phi_s) < 1e-12


def test_every_orientation_singularity_is_found(rng):
    # anywhere C is reached (full rotation or not): the closed form finds each sign change of
    # the alignment over a dense turn, and nothing else
    for _ in range(2 * N_POINTS):
        d = random_design(rng)
        C = random_poses(rng, d, 1)[0, :2]
        s = orientation_singularities(d, C)
        dense = _dense_sign_changes(d, C)
        assert len(s.phi) == len(dense), (np.degrees(s.phi), np.degrees(dense))
        if len(dense):
            gap = np.abs(wrap(s.phi[:, None] - dense[None, :])).min(axis=1)
            assert gap.max() < 2 * TWO_PI / 20000


def test_uncontrollable_twist_is_in_the_kernel_of_A(rng):
    for d, C in _rotation_cases(rng):
        s = orientation_singularities(d, C)
        assert s.t_s.shape == (2, 3)
        np.testing.assert_array_equal(s.t_s, [[0.0, 0.0, 1.0]] * 2)  # Section 3.1: t_s = [0, 0, 1]
        A, _ = kinematic_matrices(d, _turn(C, s.phi))
        for k in range(2):
            assert np.linalg.norm(A[k] @ s.t_s[k]) <= 1e-12 * np.linalg.norm(A[k])
            # and only that direction: the other singular values of A stay away from zero
            sv = np.linalg.svd(A[k], compute_uv=False)
            assert sv[-1] <= 1e-12 * sv[0] < sv[-2] * 1e-6


def test_paper_design_at_the_start_point():
    # C = (-0.1, 0.45), the paper's start; the default working modes (1, -1, 1)
    s = orientation_singularities(PAPER_DESIGN, PAPER_START_POSE[:2])
    assert len(s.phi) == 2
    fr = full_rotation(PAPER_DESIGN, PAPER_START_POSE[:2])
    assert fr.possible and fr.reason == ""
    # the start pose phi = 90 deg is not singular
    assert np.abs(wrap(s.phi - math.pi / 2)).min() > 0.1


def test_orientation_singularities_rejects_bad_shape():
    with pytest.raises(ValueError, match="shape"):
        orientation_singularities(PAPER_DESIGN, [0.0, 0.4, 0.0])


# --------------------------------------------------------------------------------------------
# full rotation and the range of q13
# --------------------------------------------------------------------------------------------
def test_q13_range_matches_a_dense_turn(rng):
    for d, C in _rotation_cases(rng):
        fr = full_rotation(d, C)
        assert fr.possible and fr.reason == "" and fr.margin > 0
        lo, hi = fr.q13_range
        assert -math.pi < lo <= math.pi and 0 < hi - lo < TWO_PI
        phi = np.linspace(0.0, TWO_PI, 20001)
        q = np.unwrap(inverse_geometry(d, _turn(C, phi)).q[:, 2])
        shift = TWO_PI * np.round((lo - q.min()) / TWO_PI)
        # dq13/dphi = 0 at the extremes: sampling error is quadratic in the step (~1e-8)
        assert abs(q.min() + shift - lo) < 1e-6 and abs(q.max() + shift - hi) < 1e-6
        # q13 is bounded over the turn: it oscillates (Fig. 3b), it does not turn
        assert abs(q[-1] - q[0]) < 1e-9


def test_q13_extremes_are_at_the_singularities(rng):
    # the rocker O3 A3 reaches its extremes when crank C B3 and coupler B3 A3 are aligned
    for d, C in _rotation_cases(rng):
        fr = full_rotation(d, C)
        s = orientation_singularities(d, C)
        ends = np.array(fr.q13_range)
        gap = np.abs(wrap(s.q13[:, None] - ends[None, :]))
        assert np.sort(gap.min(axis=1)).max() < 1e-12
        assert set(gap.argmin(axis=1)) == {0, 1}


@pytest.mark.parametrize(
    "L1_3, L2_3, why",
    [
        # |O3 C| + R = 0.212 + 0.1 > L13 + L23 = 0.3: B3 leaves the outer circle
        (0.15, 0.15, "too short"),
        # |O3 C| - R = 0.112 < |L13 - L23| = 0.3: B3 enters the inner circle
        (0.5, 0.2, "too unequal"),
    ],
)
def test_design_that_cannot_turn_fully_is_reported(L1_3, L2_3, why):
    d = PAPER_DESIGN.replace(L1=(0.33, 0.33, L1_3), L2=(0.33, 0.33, L2_3))
    C = PAPER_START_POSE[:2]
    fr = full_rotation(d, C)
    assert not fr.possible, why
    assert fr.margin < 0
    assert "leg 3" in fr.reason
    assert all(math.isnan(v) for v in fr.q13_range)
    # and it is true: leg 3 does not reach B3 for some phi of the turn
    j = inverse_geometry(d, _turn(C, np.linspace(0, TWO_PI, 3601)), mask=True)
    assert not j.reachable[:, 2].all()
    assert j.reachable[:, :2].all()
    # the margin is the distance by which |O3 B3| leaves the annulus, from a dense turn
    phi = np.linspace(0, TWO_PI, 100001)
    r = np.hypot(C[0] + d.R * np.cos(phi) - d.xO3, C[1] + d.R * np.sin(phi) - d.yO3)
    want = min((r - abs(L1_3 - L2_3)).min(), (L1_3 + L2_3 - r).min())
    assert fr.margin == pytest.approx(want, abs=1e-8)


def test_full_rotation_out_of_the_five_bar_reach():
    fr = full_rotation(PAPER_DESIGN, (1.0, 1.0))
    assert not fr.possible and "five-bar" in fr.reason


def test_full_rotation_possible_means_leg_3_follows_the_whole_turn(rng):
    for d, C in _rotation_cases(rng, 6):
        j = inverse_geometry(d, _turn(C, np.linspace(0, TWO_PI, 3601)), mask=True)
        assert j.reachable.all()
        legs, _, _ = singularity_sines(d, _turn(C, np.linspace(0, TWO_PI, 3601)))
        assert np.abs(legs[:, 2]).min() > 0  # no Type 1 singularity of leg 3 on the way


def test_double_crank_leg_3_q13_range_is_the_full_turn():
    # |O3 C| = 0.05 < R = 0.1: leg 3 is a double crank, q13 turns with the platform
    C = np.array([0.05, 0.55])
    s = orientation_singularities(PAPER_DESIGN, C)
    assert len(s.phi) == 0  # no dead point: this passes
    fr = full_rotation(PAPER_DESIGN, C)
    assert fr.possible
    phi = np.linspace(0.0, TWO_PI, 20001)
    q = np.unwrap(inverse_geometry(PAPER_DESIGN, _turn(C, phi)).q[:, 2])
    assert abs(abs(q[-1] - q[0]) - TWO_PI) < 1e-9  # q13 makes a full turn too: this passes
    lo, hi = fr.q13_range
    assert hi - lo == pytest.approx(TWO_PI, abs=1e-9)


# --------------------------------------------------------------------------------------------
# the full-rotation region
# --------------------------------------------------------------------------------------------
def test_full_rotation_region_agrees_with_full_rotation():
    x = np.linspace(-0.55, 0.65, 25)
    y = np.linspace(-0.55, 0.75, 27)
    r = full_rotation_region(PAPER_DESIGN, x, y)
    assert r.reachable.shape == r.full_rotation.shape == r.margin.shape == (27, 25)
    assert not (r.full_rotation & ~r.reachable).any()
    assert r.full_rotation.any() and (r.reachable & ~r.full_rotation).any() and (~r.reachable).any()
    for iy, ix in [(5, 5), (12, 8), (14, 12), (18, 10), (20, 13), (22, 16), (3, 20), (26, 24), (16, 3)]:
        C = (x[ix], y[iy])
        fr = full_rotation(PAPER_DESIGN, C)
        if r.reachable[iy, ix]:
            assert fr.possible == bool(r.full_rotation[iy, ix]), C
            assert fr.margin == pytest.approx(r.margin[iy, ix], abs=1e-14)
        else:
            assert not r.full_rotation[iy, ix]
    # every reachable grid point is reached by legs 1 and 2 in the IGM
    X, Y = np.meshgrid(x, y)
    with np.errstate(invalid="ignore", divide="ignore"):
        j = inverse_geometry(PAPER_DESIGN, np.stack([X, Y, np.zeros_like(X)], -1), mask=True)
    assert j.reachable[r.reachable][:, :2].all()
    assert not j.reachable[~r.reachable][:, :2].all(axis=-1).all()


def test_full_rotation_region_agrees_at_random_points(rng):
    d = random_design(rng, full_rotation=True)
    C0 = random_rotation_point(rng, d)
    x = C0[0] + np.linspace(-0.3, 0.3, 13)
    y = C0[1] + np.linspace(-0.3, 0.3, 11)
    r = full_rotation_region(d, x, y)
    assert r.full_rotation[5, 6]  # C0 itself
    for iy, ix in zip(rng.integers(0, 11, 15), rng.integers(0, 13, 15), strict=False):
        if r.reachable[iy, ix]:
            assert full_rotation(d, (x[ix], y[iy])).possible == bool(r.full_rotation[iy, ix])


# --------------------------------------------------------------------------------------------
# Type 1 and Type 2 indicators
# --------------------------------------------------------------------------------------------
# Dyadic numbers make each singular pose exact in floating point.
TYPE1_CASES = [
    # leg 1 stretched: |O1 C| = L11 + L21 = 0.5
    ("leg 1", dict(L1=(0.25, 0.33, 0.33), L2=(0.25, 0.33, 0.33)), [0.0, 0.5, 0.0]),
    # leg 1 folded: |O1 C| = L11 - L21 = 0.25
    ("leg 1", dict(L1=(0.375, 0.33, 0.33), L2=(0.125, 0.33, 0.33)), [0.0, 0.25, 0.0]),
    # leg 2 stretched: |O2 C| = 0.5 with O2 = (0.125, 0)
    ("leg 2", dict(xO2=0.125, L1=(0.33, 0.25, 0.33), L2=(0.33, 0.25, 0.33)), [0.125, 0.5, 0.0]),
    # leg 3 stretched: O3 = (0, 0.75), B3 = C + (R, 0) = (0, 0.25), |O3 B3| = L13 + L23 = 0.5
    (
        "leg 3",
        dict(R=0.125, Ip=0.002, xO3=0.0, yO3=0.75, L1=(0.33, 0.33, 0.25), L2=(0.33, 0.33, 0.25)),
        [-0.125, 0.25, 0.0],
    ),
]


@pytest.mark.parametrize(
    "leg, changes, pose",
    TYPE1_CASES,
    ids=["leg1-stretched", "leg1-folded", "leg2-stretched", "leg3-stretched"],
)
def test_type1_indicator_vanishes_for_a_stretched_or_folded_leg(leg, changes, pose):
    d = PAPER_DESIGN.replace(**changes)
    s = singularity_indicators(d, pose)
    k = int(leg[-1]) - 1
    assert abs(s.type1[k]) < 1e-12
    assert np.abs(np.delete(s.type1, k)).min() > 0.05
    assert s.det_B == pytest.approx(0.0, abs=1e-15)
    assert s.singular_legs() == [leg]
    # and the constraint matrix B has lost rank in that leg only
    _, B = kinematic_matrices(d, pose)
    assert abs(B[k, k]) < 1e-14


def test_fivebar_singularity_is_named():
    # A1, C, A2 aligned, C the midpoint: C = (xO2 / 2, sqrt(L1^2 - (L2 - xO2 / 2)^2)) in the default
    # working modes (1, -1) of legs 1 and 2
    d = PAPER_DESIGN
    C = (0.05, math.sqrt(0.33**2 - (0.33 - 0.05) ** 2))
    s = singularity_indicators(d, [*C, 0.0])
    assert abs(s.fivebar) < 1e-12
    assert s.singular_legs() == ["five-bar"]
    assert abs(s.det_A) < 1e-14


def test_orientation_singularity_is_named(rng):
    for d, C in _rotation_cases(rng, 4):
        for phi_s in orientation_singularities(d, C).phi:
            s = singularity_indicators(d, [*C, phi_s])
            assert s.singular_legs() == ["orientation"]
            near = singularity_indicators(d, [*C, phi_s + 1e-3])
            assert near.singular_legs() == []


def test_indicators_factor_the_determinants(rng):
    # det A = L21 L22 L23 R * fivebar * orientation, det B = -prod(L1_i L2_i type1_i)
    for _ in range(4):
        d = random_design(rng)
        pose = random_poses(rng, d, 30)
        s = singularity_indicators(d, pose)
        L1, L2 = d.lengths
        np.testing.assert_allclose(s.det_A, np.prod(L2) * d.R * s.fivebar * s.orientation, rtol=1e-10)
        np.testing.assert_allclose(s.det_B, -np.prod(L1 * L2) * np.prod(s.type1, axis=-1), rtol=1e-10)
        A, B = kinematic_matrices(d, pose)
        np.testing.assert_allclose(s.det_A, np.linalg.det(A), rtol=1e-10)
        # against the independent sines of conftest
        legs, fivebar, orientation = singularity_sines(d, pose)
        np.testing.assert_allclose(s.type1, legs, rtol=1e-12)
        np.testing.assert_allclose(s.fivebar, fivebar, rtol=1e-12)
        np.testing.assert_allclose(s.orientation, orientation, rtol=1e-12)


def test_indicators_at_an_unreachable_pose_raise():
    with pytest.raises(UnreachableError):
        singularity_indicators(PAPER_DESIGN, [1.0, 1.0, 0.0])


def test_sigma_flips_at_each_singularity_and_only_there(rng):
    # docs/conventions.md: sigma = sign cross(C B3, A3 B3) changes at each orientation singularity
    from decoupled_rrr.geometry import assembly_modes

    for d, C in _rotation_cases(rng, 6):
        s = orientation_singularities(d, C)
        phi = np.linspace(0.0, TWO_PI, 20000, endpoint=False)
        mu, sigma = assembly_modes(d, _turn(C, phi))
        assert len(np.unique(mu)) == 1  # C fixed: the five-bar keeps its mode
        flips = np.flatnonzero(sigma != np.roll(sigma, -1))
        assert len(flips) == len(s.phi) == 2
        mids = (phi[flips] + 0.5 * TWO_PI / 20000) % TWO_PI
        assert np.abs(wrap(np.sort(mids) - s.phi)).max() < TWO_PI / 20000


def test_full_rotation_refuses_the_fivebar_singularity():
    # find C on the five-bar's Type 2 singularity curve (A1, C, A2 aligned) along x = 0.05
    from scipy.optimize import brentq

    from decoupled_rrr.singularities import design_verdicts

    f = lambda yy: float(design_verdicts(PAPER_DESIGN, np.array([0.05, yy])).fivebar_sine)  # noqa: E731
    ys = np.linspace(0.02, 0.62, 301)
    vals = np.array([f(v) for v in ys])
    k = int(np.nonzero(np.sign(vals[:-1]) * np.sign(vals[1:]) < 0)[0][0])
    y0 = brentq(f, ys[k], ys[k + 1], xtol=1e-15)
    fr = full_rotation(PAPER_DESIGN, (0.05, y0))
    assert not fr.possible and "five-bar's Type 2" in fr.reason
    region = full_rotation_region(PAPER_DESIGN, np.array([0.05]), np.array([y0]))
    assert not region.full_rotation[0, 0]
