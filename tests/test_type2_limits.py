"""Type 2 singularities of both kinds (issue 14): t_s from ker A, the crossing condition t_s^T w_p = 0
(Eq. 5), the finite limit of the torques at a singular instant and its higher-order cases.

Oracles: the identity A t_s = 0 at singular poses found by bisection on sines computed here (from
the inverse geometry's points, ``conftest.singularity_sines``), the identity t_s^T w_p = (A t_s)^T lam
at regular poses, central finite differences for the series' derivatives, the hand-derived
l'Hopital limit of lam_3 (the package's former ``singular_lam3``), the two-sided limit of tau(t)
evaluated at regular instants around the singular one, and Pinocchio's KKT model close by; for the
follow-up (each sample its own order, at its own scale): every row of a mixed batch against the
sample alone, a time-rescaled motion (tau scales exactly), the blow-up rate of tau(t) at a rest,
the kernel source run on long doubles near a stop, and a refined-grid fit of a plan's pole residues.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from conftest import random_design, random_poses, random_rotation_point, singularity_sines
from scipy.optimize import brentq

from decoupled_rrr.design import PAPER_DESIGN
from decoupled_rrr.dynamics import (
    crossing_acceleration,
    crossing_residual,
    inverse_dynamics,
    kernel_vector,
    reduced_parameters,
    type2_acceleration,
    type2_kind,
    type2_residual,
)
from decoupled_rrr.dynamics.crossing import singular_lam3, singular_limit, type2_derivatives
from decoupled_rrr.dynamics.torque_only import torques
from decoupled_rrr.errors import SingularityWarning
from decoupled_rrr.kernels import jets
from decoupled_rrr.kinematics import joint_motion, kinematic_matrices
from decoupled_rrr.singularities import SINGULAR_SINE, orientation_singularities

KINDS = ("leg 3", "five-bar")
E_PHI = np.array([0.0, 0.0, 1.0])


# ---- helpers: singular poses and motions through them -----------------------------------------
def fivebar_singular_pose(rng, design, *, min_sine=0.1):
    """A pose on the five-bar's Type 2 singularity: bisection of sin(A1 C, A2 C) along a random
    segment of C from a regular pose, keeping every leg and leg 3's alignment away from theirs."""
    for x0 in random_poses(rng, design, 200, min_sine=min_sine):
        u = rng.normal(size=2)
        step = np.array([*(u / np.linalg.norm(u)), 0.0])
        s = np.linspace(0.0, 0.4, 81)
        legs, fb, ori = singularity_sines(design, x0 + s[:, None] * step)
        good = np.isfinite(fb) & (np.abs(legs) >= min_sine).all(-1) & (np.abs(ori) >= min_sine)
        stop = np.argmin(good) if not good.all() else len(s)
        flips = np.flatnonzero(fb[: stop - 1] * fb[1:stop] < 0)
        if not len(flips):
            continue
        i = flips[0]
        root = brentq(
            lambda v: singularity_sines(design, x0 + v * step)[1], s[i], s[i + 1], xtol=1e-16, rtol=1e-15
        )
        x = x0 + root * step
        legs, fb, ori = singularity_sines(design, x)
        if np.abs(legs).min() >= min_sine and abs(ori) >= min_sine:
            return x
    raise RuntimeError("no five-bar singular pose found")  # pragma: no cover


def leg3_singular_poses(rng, design):
    """Both orientation singularities (leg 3) of a platform turn about a random point C."""
    C = random_rotation_point(rng, design)
    return [np.array([*C, phi]) for phi in orientation_singularities(design, C).phi]


def singular_pose(rng, kind, design=None):
    """(design, pose) on a singularity of ``kind`` on a random design (or the given one)."""
    if kind == "leg 3":
        design = design or random_design(rng, full_rotation=True)
        return design, leg3_singular_poses(rng, design)[0]
    design = design or random_design(rng)
    return design, fivebar_singular_pose(rng, design)


def at_times(D, t):
    """The Taylor polynomial motion with derivatives D (K + 1, 3) at t = 0, and its derivatives at
    times t: shape (K + 1, len(t), 3) (x, xd, xdd, ...)."""
    t = np.asarray(t, dtype=float)
    K = len(D) - 1
    return np.stack(
        [sum(D[i + j] * t[:, None] ** i / math.factorial(i) for i in range(K + 1 - j)) for j in range(K + 1)]
    )


def singular_motion(rng, design, x0, kind, *, stop=False, conditions=2):
    """Derivatives (5, 3) at t = 0 of a quartic motion on the singularity of ``kind`` at x0.

    Crossing at a random speed (``stop=False``: det A vanishes to order 1) or stopping on it
    (xd = 0: order 2). ``conditions`` of the crossing conditions are met, through phi's motion:
    t_s^T w_p = 0 by the acceleration (it is affine in it), d/dt t_s^T w_p = 0 by the jerk (affine
    in it at the instant; two evaluations of the series' derivative give it).
    """
    v = np.zeros(3) if stop else np.array([*rng.normal(0, 0.2, 2), rng.uniform(0.5, 2.0)])
    D = np.array(
        [x0, v, [*rng.normal(0, 1.0, 2), rng.normal()], rng.normal(0, 1.0, 3), rng.normal(0, 1.0, 3)]
    )
    if conditions >= 1:
        D[2] += float(type2_acceleration(design, x0, D[1], D[2], E_PHI, kind=kind)) * E_PHI
    if conditions >= 2:
        r1 = [
            type2_derivatives(design, (D + s * np.eye(5)[3][:, None] * E_PHI)[:, None], kind=kind).residual[
                1, 0
            ]
            for s in (0.0, 1.0)
        ]
        D[3] += -r1[0] / (r1[1] - r1[0]) * E_PHI
    return D


def two_sided_limit(f, hs):
    """The value at t = 0 of a polynomial fitted (degree 5) to f(t) at t = +-hs: f's two-sided limit."""
    t = np.concatenate([-hs, hs])
    return np.polynomial.polynomial.polyfit(t, f(t), 5)[0]


def rel(a, b):
    return np.max(np.abs(np.asarray(a) - b)) / max(np.max(np.abs(b)), 1e-300)


def hand_lam3(design, X, Xd, Xdd, Xddd):
    """lam_3 = (d w_p,3/dt) / (d a33/dt) at leg 3's singularity, derived by hand (the package's former
    ``singular_lam3``): an oracle for the series' l'Hopital rule."""
    m = joint_motion(design, X, Xd, Xdd, Xddd)
    p = reduced_parameters(design)
    j = m.joints
    phi, phid, phiddd = X[:, 2], Xd[:, 2], Xddd[:, 2]
    q3, qd3, qdd3, qddd3 = j.q[:, 2], m.qd[:, 2], m.qdd[:, 2], m.qddd[:, 2]
    d, dd = q3 - phi, qd3 - phid
    c, s = np.cos(phi), np.sin(phi)
    aC, jC = Xdd[:, :2], Xddd[:, :2]
    wp3_dot = (
        p.I_rp * phiddd
        + p.I_r3
        * (qddd3 * np.cos(d) - qdd3 * np.sin(d) * dd - 2 * qd3 * qdd3 * np.sin(d) - qd3**2 * np.cos(d) * dd)
        + p.I_r4 * (-jC[:, 0] * s + jC[:, 1] * c - phid * (aC[:, 0] * c + aC[:, 1] * s))
    )
    u3 = j.B[:, 2] - j.A[:, 2]
    vB3 = Xd[:, :2] + design.R * phid[:, None] * np.stack([-s, c], -1)
    vA3 = design.L1[2] * qd3[:, None] * np.stack([-np.sin(q3), np.cos(q3)], -1)
    w3 = vB3 - vA3
    a33_dot = design.R * (phid * (-s * u3[:, 1] - c * u3[:, 0]) + c * w3[:, 1] - s * w3[:, 0])
    return wp3_dot / a33_dot


# ---- t_s spans ker A ---------------------------------------------------------------------------
@pytest.mark.parametrize("kind", KINDS)
def test_kernel_vector_spans_ker_A_at_random_singular_poses(rng, kind):
    worst = 0.0
    for _ in range(6):
        design, x = singular_pose(rng, kind)
        A, _ = kinematic_matrices(design, x)
        t_s = kernel_vector(design, x)
        assert type2_kind(design, x) == kind  # the nearer singularity is the one found
        assert abs(np.linalg.det(A)) < 1e-9 * np.prod(np.linalg.norm(A, axis=1))  # not vacuous: A is singular
        err = np.linalg.norm(A @ t_s) / (np.linalg.norm(A) * np.linalg.norm(t_s))
        worst = max(worst, err)
        if kind == "leg 3":
            assert np.array_equal(t_s, E_PHI)
        else:
            assert abs(np.hypot(*t_s[:2]) - 1.0) < 1e-12 and abs(t_s[2]) > 0
    assert worst < 1e-12, worst


def test_kernel_vector_is_continuous_along_a_motion_through_the_fivebar_singularity(rng):
    design, x0 = singular_pose(rng, "five-bar")
    D = singular_motion(rng, design, x0, "five-bar")
    t = np.linspace(-0.02, 0.02, 401)
    X = at_times(D, t)
    t_s = kernel_vector(design, X[0], kind="five-bar")
    sine = singularity_sines(design, X[0])[1]
    assert sine[0] * sine[-1] < 0  # not vacuous: the motion crosses the singularity
    steps = np.linalg.norm(np.diff(t_s, axis=0), axis=1)
    assert steps.max() < 5 * np.median(steps) and np.linalg.norm(t_s[-1] - t_s[0]) < 1.0  # no sign flip


# ---- the residual --------------------------------------------------------------------------------
def test_type2_residual_is_leg3s_crossing_residual_at_its_singular_poses(rng):
    for _ in range(5):
        design = random_design(rng, full_rotation=True)
        X = np.array(leg3_singular_poses(rng, design))
        Xd, Xdd = rng.normal(0, 1, X.shape), rng.normal(0, 1, X.shape)
        res = type2_residual(design, X, Xd, Xdd)
        assert np.array_equal(res, crossing_residual(design, X, Xd, Xdd))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SingularityWarning)  # tau is inf there: w_p is not
            w_p = inverse_dynamics(design, X, Xd, Xdd, xddd=Xdd).w_p
        assert np.allclose(res, w_p[:, 2], rtol=1e-12, atol=0)


@pytest.mark.parametrize("kind", KINDS)
def test_residual_is_the_power_of_lam_on_A_t_s_near_the_singularity(rng, kind):
    """Eq. 5's identity t_s^T w_p = (A t_s)^T lam at regular poses near the singularity: the residual
    is the singular part of lam (the identity fails for a vector not tied to A this way)."""
    design, x0 = singular_pose(rng, kind)
    for dx in ([1e-3, 0, 0.01], [0, -2e-3, -0.02], [5e-4, 5e-4, 0.005]):
        x = x0 + dx
        xd, xdd = rng.normal(0, 1, 3), rng.normal(0, 1, 3)
        r = inverse_dynamics(design, x, xd, xdd)
        A, _ = kinematic_matrices(design, x)
        t_s = kernel_vector(design, x, kind=kind)
        res = type2_residual(design, x, xd, xdd, kind=kind)
        assert abs(res - (A @ t_s) @ r.lam) < 1e-9 * (np.abs(t_s) @ np.abs(r.w_p))


@pytest.mark.parametrize("kind", KINDS)
def test_acceleration_along_any_direction_zeroes_the_residual(rng, kind):
    design, x = singular_pose(rng, kind)
    p = reduced_parameters(design)
    for _ in range(5):
        xd, xdd, direction = rng.normal(0, 1, 3), rng.normal(0, 1, 3), rng.normal(0, 1, 3)
        s = type2_acceleration(design, x, xd, xdd, direction, kind=kind)
        scale = np.abs(type2_residual(design, x, xd, xdd + direction, kind=kind)) + np.abs(s)
        assert abs(type2_residual(design, x, xd, xdd + s * direction, kind=kind)) < 1e-12 * scale
    if kind == "leg 3":  # the slope along phidd is I_rp there (u3 parallel to e)
        xd = rng.normal(0, 1, 3)
        a = crossing_acceleration(design, x, xd, [0.3, -0.2, 0.0])
        r0 = crossing_residual(design, x, xd, [0.3, -0.2, 0.0])
        assert np.isclose(a, -r0 / p.I_rp, rtol=1e-9)


# ---- the series' derivatives ---------------------------------------------------------------------
@pytest.mark.parametrize("kind", KINDS)
def test_series_derivatives_match_finite_differences(rng, kind):
    for _ in range(4):
        design, x0 = singular_pose(rng, kind)
        x0 = x0 + [
            rng.normal(0, 1e-3),
            rng.normal(0, 1e-3),
            rng.normal(0, 0.05),
        ]  # near, not on, the singularity
        D = np.array([x0, *rng.normal(0, 1, (4, 3))])
        got = type2_derivatives(design, D[:, None], kind=kind)
        for order in (1, 2):
            fd = [
                _central_difference(
                    lambda X: (
                        kernel_vector(design, X[0], kind=kind),
                        type2_residual(design, X[0], X[1], X[2], kind=kind),
                    ),
                    D,
                    h,
                    order,
                )
                for h in (2e-4, 1e-4)
            ]
            t_s, res = ((4 * fd[1][i] - fd[0][i]) / 3 for i in range(2))  # Richardson: O(h^4)
            assert rel(got.t_s[order, 0], t_s) < 1e-8 and rel(got.residual[order, 0], res) < 1e-7
        assert np.allclose(got.t_s[0, 0], kernel_vector(design, x0, kind=kind), rtol=1e-14, atol=1e-15)


def taylor_coefficients(f, t0, n, r=0.25, m=512):
    """The first n Taylor coefficients of f at t0 by Cauchy's integral on a circle of radius r (the
    trapezoid rule on a periodic analytic function: accurate to rounding)."""
    z = r * np.exp(2j * np.pi * np.arange(m) / m)
    return (np.fft.fft(f(t0 + z)) / m).real[:n] / r ** np.arange(n)


def _central_difference(f, D, h, order):
    """The first or second central difference in time of f(motion at t) at t = 0 (each f returns a tuple)."""
    v = [f(at_times(D, [t])[:, 0]) for t in (-h, 0.0, h)]
    if order == 1:
        return tuple((b - a) / (2 * h) for a, b in zip(v[0], v[2], strict=False))
    return tuple((a - 2 * m + b) / h**2 for a, m, b in zip(*v, strict=False))


def test_jet_arithmetic_against_known_series():
    t = jets.Jet(np.array([0.3, 1.0, 0.0, 0.0, 0.0]))  # t0 + h, to order 4
    for got, f in [
        (jets.sin(t), np.sin),
        (jets.cos(t), np.cos),
        (jets.sqrt(t), np.sqrt),
        (jets.atan2(t, 1.0 - t), lambda z: np.arctan(z / (1.0 - z))),
        (1.0 / (t * t + 1.0) - t**3, lambda z: 1 / (z * z + 1) - z**3),
    ]:
        assert np.allclose(got.c, taylor_coefficients(f, 0.3, 5), rtol=1e-12, atol=1e-12)
    assert jets.DEN_TOL == SINGULAR_SINE  # det A's coefficients vanish as the alignment sines do
    # l'Hopital: (1 - cos h) / h^2 -> 1/2, with two fewer coefficients
    h = jets.Jet(np.array([0.0, 1.0, 0.0, 0.0, 0.0]))
    q = (1.0 - jets.cos(h)) / (h * h)
    assert np.allclose(q.c[:3], [0.5, 0.0, -1 / 24], atol=1e-15) and np.isnan(q.c[3:]).all()  # two unknown
    assert np.isinf(((1.0 + h) / h).c).all()  # a pole
    assert np.isnan(((h * h * h * h * h) / (h * h * h * h * h)).c).all()  # vanishes to every order held


# ---- the finite limit at leg 3's singularity: against the hand-derived l'Hopital ----------------
def test_series_limit_equals_the_hand_derived_lam3(rng):
    worst, n = 0.0, 0
    for _ in range(12):
        design = random_design(rng, full_rotation=True)
        for x in leg3_singular_poses(rng, design):
            D = singular_motion(rng, design, x, "leg 3", conditions=1)[:4]
            lam3 = inverse_dynamics(design, *D[:3], xddd=D[3]).lam[2]
            ref = hand_lam3(design, *(v[None] for v in D))[0]
            assert np.isclose(singular_lam3(design, *(v[None] for v in D))[0], lam3, rtol=1e-14, atol=0)
            worst, n = max(worst, abs(lam3 - ref) / abs(ref)), n + 1
    assert n >= 20 and worst < 1e-12, worst


# ---- the finite limit at the five-bar's singularity --------------------------------------------
def _tau(design, D, t, **kw):
    M = at_times(D, t)
    return inverse_dynamics(design, M[0], M[1], M[2], **kw).tau


@pytest.mark.parametrize("seed_design", [None, "paper"])
def test_fivebar_limit_equals_the_two_sided_limit(rng, seed_design):
    design = PAPER_DESIGN if seed_design else random_design(rng)
    for _ in range(3):
        design, x0 = singular_pose(rng, "five-bar", design)
        D = singular_motion(rng, design, x0, "five-bar", conditions=1)
        r = inverse_dynamics(design, *D[:3], xddd=D[3])
        assert r.singular and r.crossable and np.isfinite(r.tau).all()
        hs = np.array([1e-3, 5e-4, 2.5e-4, 1.25e-4])
        ref = np.array([two_sided_limit(lambda t: _tau(design, D, t)[:, i], hs) for i in range(3)])
        assert rel(r.tau, ref) < 1e-7, (r.tau, ref)
        # and the torque approaches it from both sides, continuously
        near = _tau(design, D, [-1e-6, 1e-6])
        assert (
            rel(near, r.tau) < 1e-4
            and abs(singularity_sines(design, at_times(D, [1e-6])[0])[1][0]) > SINGULAR_SINE
        )


def test_fivebar_limit_is_pinocchios_kkt_torque_close_by(rng):
    pytest.importorskip("pinocchio")
    from pinocchio_model import PinocchioRobot

    design = PAPER_DESIGN
    robot = PinocchioRobot(design)
    for _ in range(2):
        _, x0 = singular_pose(rng, "five-bar", design)
        D = singular_motion(rng, design, x0, "five-bar", conditions=1)
        tau = inverse_dynamics(design, *D[:3], xddd=D[3]).tau
        kkt = lambda t: robot.inverse_dynamics(*at_times(D, t)[:3]).tau  # noqa: E731
        ref = np.array(
            [
                two_sided_limit(lambda t: kkt(t)[:, i], np.array([1e-3, 5e-4, 2.5e-4, 1.25e-4]))
                for i in range(3)
            ]
        )
        assert rel(tau, ref) < 1e-7, (tau, ref)


@pytest.mark.parametrize("kind", KINDS)
def test_a_crossing_that_violates_the_condition_blows_up_like_one_over_t(rng, kind):
    design, x0 = singular_pose(rng, kind, PAPER_DESIGN if kind == "five-bar" else None)
    D = singular_motion(rng, design, x0, kind, conditions=1)
    D[2] += 0.5 * E_PHI  # the condition no longer holds
    h = np.logspace(-4, -6, 9)
    for side in (-1.0, 1.0):
        tau = np.abs(_tau(design, D, side * h)).max(axis=1)
        slope = np.polyfit(np.log(h), np.log(tau), 1)[0]
        assert abs(slope + 1.0) < 0.05, slope
    with pytest.warns(SingularityWarning, match=kind) as w:
        r = inverse_dynamics(design, *D[:3], xddd=D[3])
    assert np.isinf(r.tau).all() and not np.isnan(r.tau).any() and not r.crossable
    res = type2_residual(design, *D[:3], kind=kind)
    assert abs(res) > 1e-3 and f"t_s^T w_p = {res:.6g}" in str(w[0].message)


# ---- higher order: a motion that stops on the singularity and leaves it -------------------------
@pytest.mark.parametrize("kind", KINDS)
def test_stop_on_the_singularity_limit_with_both_conditions(rng, kind):
    design, x0 = singular_pose(rng, kind, PAPER_DESIGN if kind == "five-bar" else None)
    D = singular_motion(rng, design, x0, kind, stop=True, conditions=2)
    vanishing = type2_derivatives(design, D[:, None], kind=kind).residual[:2, 0]
    assert np.abs(vanishing).max() < 1e-12 * np.abs(D).max()
    sine = singularity_sines(design, at_times(D, [-1e-2, 1e-2])[0])[1 if kind == "five-bar" else 2]
    assert sine[0] * sine[1] > 0  # not vacuous: det A touches zero (order 2) and keeps its sign
    r = inverse_dynamics(design, *D[:3], xddd=D[3], xdddd=D[4])
    assert r.singular and r.crossable and np.isfinite(r.tau).all()
    hs = np.array([2e-3, 1e-3, 5e-4, 2.5e-4])
    ref = np.array([two_sided_limit(lambda t: _tau(design, D, t)[:, i], hs) for i in range(3)])
    assert rel(r.tau, ref) < 1e-6, (r.tau, ref)
    # the torque-only path hands the sample to the same limit, given the snap too
    assert np.array_equal(
        torques(design, D[0][None], D[1][None], D[2][None], D[3][None], xdddd=D[4][None])[0], r.tau
    )
    # the jerk alone does not resolve it: inf, with the warning saying what is missing
    with pytest.warns(SingularityWarning, match="snap"):
        assert np.isinf(inverse_dynamics(design, *D[:3], xddd=D[3]).tau).all()


@pytest.mark.parametrize("kind", KINDS)
def test_stop_on_the_singularity_with_only_the_first_condition_grows_unbounded(rng, kind):
    design, x0 = singular_pose(rng, kind, PAPER_DESIGN if kind == "five-bar" else None)
    D = singular_motion(rng, design, x0, kind, stop=True, conditions=1)
    assert abs(type2_derivatives(design, D[:, None], kind=kind).residual[1, 0]) > 1e-3
    h = np.logspace(-2, -4, 9)  # det A ~ t^2: closer, the sample is within SINGULAR_SINE of singular
    for side in (-1.0, 1.0):
        tau = np.abs(_tau(design, D, side * h)).max(axis=1)
        assert np.all(np.diff(tau) > 0) and tau[-1] > 10 * tau[0]
        assert np.ptp(h[-3:] * tau[-3:]) < 0.1 * np.mean(h[-3:] * tau[-3:])  # like 1/|t|, not slower
    with pytest.warns(SingularityWarning, match="condition"):
        r = inverse_dynamics(design, *D[:3], xddd=D[3], xdddd=D[4])
    assert np.isinf(r.tau).all() and not np.isnan(r.tau).any()


# ---- each sample its own order (issue 14 follow-up) ------------------------------------------------
def _rows_equal(batch, singles):
    """Every row of a batch result equal, bit for bit, to the single-sample results."""
    for i, r in enumerate(singles):
        assert np.array_equal(batch.tau[i], r.tau) and np.array_equal(batch.lam[i], r.lam), i
        assert batch.crossable[i] == r.crossable and batch.singular[i] == r.singular, i


def test_a_batch_mixing_kinds_and_orders_gives_each_sample_its_own_limit(rng):
    design = PAPER_DESIGN
    _, x5 = singular_pose(rng, "five-bar", design)
    x3 = leg3_singular_poses(rng, design)[0]
    motions = [
        singular_motion(rng, design, x3, "leg 3"),
        singular_motion(rng, design, x5, "five-bar"),
        singular_motion(rng, design, x3, "leg 3", stop=True),
        singular_motion(rng, design, x5, "five-bar", stop=True),
        np.array([x5 + [0.01, -0.01, 0.2], *rng.normal(0, 1, (4, 3))]),  # regular samples
        np.array([x3 + [-0.02, 0.0, 0.3], *rng.normal(0, 1, (4, 3))]),
    ]
    bad = singular_motion(rng, design, x5, "five-bar", conditions=1)
    bad[2] += E_PHI  # violates t_s^T w_p = 0: a pole, inf
    motions.append(bad)
    D = np.stack(motions, 1)  # (5, N, 3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SingularityWarning)
        for K in (3, 4):  # the jerk (orders 1), and the snap (orders 1 and 2)
            kw = dict(xddd=D[3]) if K == 3 else dict(xddd=D[3], xdddd=D[4])
            batch = inverse_dynamics(design, *D[:3], **kw)
            singles = [
                inverse_dynamics(
                    design, *M[:3], **({"xddd": M[3]} if K == 3 else {"xddd": M[3], "xdddd": M[4]})
                )
                for M in motions
            ]
            _rows_equal(batch, singles)
            assert batch.singular.tolist() == [True] * 4 + [False] * 2 + [True]  # not vacuous
            finite = np.isfinite(batch.tau).all(-1).tolist()
            assert finite == (
                [True, True, False, False, True, True, False] if K == 3 else [True] * 6 + [False]
            )


def test_torques_of_the_fivebar_example_plan_through_the_cli_are_finite(tmp_path):
    import shutil
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    exe = shutil.which("decoupled-rrr", path=str(Path(sys.executable).parent)) or "decoupled-rrr"
    run = lambda *a: subprocess.run([exe, *a], capture_output=True, text=True, timeout=120)  # noqa: E731
    p = run(
        "plan", "--spec", str(root / "examples" / "fivebar_crossing.toml"), "--output", str(tmp_path / "plan")
    )
    assert p.returncode == 0, p.stderr
    traj = tmp_path / "plan" / "trajectory.csv"
    assert "xdddd" not in traj.read_text().splitlines()[0]  # no snap column: the limit uses the jerk only
    p = run("torques", "--trajectory", str(traj), "--output", str(tmp_path / "tau.csv"))
    assert p.returncode == 0 and "infinite" not in p.stderr, p.stderr
    import pandas as pd

    got, planned = pd.read_csv(tmp_path / "tau.csv"), pd.read_csv(traj)
    cols = ["tau1_Nm", "tau2_Nm", "tau3_Nm"]
    assert np.isfinite(got[cols].to_numpy()).all()
    assert np.allclose(
        got[cols], planned[cols], rtol=1e-12, atol=1e-12
    )  # the plan's own torques (given the snap)


# ---- the motion's own scale: a negligible derivative vanishes (a near rest) --------------------------
def quartic_stop(x0, v, u, K=4, a=0.3):
    """Derivatives (K + 1, 3) at t = u of the motion x0 + v a t^4: a stop at t = 0 (det A ~ t^4 there)."""
    return np.array(
        [x0 + v * a * u**4, 4 * v * a * u**3, 12 * v * a * u**2, 24 * v * a * u, 24 * v * a, 0 * v, 0 * v]
    )[: K + 1]


def rest_direction(rng, design, x0, kind, *, meets=True):
    """A unit direction v of the pose: meets=True makes t_s^T w_p = 0 for the acceleration v at rest at x0
    (then along the line x0 + v s every derivative meets it too), else a random one (it fails)."""
    v = rng.normal(0, 1, 3)
    if meets:
        v += float(type2_acceleration(design, x0, np.zeros(3), v, E_PHI, kind=kind)) * E_PHI
    return v / np.linalg.norm(v)


@pytest.mark.parametrize("kind", KINDS)
def test_a_speed_negligible_at_the_motions_scale_is_a_stop(rng, kind):
    # a stop (order 2) meeting both conditions, its speed 1e-45 instead of 0: the same limit, not the
    # order-1 quotient of two rounding-level coefficients (2.6e16 N m before)
    design, x0 = singular_pose(rng, kind, PAPER_DESIGN if kind == "five-bar" else None)
    D = singular_motion(rng, design, x0, kind, stop=True, conditions=2)
    exact = inverse_dynamics(design, *D[:3], xddd=D[3], xdddd=D[4])
    assert exact.crossable and np.isfinite(exact.tau).all()
    D[1] = rng.normal(0, 1e-45, 3)
    near = inverse_dynamics(design, *D[:3], xddd=D[3], xdddd=D[4])
    assert near.singular and near.crossable and rel(near.tau, exact.tau) < 1e-12, (near.tau, exact.tau)


@pytest.mark.parametrize("kind", KINDS)
def test_the_verdict_does_not_depend_on_the_time_unit(rng, kind):
    # the same motion run 2^150 times slower (derivatives ~1e-45): tau scales by 2^-300, exactly
    design, x0 = singular_pose(rng, kind, PAPER_DESIGN if kind == "five-bar" else None)
    for conditions in (1, 0):
        D = singular_motion(rng, design, x0, kind, conditions=conditions)[:4]
        slow = D * (2.0**-150) ** np.arange(4)[:, None]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SingularityWarning)
            r, s = (inverse_dynamics(design, *M[:3], xddd=M[3]) for M in (D, slow))
        assert np.abs(slow[1]).max() < 1e-44 and r.crossable == bool(conditions) == s.crossable
        assert np.array_equal(s.tau, r.tau * 2.0**-300)


@pytest.mark.parametrize("kind", KINDS)
def test_a_sample_a_femtosecond_from_a_stop_gets_the_stops_verdict(rng, kind):
    # derivatives 1e-45, 1e-30, 1e-15 beside the snap: the stop of order 4 that they round, whose
    # limit needs x^(5) and x^(6) (NaN: inf with the warning), or a pole where the snap fails the condition
    design, x0 = singular_pose(rng, kind, PAPER_DESIGN if kind == "five-bar" else None)
    for meets in (True, False):
        v = rest_direction(rng, design, x0, kind, meets=meets)
        for u in (0.0, 2.0**-50):
            D = quartic_stop(x0, v, u)
            with pytest.warns(SingularityWarning, match="derivatives" if meets else "condition"):
                r = inverse_dynamics(design, *D[:3], xddd=D[3], xdddd=D[4])
            assert np.isinf(r.tau).all() and not r.crossable
        # with x^(5), x^(6) (zero: the straight departure) the order-4 limit is 0, as |tau| ~ t^2 says
        limit = singular_limit(design, quartic_stop(x0, v, 0.0, K=6)[:, None])
        assert limit.resolved[0] == (1 if meets else 0)
        if meets:
            assert np.abs(limit.tau).max() < 1e-12


# ---- at rest on the singularity ------------------------------------------------------------------
@pytest.mark.parametrize("kind", KINDS)
def test_at_rest_the_limit_is_zero_only_where_w_p_vanishes_to_the_order_given(rng, kind):
    design, x0 = singular_pose(rng, kind, PAPER_DESIGN if kind == "five-bar" else None)
    zero = np.zeros(3)
    # every derivative 0: w_p = 0, the condition holds at every order given, tau = 0
    with warnings.catch_warnings():
        warnings.simplefilter("error", SingularityWarning)
        r = inverse_dynamics(design, x0, zero, zero, xddd=zero)
    assert r.singular and r.crossable and np.array_equal(r.tau, zero) and np.array_equal(r.w_p, zero)
    # at rest with an acceleration (or only a snap) that violates t_s^T w_p = 0: a pole, |tau| ~ 1/t^2
    v = rest_direction(rng, design, x0, kind, meets=False)
    for p in (2, 4):
        D = np.zeros((5, 3))
        D[0], D[p] = x0, v
        with pytest.warns(SingularityWarning, match="condition") as w:
            r = inverse_dynamics(design, *D[:3], xddd=D[3], xdddd=D[4])
        assert np.isinf(r.tau).all() and not r.crossable
        assert p == 4 or f"t_s^T w_p = {type2_residual(design, *D[:3], kind=kind):.6g}" in str(w[0].message)
        h = np.logspace(-2, -1, 5) if p == 4 else np.logspace(-3, -2, 5)  # |sine| > SINGULAR_SINE there
        for side in (-1.0, 1.0):
            tau = np.abs(_tau(design, D, side * h)).max(axis=1)
            assert abs(np.polyfit(np.log(h), np.log(tau), 1)[0] + 2.0) < 0.1


# ---- near the singularity, not on it ---------------------------------------------------------------
def extended_tau(design, D):
    """tau of the kernel source run by numpy on long doubles (64-bit mantissa): the regular value to
    ~1e-19 / |sine| relative, an oracle for the double-precision one near a singularity."""
    from decoupled_rrr.dynamics.kernel import constants
    from decoupled_rrr.kernels import source

    X, Xd, Xdd = (np.asarray(v, dtype=np.longdouble)[:, None] for v in D[:3])
    with np.errstate(all="ignore"):
        out = source.model(constants(design), *X, *Xd, *Xdd)
    return np.array([out.tau1[0], out.tau2[0], out.tau3[0]], dtype=float)


@pytest.mark.parametrize("kind", KINDS)
def test_near_a_stop_a_sample_gets_its_regular_value(rng, kind):
    # a millisecond from a stop det A ~ t^4 is within SINGULAR_SINE of 0 but its zero is not there:
    # the value is num / den, right to ~1e-16 / |sine|, bounded along a direction that meets the
    # condition and ~1/t^2 along one that does not (before: inf, or an order-1 quotient 1.4x off)
    assert np.finfo(np.longdouble).eps < 1e-18
    design, x0 = singular_pose(rng, kind, PAPER_DESIGN if kind == "five-bar" else None)
    seen = 0
    for meets in (True, False):
        v = rest_direction(rng, design, x0, kind, meets=meets)
        probe = inverse_dynamics(design, *quartic_stop(x0, v, 0.05)[:3])
        c = abs(probe.fivebar_sine if kind == "five-bar" else probe.sine) / 0.05**4  # |sine| ~ c t^4
        for target in (3e-10, 3e-11, 3e-12):
            u = (target / c) ** 0.25
            D = quartic_stop(x0, v, u)
            r = inverse_dynamics(design, *D[:3], xddd=D[3], xdddd=D[4])
            sine = abs(r.fivebar_sine if kind == "five-bar" else r.sine)
            seen += 1e-13 < sine < SINGULAR_SINE
            assert r.singular == (sine < SINGULAR_SINE) and r.crossable and np.isfinite(r.tau).all()
            ref = extended_tau(design, D)
            assert rel(r.tau, ref) < 1e-14 / sine, (u, sine, r.tau, ref)
            assert np.array_equal(inverse_dynamics(design, *D[:3], xddd=D[3]).tau, r.tau)  # the jerk suffices
    assert seen == 6  # not vacuous: the samples are within SINGULAR_SINE, and above rounding


# ---- the pole coefficients of a plan, at every Type 2 crossing -------------------------------------
@pytest.mark.parametrize("turns", [0.0, 1.0])
def test_pole_coefficients_at_every_crossing_match_a_refined_grid(turns):
    from decoupled_rrr.planning import CPath, MotionSpec, plan_motion
    from decoupled_rrr.planning.poles import torque_line

    path = CPath(kind="polyline", points=[(0.05, 0.25), (0.05, 0.12)], duration=2.0)
    plan = plan_motion(
        PAPER_DESIGN, MotionSpec(path=path, turns=turns, duration=2.0, method="polynomial", samples=801)
    )
    kinds = [c.kind for c in plan.crossings]
    assert sorted(kinds) == sorted(["five-bar"] + ["leg 3"] * (2 if turns else 0)) and plan.unbounded
    c = plan.pole_coefficients
    assert c.shape == (len(kinds), 3) and (c[:, :2] > 1e-3).all()
    for crossing, row in zip(plan.crossings, c, strict=False):
        # the residue r of tau ~ r / (t - t_s) from tau (t - t_s) at t_s +- 0.1..10 us (intercept of a
        # quadratic)
        d = np.logspace(-7, -5, 9)
        t = np.concatenate([crossing.time - d[::-1], crossing.time + d])
        tr = plan.motion.evaluate(t)
        tau = inverse_dynamics(PAPER_DESIGN, tr.x, tr.xd, tr.xdd, xddd=tr.xddd).tau
        fit = np.abs(
            [np.polyfit(t - crossing.time, tau[:, i] * (t - crossing.time), 2)[-1] for i in range(3)]
        )
        assert np.abs(fit - row).max() < 1e-6 * row.max(), (crossing.kind, fit, row)
        if crossing.kind == "five-bar":  # lam_3 = w_p,3 / a33 is regular there: tau_3 has no pole
            assert row[2] == 0.0 and fit[2] < 1e-12 * row.max()
    s = plan.summary()
    assert s.pole_coefficient_Nms == c.tolist()
    # an actuator with a pole has no peak (null in JSON); at the five-bar alone tau_3 keeps its grid peak
    assert [v == math.inf for v in s.peak_tau] == [True, True, bool(turns)]
    five = kinds.index("five-bar")
    assert (
        f"[{c[five, 0]:.3g}, {c[five, 1]:.3g}, 0] N m s at t_s = {plan.crossings[five].time:.4g} s"
        in torque_line(s)
    )


@pytest.mark.parametrize("kind", KINDS)
def test_a_trajectory_through_a_stop_needs_no_jerk(rng, kind):
    # every sample within +-4 ms of a stop that meets the condition is within SINGULAR_SINE; those near
    # it resolve without a jerk, and the one at the stop (its neighbours' accelerations equal: a jerk
    # of 0, not rounding) is at rest; before: no regular neighbours, a SingularityError
    design, x0 = singular_pose(rng, kind, PAPER_DESIGN if kind == "five-bar" else None)
    D = quartic_stop(x0, rest_direction(rng, design, x0, kind), 0.0)
    t = np.linspace(-4e-3, 4e-3, 17)
    M = at_times(D, t)
    with pytest.warns(SingularityWarning, match="1 sample.* estimated"):
        r = inverse_dynamics(design, *M[:3], time=t)
    assert r.singular.all() and r.crossable.all()
    assert np.array_equal(r.tau, inverse_dynamics(design, *M[:3], xddd=M[3]).tau)  # as with the exact jerk
    assert np.array_equal(r.tau[8], np.zeros(3)) and np.abs(r.tau).max() < 1e-3
