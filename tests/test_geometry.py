"""Inverse and direct geometry: round trips in every mode, the four DGM solutions, unreachable poses."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from conftest import cross2, random_design, random_poses, singularity_sines, wrap
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE
from decoupled_rrr.errors import UnreachableError
from decoupled_rrr.geometry import (
    MODES,
    assembly_modes,
    circle_intersection,
    direct_geometry,
    inverse_geometry,
    leg_end_points,
)

WORKING_MODES = list(itertools.product((1, -1), repeat=3))
"""All 8 combinations of working modes."""


def _angle_close(a, b, atol=1e-10):
    return np.abs(wrap(np.asarray(a) - np.asarray(b))) <= atol


def _own_solution(sol, mu, sigma):
    """The DGM's (C, phi) for assembly modes (mu, sigma) from the raw arrays, shapes (N, 2), (N,)."""
    n = np.arange(len(mu))
    i = np.where(mu > 0, MODES.index(1), MODES.index(-1))
    k = np.where(sigma > 0, MODES.index(1), MODES.index(-1))
    return sol.C[n, i], sol.phi[n, i, k]


# --------------------------------------------------------------------------------------------
# inverse geometry: the points it returns satisfy the leg constraints
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("working", WORKING_MODES)
def test_igm_points_satisfy_the_legs(rng, working):
    d = random_design(rng, working=working)
    pose = random_poses(rng, d, 40)
    j = inverse_geometry(d, pose)
    L1, L2 = d.lengths
    np.testing.assert_allclose(
        np.linalg.norm(j.A - d.base, axis=-1), np.broadcast_to(L1, (40, 3)), rtol=1e-12
    )
    np.testing.assert_allclose(np.linalg.norm(j.B - j.A, axis=-1), np.broadcast_to(L2, (40, 3)), rtol=1e-12)
    np.testing.assert_allclose(j.B, leg_end_points(d, pose), rtol=0, atol=1e-15)
    np.testing.assert_allclose(
        j.B[:, 2] - j.B[:, 0], d.R * np.column_stack([np.cos(pose[:, 2]), np.sin(pose[:, 2])]), atol=1e-15
    )
    # q and q2 are the absolute angles of O_i A_i and A_i B_i
    OA, AB = j.A - d.base, j.B - j.A
    assert _angle_close(j.q, np.arctan2(OA[..., 1], OA[..., 0]), 1e-14).all()
    assert _angle_close(j.q2, np.arctan2(AB[..., 1], AB[..., 0]), 1e-14).all()
    assert np.all((j.q > -np.pi) & (j.q <= np.pi))
    # working mode gamma_i = sign cross(O_i B_i, O_i A_i): A_i on the left of O_i -> B_i when +1
    np.testing.assert_array_equal(np.sign(cross2(j.B - d.base, OA)), np.broadcast_to(working, (40, 3)))
    assert j.reachable.all()


def test_igm_single_sample_matches_batch(rng):
    d = random_design(rng)
    pose = random_poses(rng, d, 5)
    jb = inverse_geometry(d, pose)
    for n in range(5):
        j1 = inverse_geometry(d, pose[n])
        assert j1.q.shape == (3,) and j1.A.shape == (3, 2)
        np.testing.assert_array_equal(j1.q, jb.q[n])
        np.testing.assert_array_equal(j1.A, jb.A[n])


def test_igm_keeps_extra_leading_axes(rng):
    d = random_design(rng)
    pose = random_poses(rng, d, 12).reshape(3, 4, 3)
    j = inverse_geometry(d, pose)
    assert j.q.shape == (3, 4, 3) and j.A.shape == (3, 4, 3, 2) and j.reachable.shape == (3, 4, 3)
    np.testing.assert_array_equal(j.q.reshape(12, 3), inverse_geometry(d, pose.reshape(12, 3)).q)


def test_igm_rejects_bad_shape():
    with pytest.raises(ValueError, match="shape"):
        inverse_geometry(PAPER_DESIGN, [0.0, 0.45])


# --------------------------------------------------------------------------------------------
# IGM then DGM returns the pose, for all working modes and the pose's own assembly modes
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("working", WORKING_MODES)
def test_igm_then_dgm_returns_the_pose(rng, working):
    d = random_design(rng, working=working)
    pose = random_poses(rng, d, 50)
    q = inverse_geometry(d, pose).q
    mu, sigma = assembly_modes(d, pose)
    assert set(np.unique(mu)) <= {-1.0, 1.0} and set(np.unique(sigma)) <= {-1.0, 1.0}
    sol = direct_geometry(d, q)
    C, phi = _own_solution(sol, mu, sigma)
    np.testing.assert_allclose(C, pose[:, :2], rtol=0, atol=1e-12)
    assert _angle_close(phi, pose[:, 2], 1e-10).all()


def test_igm_then_dgm_covers_every_assembly_mode(rng):
    # the random states of the previous test are only meaningful if all four (mu, sigma) occur
    seen = set()
    for working in WORKING_MODES:
        d = random_design(rng, working=working)
        mu, sigma = assembly_modes(d, random_poses(rng, d, 50))
        seen |= set(zip(mu.astype(int).tolist(), sigma.astype(int).tolist(), strict=False))
    assert seen == {(1, 1), (1, -1), (-1, 1), (-1, -1)}


def test_dgm_pose_of_own_modes(rng):
    for working in WORKING_MODES:
        d = random_design(rng, working=working)
        pose = random_poses(rng, d, 50)
        mu, sigma = assembly_modes(d, pose)
        sol = direct_geometry(d, inverse_geometry(d, pose).q)
        for m, s in itertools.product(MODES, MODES):
            here = (mu == m) & (sigma == s)
            got = sol.pose(m, s)
            assert got.shape == pose.shape
            np.testing.assert_allclose(got[here, :2], pose[here, :2], atol=1e-12)
            assert _angle_close(got[here, 2], pose[here, 2]).all()


def test_dgm_validity_masks(rng):
    d = random_design(rng)
    pose = random_poses(rng, d, 40)
    q = inverse_geometry(d, pose).q
    sol = direct_geometry(d, q)
    assert sol.C_valid.shape == (40, 2)
    assert sol.phi_valid.shape == (40, 2, 2)
    assert sol.C_valid.all()  # the five-bar closes in both modes at a reachable non-singular pose
    for i, k in itertools.product(range(2), range(2)):
        closes, _ = _closes(d, q, sol.C[:, i], sol.phi[:, i, k])
        np.testing.assert_array_equal(sol.phi_valid[:, i, k], closes)
        # and pose() gives NaN exactly where the solution does not exist
        np.testing.assert_array_equal(np.isnan(sol.pose(MODES[i], MODES[k])).any(-1), ~closes)


def test_dgm_of_the_paper_start_pose():
    # the paper's start pose is in assembly mode (mu, sigma) = (+1, +1) with the default working modes
    mu, sigma = assembly_modes(PAPER_DESIGN, PAPER_START_POSE)
    assert (mu, sigma) == (1, 1)
    sol = direct_geometry(PAPER_DESIGN, inverse_geometry(PAPER_DESIGN, PAPER_START_POSE).q)
    np.testing.assert_allclose(sol.pose(1, 1), PAPER_START_POSE, atol=1e-12)


# --------------------------------------------------------------------------------------------
# the DGM's four solutions: each one closes the loops and gives back q in its own working modes
# --------------------------------------------------------------------------------------------
def sol_A(d, q):
    """Elbows A_i from q, shape (..., 3, 2)."""
    L1, _ = d.lengths
    return d.base + L1[:, None] * np.stack([np.cos(q), np.sin(q)], -1)


def _closes(d, q, C, phi):
    """Whether (C, phi) closes all three loops for actuated angles q; shape (...)."""
    O = d.base
    L1, L2 = d.lengths
    A = O + L1[:, None] * np.stack([np.cos(q), np.sin(q)], -1)
    B3 = C + d.R * np.stack([np.cos(phi), np.sin(phi)], -1)
    r1 = np.linalg.norm(C - A[..., 0, :], axis=-1) - L2[0]
    r2 = np.linalg.norm(C - A[..., 1, :], axis=-1) - L2[1]
    r3 = np.linalg.norm(B3 - A[..., 2, :], axis=-1) - L2[2]
    return (np.abs(r1) < 1e-12) & (np.abs(r2) < 1e-12) & (np.abs(r3) < 1e-12), A


def test_dgm_returns_four_solutions_each_giving_back_q(rng):
    d = random_design(rng)
    pose = random_poses(rng, d, 60)
    q = inverse_geometry(d, pose).q
    sol = direct_geometry(d, q)
    assert sol.C.shape == (60, 2, 2) and sol.phi.shape == (60, 2, 2)
    n_valid = np.zeros(60, int)
    for i, k in itertools.product(range(2), range(2)):
        C, phi = sol.C[:, i], sol.phi[:, i, k]
        ok, A = _closes(d, q, C, phi)
        n_valid += ok
        p = np.column_stack([C, phi])[ok]
        if not len(p):
            continue
        # the solution's own working modes: sign cross(O_i B_i, O_i A_i)
        Bpts = leg_end_points(d, p)
        gamma = np.sign(cross2(Bpts - d.base, A[ok] - d.base)).astype(int)
        for g in np.unique(gamma, axis=0):
            rows = (gamma == g).all(-1)
            back = inverse_geometry(d, p[rows], working=tuple(g)).q
            assert _angle_close(back, q[ok][rows], 1e-9).all()
        # the solution's assembly modes are the ones of its slot
        mu, sigma = assembly_modes(d, p[:1], working=tuple(gamma[0]))
        assert (mu[0], sigma[0]) == (MODES[i], MODES[k])
    # the pose's own C always gives two platform solutions; the other C gives two more where the
    # platform circle (C', R) meets leg 3's circle (A3, L23), which happens at some of the states
    assert np.isin(n_valid, [2, 4]).all()
    assert (n_valid == 4).any()


def test_dgm_solutions_are_distinct(rng):
    d = random_design(rng)
    pose = random_poses(rng, d, 30)
    q = inverse_geometry(d, pose).q
    sol = direct_geometry(d, q)
    # two different five-bar points and, for each one that closes leg 3, two platform angles
    assert (np.linalg.norm(sol.C[:, 0] - sol.C[:, 1], axis=-1) > 1e-6).all()
    for i in range(2):
        ok0, _ = _closes(d, q, sol.C[:, i], sol.phi[:, i, 0])
        ok1, _ = _closes(d, q, sol.C[:, i], sol.phi[:, i, 1])
        np.testing.assert_array_equal(ok0, ok1)
        both = ok0 & ok1
        assert (np.abs(wrap(sol.phi[both, i, 0] - sol.phi[both, i, 1])) > 1e-6).all()


def test_dgm_of_the_paper_start_pose_has_four_solutions():
    q = inverse_geometry(PAPER_DESIGN, PAPER_START_POSE).q
    sol = direct_geometry(PAPER_DESIGN, q)
    ok = [_closes(PAPER_DESIGN, q, sol.C[i], sol.phi[i, k])[0] for i in range(2) for k in range(2)]
    assert all(ok)
    # a single sample: pose() gives shape (3,) for each of the four mode combinations
    for i, k in itertools.product(range(2), range(2)):
        p = sol.pose(MODES[i], MODES[k])
        assert p.shape == (3,) and np.isfinite(p).all()
        back = inverse_geometry(
            PAPER_DESIGN,
            p,
            working=tuple(
                np.sign(
                    cross2(
                        leg_end_points(PAPER_DESIGN, p) - PAPER_DESIGN.base,
                        sol_A(PAPER_DESIGN, q) - PAPER_DESIGN.base,
                    )
                ).astype(int)
            ),
        )
        assert _angle_close(back.q, q, 1e-9).all()


# --------------------------------------------------------------------------------------------
# unreachable poses
# --------------------------------------------------------------------------------------------
def _batch_with_bad_sample():
    """Five poses of the paper's robot; sample 3 is out of reach of leg 3 only, sample 1 of leg 2."""
    good = np.array([PAPER_START_POSE] * 5)
    good[:, 2] = np.linspace(0.0, 6.0, 5)
    bad3 = good.copy()
    # C = (0.05, -0.4): |O1 C| = 0.403 and |O2 C| = 0.403 < 0.66, but |O3 C| = 1.0 > 0.66 + R
    bad3[3] = [0.05, -0.4, 0.3]
    bad2 = good.copy()
    # C = (-0.6, 0): |O1 C| = 0.6 < 0.66 but |O2 C| = 0.7 > 0.66 (leg 3 fails too; leg 2 comes first)
    bad2[1] = [-0.6, 0.0, 0.0]
    return good, bad3, bad2


def test_unreachable_raises_naming_leg_and_sample():
    good, bad3, bad2 = _batch_with_bad_sample()
    inverse_geometry(PAPER_DESIGN, good)  # no error
    with pytest.raises(UnreachableError) as info:
        inverse_geometry(PAPER_DESIGN, bad3)
    assert info.value.leg == 3 and info.value.sample == 3
    assert "leg 3" in str(info.value) and "sample 3" in str(info.value)
    with pytest.raises(UnreachableError) as info:
        inverse_geometry(PAPER_DESIGN, bad2)
    assert info.value.leg == 2 and info.value.sample == 1
    assert "leg 2" in str(info.value) and "sample 1" in str(info.value)


def test_unreachable_single_pose_names_the_leg_and_no_sample():
    with pytest.raises(UnreachableError) as info:
        inverse_geometry(PAPER_DESIGN, [0.05, -0.4, 0.3])
    assert info.value.leg == 3 and info.value.sample is None
    assert "leg 3" in str(info.value) and "sample" not in str(info.value)
    with pytest.raises(UnreachableError) as info:
        inverse_geometry(PAPER_DESIGN, [5.0, 0.0, 0.0])
    assert info.value.leg == 1


def test_unreachable_sample_index_is_flat_over_leading_axes():
    _, bad3, _ = _batch_with_bad_sample()
    grid = np.concatenate([bad3, bad3[::-1], bad3[:2]]).reshape(3, 4, 3)
    # flat order: sample 3 is grid[0, 3]
    with pytest.raises(UnreachableError) as info:
        inverse_geometry(PAPER_DESIGN, grid)
    assert info.value.sample == 3 and info.value.leg == 3
    np.testing.assert_array_equal(grid.reshape(-1, 3)[info.value.sample], bad3[3])


def test_unreachable_with_mask_gives_nan_and_reachable_false():
    good, bad3, bad2 = _batch_with_bad_sample()
    jg = inverse_geometry(PAPER_DESIGN, good)
    j = inverse_geometry(PAPER_DESIGN, bad3, mask=True)
    want = np.ones((5, 3), bool)
    want[3, 2] = False
    np.testing.assert_array_equal(j.reachable, want)
    assert np.isnan(j.q[3, 2]) and np.isnan(j.q2[3, 2]) and np.isnan(j.A[3, 2]).all()
    assert np.isfinite(j.q[3, :2]).all()  # legs 1 and 2 still reach C
    keep = np.arange(5) != 3
    np.testing.assert_array_equal(j.q[keep], jg.q[keep])
    j2 = inverse_geometry(PAPER_DESIGN, bad2, mask=True)
    np.testing.assert_array_equal(j2.reachable[1], [True, False, False])
    assert np.isnan(j2.q[1, 1:]).all() and np.isfinite(j2.q[1, 0])


def test_reach_boundary_is_exact():
    # |O1 C| = L11 + L21 exactly (dyadic numbers): reachable, h2 = 0, leg stretched
    d = PAPER_DESIGN.replace(L1=(0.25, 0.33, 0.33), L2=(0.25, 0.33, 0.33))
    j = inverse_geometry(d, [0.0, 0.5, 0.0])
    assert j.reachable.all()
    np.testing.assert_array_equal(j.A[0], [0.0, 0.25])
    with pytest.raises(UnreachableError):
        inverse_geometry(d, [0.0, 0.5 + 1e-12, 0.0])


# --------------------------------------------------------------------------------------------
# circle intersection: the building block
# --------------------------------------------------------------------------------------------
def test_circle_intersection_sign_and_distances(rng):
    p1, p2 = rng.normal(size=(2, 100, 2))
    dist = np.linalg.norm(p2 - p1, axis=-1)
    r1 = rng.uniform(0.2, 2.0, 100) * dist
    r2 = np.abs(dist - r1) + rng.uniform(0.05, 0.95, 100) * (dist + r1 - np.abs(dist - r1))
    for sign in (1.0, -1.0):
        x, y, h2 = circle_intersection(p1[:, 0], p1[:, 1], r1, p2[:, 0], p2[:, 1], r2, sign)
        X = np.stack([x, y], -1)
        assert (h2 > 0).all()
        np.testing.assert_allclose(np.linalg.norm(X - p1, axis=-1), r1, rtol=1e-10)
        np.testing.assert_allclose(np.linalg.norm(X - p2, axis=-1), r2, rtol=1e-10)
        np.testing.assert_array_equal(np.sign(cross2(p2 - p1, X - p1)), sign)
    # disjoint circles: h2 < 0
    _, _, h2 = circle_intersection(0.0, 0.0, 1.0, 3.0, 0.0, 1.0, 1.0)
    assert h2 < 0


# --------------------------------------------------------------------------------------------
# property tests
# --------------------------------------------------------------------------------------------
@settings(
    max_examples=150, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.filter_too_much]
)
@given(
    x=st.floats(-0.5, 0.6),
    y=st.floats(-0.6, 0.7),
    phi=st.floats(-np.pi, np.pi),
    working=st.sampled_from(WORKING_MODES),
)
def test_property_igm_dgm_round_trip_paper_robot(x, y, phi, working):
    pose = np.array([x, y, phi])
    legs, fivebar, orientation = singularity_sines(PAPER_DESIGN, pose, working=working)
    assume(np.isfinite(legs).all())
    assume(min(np.abs(legs).min(), abs(fivebar), abs(orientation)) > 1e-3)
    q = inverse_geometry(PAPER_DESIGN, pose, working=working).q
    mu, sigma = assembly_modes(PAPER_DESIGN, pose, working=working)
    sol = direct_geometry(PAPER_DESIGN, q[None])
    C, ph = _own_solution(sol, np.atleast_1d(mu), np.atleast_1d(sigma))
    # conditioning: errors grow like 1 / sine near a singularity
    tol = 1e-13 / min(np.abs(legs).min(), abs(fivebar), abs(orientation))
    np.testing.assert_allclose(C[0], pose[:2], rtol=0, atol=tol)
    assert abs(wrap(ph[0] - phi)) <= 10 * tol


@settings(max_examples=100, deadline=None, derandomize=True)
@given(phi=st.floats(-20.0, 20.0), dphi=st.integers(-3, 3))
def test_property_igm_is_2pi_periodic_in_phi(phi, dphi):
    base = np.array([-0.1, 0.45, phi])
    turned = base + [0.0, 0.0, 2 * np.pi * dphi]
    a = inverse_geometry(PAPER_DESIGN, base).q
    b = inverse_geometry(PAPER_DESIGN, turned).q
    assert _angle_close(a, b, 1e-12).all()
