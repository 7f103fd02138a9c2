"""Kinematics: A t + B qd = 0, analytic rates against finite differences, Eq. (7), platform twist."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import cross2, polynomial_path, random_design, random_poses, wrap

from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE
from decoupled_rrr.geometry import inverse_geometry
from decoupled_rrr.kinematics import (
    joint_accelerations_eq7,
    joint_motion,
    kinematic_matrices,
    kinematic_matrices_rate,
    platform_twist,
)

N_DESIGNS = 6


def _states(rng, n=40):
    """(design, pose, t, td, tdd) at n random non-singular states of a random design."""
    d = random_design(rng)
    pose = random_poses(rng, d, n)
    t = rng.normal(size=(n, 3)) * [0.5, 0.5, 5.0]
    td = rng.normal(size=(n, 3)) * [2.0, 2.0, 20.0]
    tdd = rng.normal(size=(n, 3)) * [10.0, 10.0, 100.0]
    return d, pose, t, td, tdd


def _path_samples(rng, d, n_paths=8):
    """Random smooth cubic paths through non-singular poses, sampled at one random time each."""
    pose0 = random_poses(rng, d, n_paths, min_sine=0.2)
    paths = [polynomial_path(rng, p, amplitude=(0.005, 0.005, 0.2)) for p in pose0]
    times = rng.uniform(0.2, 0.8, n_paths)
    return paths, times


def _assert_close(actual, desired, rel):
    """|actual - desired| <= rel * (|desired| + max |desired|), element-wise."""
    desired = np.asarray(desired)
    np.testing.assert_allclose(actual, desired, rtol=rel, atol=rel * np.abs(desired).max())


def _eval(paths, times):
    """Stack x, xd, xdd, xddd of each path at its time: each (n, 3)."""
    out = [p(t) for p, t in zip(paths, times, strict=False)]
    return [np.stack([o[k] for o in out]) for k in range(4)]


# --------------------------------------------------------------------------------------------
# the constraint identity and the structure of A and B
# --------------------------------------------------------------------------------------------
def test_constraint_identity_at_random_states(rng):
    for _ in range(N_DESIGNS):
        d, pose, t, td, _ = _states(rng)
        A, B = kinematic_matrices(d, pose)
        qd = joint_motion(d, pose, t, td).qd
        r = np.einsum("nij,nj->ni", A, t) + np.einsum("nij,nj->ni", B, qd)
        scale = np.abs(np.einsum("nij,nj->ni", B, qd)).max() + 1e-300
        assert np.abs(r).max() <= 1e-12 * scale


def test_matrices_structure(rng):
    d, pose, *_ = _states(rng)
    A, B = kinematic_matrices(d, pose)
    assert A.shape == (40, 3, 3) and B.shape == (40, 3, 3)
    # B is diagonal; A's first two rows do not involve phid
    off = ~np.eye(3, dtype=bool)
    assert (B[:, off] == 0).all()
    assert (A[:, :2, 2] == 0).all()
    # sign of B_ii is the working mode (docs/conventions.md)
    np.testing.assert_array_equal(
        np.sign(np.diagonal(B, axis1=1, axis2=2)), np.broadcast_to(d.working, (40, 3))
    )
    # det A = cross(A1C, A2C) * R cross(e, A3B3): sign is mu * sigma
    j = inverse_geometry(d, pose)
    C = j.B[:, 0]
    e = (j.B[:, 2] - C) / d.R
    want = cross2(C - j.A[:, 0], C - j.A[:, 1]) * d.R * cross2(e, j.B[:, 2] - j.A[:, 2])
    np.testing.assert_allclose(np.linalg.det(A), want, rtol=1e-10)


def test_constraint_matrices_are_the_jacobian_of_the_loop_closure(rng):
    # f_i(x, q) = (|B_i(x) - A_i(q)|^2 - L2_i^2) / 2: A = df/dx, B = df/dq, by central differences
    d, pose, *_ = _states(rng, 10)
    q = inverse_geometry(d, pose).q
    L1, L2 = d.lengths

    def f(x, qq):
        A_pts = d.base + L1[:, None] * np.stack([np.cos(qq), np.sin(qq)], -1)
        Bx = np.stack([x[..., 0], x[..., 0], x[..., 0] + d.R * np.cos(x[..., 2])], -1)
        By = np.stack([x[..., 1], x[..., 1], x[..., 1] + d.R * np.sin(x[..., 2])], -1)
        u = np.stack([Bx, By], -1) - A_pts
        return 0.5 * ((u**2).sum(-1) - L2**2)

    A, B = kinematic_matrices(d, pose)
    h = 1e-6
    for k in range(3):
        dx = np.zeros(3)
        dx[k] = h
        np.testing.assert_allclose((f(pose + dx, q) - f(pose - dx, q)) / (2 * h), A[:, :, k], atol=1e-9)
        np.testing.assert_allclose((f(pose, q + dx) - f(pose, q - dx)) / (2 * h), B[:, :, k], atol=1e-9)


# --------------------------------------------------------------------------------------------
# finite differences of the IGM along smooth trajectories
# --------------------------------------------------------------------------------------------
def _igm_along(d, paths, times, offsets):
    """q(t + offset) of each path, unwrapped relative to q(t): shape (len(offsets), n, 3)."""
    q0 = inverse_geometry(d, _eval(paths, times)[0]).q
    out = []
    for o in offsets:
        q = inverse_geometry(d, _eval(paths, times + o)[0]).q
        out.append(q0 + wrap(q - q0))
    return np.stack(out)


def test_joint_rates_against_finite_differences_of_the_igm(rng):
    for _ in range(N_DESIGNS):
        d = random_design(rng)
        paths, times = _path_samples(rng, d)
        x, xd, xdd, xddd = _eval(paths, times)
        m = joint_motion(d, x, xd, xdd, xddd)
        h = 2e-3
        qm3, qm2, qm1, q0, qp1, qp2, qp3 = _igm_along(d, paths, times, h * np.arange(-3, 4))
        # sixth-order stencils for qd and qdd, fourth-order for qddd: truncation O(h^6), O(h^4)
        # against rounding O(eps / h^k); measured errors about 1e-9, 4e-8 and 1e-5 of the scale
        qd_fd = (qp3 - 9 * qp2 + 45 * qp1 - 45 * qm1 + 9 * qm2 - qm3) / (60 * h)
        qdd_fd = (2 * qp3 - 27 * qp2 + 270 * qp1 - 490 * q0 + 270 * qm1 - 27 * qm2 + 2 * qm3) / (180 * h**2)
        qddd_fd = (-qp3 + 8 * qp2 - 13 * qp1 + 13 * qm1 - 8 * qm2 + qm3) / (8 * h**3)
        _assert_close(m.qd, qd_fd, 1e-7)
        _assert_close(m.qdd, qdd_fd, 1e-6)
        _assert_close(m.qddd, qddd_fd, 2e-4)


def test_joint_rates_against_finite_differences_of_lower_rates(rng):
    # tighter: differentiate the analytic qd and qdd once (central difference, error O(h^2))
    for _ in range(N_DESIGNS):
        d = random_design(rng)
        paths, times = _path_samples(rng, d)
        x, xd, xdd, xddd = _eval(paths, times)
        m = joint_motion(d, x, xd, xdd, xddd)
        h = 1e-5
        mp = joint_motion(d, *_eval(paths, times + h))
        mm = joint_motion(d, *_eval(paths, times - h))
        _assert_close(m.qdd, (mp.qd - mm.qd) / (2 * h), 1e-7)
        _assert_close(m.qddd, (mp.qdd - mm.qdd) / (2 * h), 1e-6)


def test_joint_motion_without_jerk(rng):
    d, pose, t, td, tdd = _states(rng)
    a = joint_motion(d, pose, t, td)
    b = joint_motion(d, pose, t, td, tdd)
    assert a.qddd is None
    np.testing.assert_array_equal(a.qd, b.qd)
    np.testing.assert_array_equal(a.qdd, b.qdd)
    np.testing.assert_array_equal(a.q, inverse_geometry(d, pose).q)


def test_joint_motion_single_sample_matches_batch(rng):
    d, pose, t, td, tdd = _states(rng, 4)
    b = joint_motion(d, pose, t, td, tdd)
    for n in range(4):
        s = joint_motion(d, pose[n], t[n], td[n], tdd[n])
        assert s.qd.shape == (3,)
        np.testing.assert_allclose(s.qd, b.qd[n], rtol=1e-15)
        np.testing.assert_allclose(s.qddd, b.qddd[n], rtol=1e-15)


# --------------------------------------------------------------------------------------------
# Adot, Bdot and Eq. (7)
# --------------------------------------------------------------------------------------------
def test_matrix_rates_against_finite_differences(rng):
    for _ in range(N_DESIGNS):
        d = random_design(rng)
        paths, times = _path_samples(rng, d)
        x, xd, _, _ = _eval(paths, times)
        Ad, Bd = kinematic_matrices_rate(d, x, xd)
        h = 1e-5
        Ap, Bp = kinematic_matrices(d, _eval(paths, times + h)[0])
        Am, Bm = kinematic_matrices(d, _eval(paths, times - h)[0])
        scale = np.abs(Ad).max() + np.abs(Bd).max()
        np.testing.assert_allclose(Ad, (Ap - Am) / (2 * h), rtol=0, atol=1e-7 * scale)
        np.testing.assert_allclose(Bd, (Bp - Bm) / (2 * h), rtol=0, atol=1e-7 * scale)


def test_matrix_rates_accept_a_given_motion(rng):
    d, pose, t, td, _ = _states(rng)
    m = joint_motion(d, pose, t, td)
    a = kinematic_matrices_rate(d, pose, t)
    b = kinematic_matrices_rate(d, pose, t, motion=m)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])


def test_eq7_literal_equals_joint_motion(rng):
    for _ in range(N_DESIGNS):
        d, pose, t, td, _ = _states(rng)
        qdd7 = joint_accelerations_eq7(d, pose, t, td)
        qdd = joint_motion(d, pose, t, td).qdd
        np.testing.assert_allclose(qdd7, qdd, rtol=1e-10, atol=1e-10 * np.abs(qdd).max())


def test_eq7_differentiated_constraint(rng):
    # d/dt (A t + B qd) = A td + Adot t + B qdd + Bdot qd = 0
    d, pose, t, td, _ = _states(rng)
    m = joint_motion(d, pose, t, td)
    A, B = kinematic_matrices(d, pose)
    Ad, Bd = kinematic_matrices_rate(d, pose, t, motion=m)
    r = (A @ td[..., None] + Ad @ t[..., None] + B @ m.qdd[..., None] + Bd @ m.qd[..., None])[..., 0]
    scale = np.abs(B @ m.qdd[..., None]).max()
    assert np.abs(r).max() <= 1e-11 * scale


# --------------------------------------------------------------------------------------------
# platform twist (direct kinematics)
# --------------------------------------------------------------------------------------------
def test_platform_twist_inverts_joint_rates(rng):
    for _ in range(N_DESIGNS):
        d, pose, t, td, _ = _states(rng)
        qd = joint_motion(d, pose, t, td).qd
        np.testing.assert_allclose(platform_twist(d, pose, qd), t, rtol=1e-9, atol=1e-12)
        # and the other way round: random joint rates
        qd2 = rng.normal(size=(40, 3))
        t2 = platform_twist(d, pose, qd2)
        np.testing.assert_allclose(joint_motion(d, pose, t2, td).qd, qd2, rtol=1e-9, atol=1e-12)


def test_paper_start_pose_pure_rotation_moves_only_actuator_3():
    # with C fixed (xd = yd = 0) legs 1 and 2 do not move: the decoupling of the architecture
    m = joint_motion(PAPER_DESIGN, PAPER_START_POSE, [0.0, 0.0, 1.0], [0.0, 0.0, 3.0], [0.0, 0.0, -2.0])
    assert m.qd[:2].tolist() == [0.0, 0.0] and m.qdd[:2].tolist() == [0.0, 0.0]
    assert m.qddd[:2].tolist() == [0.0, 0.0]
    assert abs(m.qd[2]) > 0.1


@pytest.mark.parametrize("working", [(1, -1, 1), (-1, 1, -1)])
def test_joint_motion_respects_working_modes(rng, working):
    d = random_design(rng, working=working)
    pose = random_poses(rng, d, 20)
    t = rng.normal(size=(20, 3))
    m = joint_motion(d, pose, t, np.zeros_like(t))
    A, B = kinematic_matrices(d, pose)
    np.testing.assert_allclose(
        np.einsum("nij,nj->ni", A, t), -np.einsum("nij,nj->ni", B, m.qd), rtol=1e-10, atol=1e-13
    )
