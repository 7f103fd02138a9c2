"""Inverse dynamic model (Eqs. 1-4) and the crossing condition (Eqs. 5-6).

Kinds of check: identities at random seeded states (power balance), finite differences of a
kinetic energy written from first principles (rigid bodies, not Eq. 2), the paper's point
masses (Eq. 1), the limit at a singular instant, and the bad-input paths.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import polynomial_path, random_design, random_poses

from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE
from decoupled_rrr.dynamics import (
    DynamicModel,
    crossing_acceleration,
    crossing_residual,
    inverse_dynamics,
    kinetic_energy,
    kinetic_energy_rate,
    point_masses,
    reduced_parameters,
)
from decoupled_rrr.errors import InputError, SingularityError, UnreachableError
from decoupled_rrr.geometry import inverse_geometry
from decoupled_rrr.kinematics import joint_motion
from decoupled_rrr.singularities import orientation_singularities


def random_state(rng, design, n):
    x = random_poses(rng, design, n)
    xd = rng.normal(0, 1, (n, 3)) * [0.3, 0.3, 3.0]
    xdd = rng.normal(0, 1, (n, 3)) * [2.0, 2.0, 20.0]
    return x, xd, xdd


# ---- a kinetic energy from first principles ----------------------------------------------------
def kinetic_energy_bodies(design, x, q, t, qd, *, omega="relative"):
    """T of the seven rigid bodies from their CoM velocities and angular rates.

    Generalised coordinates are free here: x = [x, y, phi], q = [q11, q12, q13] and their rates
    t, qd are independent (no constraint), so finite differences give w_b and w_p (Eq. 4).
    Off the constraint manifold a distal link's angular rate needs a definition: ``"relative"``
    takes |omega| = |v_B - v_A| / L2 (what the point masses of Eq. 1 imply), ``"cross"`` takes
    omega = cross(AB, v_AB) / |AB|^2. Both agree on the manifold, so tau (not w_b, w_p) must agree.
    """
    x, q, t, qd = (np.asarray(a, dtype=float) for a in (x, q, t, qd))
    O = design.base
    L1, L2 = design.lengths
    e = np.array([np.cos(x[2]), np.sin(x[2])])
    ep = np.array([-e[1], e[0]])
    C, vC = x[:2], t[:2]
    B = [C, C, C + design.R * e]
    vB = [vC, vC, vC + design.R * t[2] * ep]
    T = 0.0
    for i in range(3):
        eq = np.array([np.cos(q[i]), np.sin(q[i])])
        n = np.array([-eq[1], eq[0]])
        A = O[i] + L1[i] * eq
        vA = L1[i] * qd[i] * n
        T += 0.5 * design.m1[i] * (design.r1[i] * L1[i] * qd[i]) ** 2 + 0.5 * design.I1[i] * qd[i] ** 2
        AB, vAB = B[i] - A, vB[i] - vA
        if omega == "cross":
            w2 = ((AB[0] * vAB[1] - AB[1] * vAB[0]) / (AB @ AB)) ** 2
        else:
            w2 = (vAB @ vAB) / L2[i] ** 2
        vS = vA + design.r2[i] * vAB
        T += 0.5 * design.m2[i] * vS @ vS + 0.5 * design.I2[i] * w2
    vSp = vC + design.rp * design.R * t[2] * ep
    Ig = design.Ip - design.mp * (design.rp * design.R) ** 2  # about the platform's CoM
    T += 0.5 * design.mp * vSp @ vSp + 0.5 * Ig * t[2] ** 2
    return T


def lagrange_fd(design, path, t0, h=1e-5, eps=1e-6, omega="relative"):
    """w_b and w_p at time t0 by central differences of kinetic_energy_bodies along ``path``."""
    energy = lambda *a: kinetic_energy_bodies(*a, omega=omega)  # noqa: E731

    def state(t):
        x, xd, xdd, _ = path(np.array(t))
        m = joint_motion(design, x, xd, xdd)
        return x, m.q, xd, m.qd

    def grad(fun, z, k):
        dz = np.zeros(3)
        dz[k] = eps
        return (fun(z + dz) - fun(z - dz)) / (2 * eps)

    def dT_dvel(t):
        x, q, xd, qd = state(t)
        gq = [grad(lambda v: energy(design, x, q, xd, v), qd, k) for k in range(3)]
        gt = [grad(lambda v: energy(design, x, q, v, qd), xd, k) for k in range(3)]
        return np.array(gq), np.array(gt)

    (bq_p, bt_p), (bq_m, bt_m) = dT_dvel(t0 + h), dT_dvel(t0 - h)
    x, q, xd, qd = state(t0)
    dq = np.array([grad(lambda v: energy(design, x, v, xd, qd), q, k) for k in range(3)])
    dx = np.array([grad(lambda v: energy(design, v, q, xd, qd), x, k) for k in range(3)])
    return (bq_p - bq_m) / (2 * h) - dq, (bt_p - bt_m) / (2 * h) - dx


def test_w_b_w_p_match_finite_differences_of_rigid_body_energy(rng):
    # Eq. (2) and the closed forms of Eq. (4) against T of the rigid bodies, differenced.
    for _ in range(6):
        d = random_design(rng)
        pose0 = random_poses(rng, d, 1, min_sine=0.2)[0]
        path = polynomial_path(rng, pose0, amplitude=(0.02, 0.02, 1.0))
        x, xd, xdd, _ = path(np.array(0.3))
        r = inverse_dynamics(d, x, xd, xdd)
        wb, wp = lagrange_fd(d, path, 0.3)
        scale = max(np.abs(r.w_b).max(), np.abs(r.w_p).max(), 1e-3)
        assert np.allclose(r.w_b, wb, atol=2e-6 * scale), (r.w_b, wb)
        assert np.allclose(r.w_p, wp, atol=2e-6 * scale), (r.w_p, wp)


def test_torques_do_not_depend_on_how_T_is_extended_off_the_constraints(rng):
    # With omega = cross(AB, v_AB)/|AB|^2 the w's change but tau = w_b - B^T lam must not.
    from decoupled_rrr.kinematics import kinematic_matrices

    for _ in range(4):
        d = random_design(rng)
        pose0 = random_poses(rng, d, 1, min_sine=0.2)[0]
        path = polynomial_path(rng, pose0, amplitude=(0.02, 0.02, 1.0))
        x, xd, xdd, _ = path(np.array(0.3))
        r = inverse_dynamics(d, x, xd, xdd)
        wb, wp = lagrange_fd(d, path, 0.3, omega="cross")
        A, B = kinematic_matrices(d, x)
        tau = wb - B.T @ np.linalg.solve(A.T, wp)
        assert np.allclose(r.tau, tau, atol=2e-6 * max(np.abs(r.tau).max(), 1e-3)), (r.tau, tau)


def test_kinetic_energy_equals_rigid_body_sum(rng):
    for _ in range(10):
        d = random_design(rng)
        x, xd, _ = random_state(rng, d, 5)
        m = joint_motion(d, x, xd, np.zeros_like(xd))
        T = kinetic_energy(d, x, xd)
        T_bodies = [kinetic_energy_bodies(d, x[k], m.q[k], xd[k], m.qd[k]) for k in range(5)]
        assert np.allclose(T, T_bodies, rtol=1e-12, atol=1e-15)
        assert np.all(T >= -1e-15)


def test_power_balance_at_random_states(rng):
    # tau . qd = dT/dt (no potential energy in the plane), to 1e-10 relative.
    worst = 0.0
    for _ in range(40):
        d = random_design(rng)
        x, xd, xdd = random_state(rng, d, 20)
        r = inverse_dynamics(d, x, xd, xdd)
        power = np.sum(r.tau * r.qd, axis=-1)
        dT = kinetic_energy_rate(d, x, xd, xdd)
        scale = np.sum(np.abs(r.tau * r.qd), axis=-1) + np.abs(dT)
        rel = np.abs(power - dT) / scale
        worst = max(worst, rel.max())
    assert worst < 1e-10, worst


def test_kinetic_energy_rate_matches_finite_difference(rng):
    d = random_design(rng)
    pose0 = random_poses(rng, d, 1, min_sine=0.2)[0]
    path = polynomial_path(rng, pose0)
    t = np.array([0.2, 0.5])
    h = 1e-5
    x, xd, xdd, _ = path(t)
    fd = (kinetic_energy(d, *path(t + h)[:2]) - kinetic_energy(d, *path(t - h)[:2])) / (2 * h)
    assert np.allclose(kinetic_energy_rate(d, x, xd, xdd), fd, rtol=1e-6, atol=1e-9)


def test_multipliers_and_torques_satisfy_eq3(rng):
    # tau = w_b - B^T lam with A^T lam = w_p: check both equations hold (Eq. 3).
    from decoupled_rrr.kinematics import kinematic_matrices

    d = random_design(rng)
    x, xd, xdd = random_state(rng, d, 30)
    r = inverse_dynamics(d, x, xd, xdd)
    A, B = kinematic_matrices(d, x)
    assert np.allclose(np.einsum("nji,nj->ni", A, r.lam), r.w_p, rtol=1e-10, atol=1e-10)
    assert np.allclose(r.w_b - np.einsum("nji,nj->ni", B, r.lam), r.tau, rtol=1e-12, atol=1e-12)


# ---- Eq. (1) and the reduced parameters --------------------------------------------------------
def test_point_masses_reproduce_mass_centre_and_inertia(rng):
    d = random_design(rng)
    d = d.replace(r2=tuple(rng.uniform(0.05, 0.95, 3)))
    m1, m2, m3 = point_masses(d)
    r, L = np.asarray(d.r2), np.asarray(d.L2)
    assert np.allclose(m1 + m2 + m3, d.m2)
    # positions relative to S: A at -r L, S at 0, B at (1 - r) L (Eq. 1, rows 2 and 3)
    assert np.allclose(m1 * (-r * L) + m3 * (1 - r) * L, 0, atol=1e-15)
    assert np.allclose(m1 * (r * L) ** 2 + m3 * ((1 - r) * L) ** 2, d.I2)


def test_reduced_parameters_equal_the_papers_point_mass_formulas(rng):
    # Eq. (2)'s I_r1i, I_r2i (with L1i, see paper-notes), m_rp, I_rp, I_r3, I_r4 from Eq. (1) masses
    d = random_design(rng).replace(r2=tuple(rng.uniform(0.05, 0.95, 3)))
    m1_, m2_, m3_ = point_masses(d)  # m_2i1, m_2i2, m_2i3
    r1, r2, L1 = np.asarray(d.r1), np.asarray(d.r2), np.asarray(d.L1)
    p = reduced_parameters(d)
    Ir1 = np.asarray(d.I1) + (np.asarray(d.m1) * r1**2 + m1_ + m2_ * (1 - r2) ** 2) * L1**2
    Ir2 = m2_ * r2 * (1 - r2) * L1
    mrp = d.mp + m3_.sum() + (m2_ * r2**2).sum()
    Irp = d.Ip + (m3_[2] + m2_[2] * r2[2] ** 2) * d.R**2
    Ir3 = m2_[2] * r2[2] * (1 - r2[2]) * d.R * L1[2]
    Ir4 = (d.mp * d.rp + m3_[2] + m2_[2] * r2[2] ** 2) * d.R
    assert np.allclose(p.J, Ir1) and np.allclose(p.K, Ir2)
    assert np.allclose([p.m_rp, p.I_rp, p.I_r3, p.I_r4], [mrp, Irp, Ir3, Ir4])


@pytest.mark.parametrize("r", [0.0, 1.0])
def test_centre_of_mass_at_a_joint_is_finite_and_balanced(rng, r):
    d = random_design(rng).replace(r1=(r, r, r), r2=(r, r, r), rp=r)
    with pytest.raises(InputError, match="0 < r2 < 1"):
        point_masses(d)
    x, xd, xdd = random_state(rng, d, 10)
    res = inverse_dynamics(d, x, xd, xdd)
    assert np.all(np.isfinite(res.tau))
    dT = kinetic_energy_rate(d, x, xd, xdd)
    assert np.allclose(np.sum(res.tau * res.qd, -1), dT, rtol=1e-10, atol=1e-12)


# ---- the fast single-sample path ---------------------------------------------------------------
def test_single_sample_path_equals_batch(rng):
    for _ in range(5):
        d = random_design(rng)
        model = DynamicModel(d)
        x, xd, xdd = random_state(rng, d, 10)
        batch = inverse_dynamics(d, x, xd, xdd).tau
        single = np.array([model.torques(x[k], xd[k], xdd[k]) for k in range(10)])
        assert np.allclose(single, batch, rtol=1e-12, atol=1e-12)


def test_single_sample_unreachable_raises():
    with pytest.raises(UnreachableError, match="leg"):
        DynamicModel(PAPER_DESIGN).torques((2.0, 0.0, 0.0), (0, 0, 0), (0, 0, 0))


# ---- the crossing condition (Eqs. 5-6) ---------------------------------------------------------
def test_crossing_residual_is_the_rotational_row_of_w_p(rng):
    d = random_design(rng)
    x, xd, xdd = random_state(rng, d, 20)
    assert np.allclose(crossing_residual(d, x, xd, xdd), inverse_dynamics(d, x, xd, xdd).w_p[:, 2])


def test_paper_eq6_last_coefficient_is_I_r4_not_I_r3():
    # Eq. (6) prints I_r3 (ydd cos phi - xdd sin phi); Eq. (2) gives I_r4. With C accelerating the
    # two differ by (I_r4 - I_r3) (a_C . e_perp); the model's residual is the I_r4 form.
    d = PAPER_DESIGN
    p = reduced_parameters(d)
    x = np.array([-0.1, 0.45, 1.0])
    xd, xdd = np.array([0.0, 0.0, 2.0]), np.array([0.5, -0.3, 1.0])
    r = inverse_dynamics(d, x, xd, xdd)
    d13 = r.q[2] - x[2]
    common = p.I_rp * xdd[2] + p.I_r3 * (r.qdd[2] * np.cos(d13) - r.qd[2] ** 2 * np.sin(d13))
    aCe = -xdd[0] * np.sin(x[2]) + xdd[1] * np.cos(x[2])
    assert np.isclose(r.residual, common + p.I_r4 * aCe, rtol=1e-12)
    assert not np.isclose(r.residual, common + p.I_r3 * aCe, rtol=1e-3)


def test_crossing_acceleration_zeroes_the_residual_with_C_moving(rng):
    d = PAPER_DESIGN
    for C in [(-0.1, 0.45), (-0.05, 0.42)]:
        for phi_s in orientation_singularities(d, C).phi:
            x = np.array([C[0], C[1], phi_s])
            xd = np.array([rng.normal(0, 0.1), rng.normal(0, 0.1), rng.uniform(0.5, 4)])
            xdd = np.array([rng.normal(0, 1), rng.normal(0, 1), 0.0])
            xdd[2] = crossing_acceleration(d, x, xd, xdd)
            res = crossing_residual(d, x, xd, xdd)
            assert abs(res) < 1e-12
            # and the residual really depends on phidd elsewhere (slope I_rp)
            xdd2 = xdd + [0, 0, 1.0]
            assert np.isclose(crossing_residual(d, x, xd, xdd2) - res, reduced_parameters(d).I_rp, rtol=1e-6)


# ---- at a singular instant ---------------------------------------------------------------------
def _crossing_trajectory(d, C, phi_s, v, xdd_C, jerk, t):
    """x(t) through phi_s at t = 0 with velocity v, the crossing acceleration and given jerk."""
    x0 = np.array([C[0], C[1], phi_s])
    xd0 = np.array([0.0, 0.0, v])
    a = float(crossing_acceleration(d, x0, xd0, np.array([*xdd_C, 0.0])))
    acc = np.array([*xdd_C, a])
    j = np.asarray(jerk, dtype=float)
    t = np.asarray(t)[:, None]
    x = x0 + xd0 * t + acc * t**2 / 2 + j * t**3 / 6
    xd = xd0 + acc * t + j * t**2 / 2
    xdd = acc + j * t
    return x, xd, xdd, np.broadcast_to(j, x.shape)


def test_torque_at_singular_instant_is_the_finite_limit():
    d = PAPER_DESIGN
    C = (-0.1, 0.45)
    for phi_s in orientation_singularities(d, C).phi:
        t = np.array([0.0, 1e-3, 1e-4, 1e-5, -1e-5])
        x, xd, xdd, xddd = _crossing_trajectory(d, C, phi_s, 2.0, (0.0, 0.0), (0.0, 0.0, 3.0), t)
        r = inverse_dynamics(d, x, xd, xdd, xddd=xddd)
        assert r.singular[0] and not r.singular[1:].any()
        assert np.all(np.isfinite(r.tau)) and r.crossable.all()
        # continuity: the neighbours converge to the singular value linearly in |t|
        err = np.abs(r.tau[1:4] - r.tau[0]).max(axis=1)
        assert err[2] < err[1] < err[0]
        assert err[2] < 1e-3 * max(1.0, np.abs(r.tau[0]).max())
        # neighbour interpolation (no jerk given) agrees to second order
        tt = np.array([-1e-4, 0.0, 1e-4])
        x2, xd2, xdd2, _ = _crossing_trajectory(d, C, phi_s, 2.0, (0.0, 0.0), (0.0, 0.0, 3.0), tt)
        r2 = inverse_dynamics(d, x2, xd2, xdd2, time=tt)
        assert np.allclose(r2.tau[1], r.tau[0], rtol=1e-5, atol=1e-6)


def test_singular_instant_without_jerk_or_times_is_an_error():
    d = PAPER_DESIGN
    phi_s = orientation_singularities(d, (-0.1, 0.45)).phi[0]
    x, xd, xdd, _ = _crossing_trajectory(d, (-0.1, 0.45), phi_s, 2.0, (0, 0), (0, 0, 0), np.array([0.0]))
    with pytest.raises(SingularityError, match="jerk"):
        inverse_dynamics(d, x[0], xd[0], xdd[0])


def test_singular_instant_violating_condition_is_flagged_infinite():
    d = PAPER_DESIGN
    phi_s = orientation_singularities(d, (-0.1, 0.45)).phi[0]
    x = np.array([-0.1, 0.45, phi_s])
    r = inverse_dynamics(d, x, [0, 0, 2.0], [0, 0, 0.0], xddd=[0, 0, 0])
    assert r.singular and not r.crossable
    assert np.all(np.isinf(r.tau)) and not np.any(np.isnan(r.tau))
    assert abs(r.residual) > 1e-3


def test_paper_claim_tau1_tau2_zero_with_C_fixed_does_not_hold():
    # Section 3.2: "if the platform position is not changed, the torques of actuators 1 and 2 are
    # cancelled". With C fixed qd1 = qd2 = 0, but the platform's inertia forces reach C.
    d = PAPER_DESIGN
    x = np.tile(PAPER_START_POSE, (3, 1))
    xd = [[0, 0, 0], [0, 0, 2.0], [0, 0, 0]]
    xdd = [[0, 0, 0], [0, 0, 0], [0, 0, 5.0]]
    r = inverse_dynamics(d, x, xd, xdd)
    assert np.allclose(r.tau[0], 0)
    assert np.all(np.abs(r.tau[1:, :2]) > 1e-3)
    assert np.allclose(r.qd[:, :2], 0) and np.allclose(r.qdd[:, :2], 0)


def test_angular_acceleration_loads_legs_1_and_2_through_the_two_force_link():
    # Even with a massless link 23 and the platform's CoM at C, leg 3 can turn the platform only
    # by a force along A3B3 at B3; its net force must be held at C by legs 1 and 2. Statics by
    # virtual power: tau_12 = -J_C^T F3, J_C = dC/dq12, F3 along u3 with moment Ip phidd about C.
    from decoupled_rrr.kinematics import kinematic_matrices

    d = PAPER_DESIGN.replace(
        rp=0.0, m2=(1.0, 1.0, 1e-12), I2=(0.009, 0.009, 0.0)
    )  # 1e-12 kg: the least a design has
    x = PAPER_START_POSE
    phidd = 5.0
    r = inverse_dynamics(d, x, [0, 0, 0], [0, 0, phidd])
    A, B = kinematic_matrices(d, x)
    j = inverse_geometry(d, x)
    u3 = j.B[2] - j.A[2]
    e = np.array([np.cos(x[2]), np.sin(x[2])])
    mu = d.Ip * phidd / (d.R * (e[0] * u3[1] - e[1] * u3[0]))
    F3 = mu * u3
    J_C = -np.linalg.solve(A[:2, :2], B[:2, :2])
    assert np.allclose(r.tau[:2], -J_C.T @ F3, rtol=1e-9)
    assert np.abs(r.tau[:2]).min() > 1e-3
    # and with phidd = 0 (steady rotation) these torques do vanish for this balanced design
    r0 = inverse_dynamics(d, x, [0, 0, 2.0], [0, 0, 0])
    assert np.abs(r0.tau[:2]).max() < 1e-12


# ---- bad input ---------------------------------------------------------------------------------
def test_bad_inputs_name_what_is_wrong():
    d = PAPER_DESIGN
    x = np.tile(PAPER_START_POSE, (4, 1))
    z = np.zeros((4, 3))
    with pytest.raises(InputError, match=r"xd has shape \(3, 3\)"):
        inverse_dynamics(d, x, z[:3], z)
    bad = z.copy()
    bad[2, 1] = np.nan
    with pytest.raises(InputError, match="xdd is not finite at sample 2"):
        inverse_dynamics(d, x, z, bad)
    far = x.copy()
    far[3, 0] = 1.0
    with pytest.raises(UnreachableError, match="sample 3") as exc:
        inverse_dynamics(d, far, z, z)
    assert exc.value.leg in (1, 2, 3) and exc.value.sample == 3
    with pytest.raises(InputError, match=r"shape \(\.\.\., 3\)"):
        inverse_dynamics(d, [0.0, 0.4], [0, 0], [0, 0])


def test_unreachable_leg_3_is_named():
    d = PAPER_DESIGN
    # C reachable by the five-bar, B3 not by leg 3: shrink leg 3
    d3 = d.replace(L1=(0.33, 0.33, 0.05), L2=(0.33, 0.33, 0.05))
    with pytest.raises(UnreachableError) as exc:
        inverse_dynamics(d3, PAPER_START_POSE, [0, 0, 0], [0, 0, 0])
    assert exc.value.leg == 3 and "leg 3" in str(exc.value)


def test_inverse_geometry_and_dynamics_agree_on_q(rng):
    d = random_design(rng)
    x, xd, xdd = random_state(rng, d, 10)
    assert np.allclose(inverse_dynamics(d, x, xd, xdd).q, inverse_geometry(d, x).q)


# ---- backends: one kernel source, three runs ---------------------------------------------------
def test_compiled_numpy_and_scalar_backends_agree(rng):
    from decoupled_rrr.kernels import backends as _backends

    if _backends.compiled() is None:
        pytest.skip("the C kernels are not built: only the numpy and scalar backends exist")
    for _ in range(5):
        d = random_design(rng)
        x, xd, xdd = random_state(rng, d, 50)
        a = inverse_dynamics(d, x, xd, xdd, backend="numpy")
        b = inverse_dynamics(d, x, xd, xdd, backend="compiled")
        for field in ("tau", "lam", "w_b", "w_p", "q", "qd", "qdd", "sine", "type1_sine"):
            assert np.allclose(getattr(a, field), getattr(b, field), rtol=1e-12, atol=1e-12), field
        scalar = DynamicModel(d, backend="numpy")  # plain floats, not C
        tau = np.array([scalar.torques(x[k], xd[k], xdd[k]) for k in range(5)])
        assert np.allclose(tau, b.tau[:5], rtol=1e-12, atol=1e-12)


def test_kernel_output_layout_is_defined_once(rng):
    """The kernel's outputs are one named tuple; the batch rows follow its field order exactly."""
    from decoupled_rrr.dynamics.kernel import constants, evaluate
    from decoupled_rrr.kernels import backends, source

    assert source.N_OUT == len(source.Output._fields) == len(set(source.Output._fields))
    d = random_design(rng)
    x, xd, xdd = random_state(rng, d, 7)
    k = constants(d)
    for backend in ["numpy"] + (["compiled"] if backends.compiled() is not None else []):
        rows = evaluate(k, x, xd, xdd, backend=backend).rows
        for n in range(7):
            r = backends.SCALAR.model(k, *map(float, x[n]), *map(float, xd[n]), *map(float, xdd[n]))
            assert isinstance(r, tuple) and r._fields == source.Output._fields
            np.testing.assert_allclose(rows[:, n], np.array(r), rtol=1e-12, atol=1e-12)
    out = evaluate(k, x, xd, xdd)
    np.testing.assert_array_equal(out.tau, np.stack([out.tau1, out.tau2, out.tau3], -1))
    with pytest.raises(AttributeError):
        out.not_a_field  # noqa: B018
