"""The general model of every example robot: identities at seeded random states, finite differences,
singular poses, power balance, and the finite limit at a five-bar's singular crossing."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_robots_pinocchio import SPREAD, regular_states

from decoupled_rrr.errors import InputError
from decoupled_rrr.robots import load_robot

ROBOTS = Path(__file__).resolve().parents[1] / "examples" / "robots"
NAMES = sorted(SPREAD)


@pytest.fixture(scope="module")
def robots():
    return {name: load_robot(ROBOTS / f"{name}.toml") for name in NAMES}


def _assembly_name(robot, q):
    """The name of the assembly mode whose signs q has (None if none does)."""
    s = robot.model.mode_sines(q[None], [n for m in robot.description.assembly_modes for n, _ in m.signs])[0]
    signs = dict(
        zip([n for m in robot.description.assembly_modes for n, _ in m.signs], np.sign(s), strict=True)
    )
    for m in robot.description.assembly_modes:
        if all(signs[n] == v for n, v in m.signs):
            return m.name
    return None


@pytest.mark.parametrize("name", NAMES)
def test_inverse_then_direct_geometry_returns_the_pose(robots, name, rng):
    robot = robots[name]
    X, _, _ = regular_states(robot, rng, 20, spread=np.array(SPREAD[name]))
    q = robot.inverse_geometry(X)
    assert np.abs(robot.model.closures(q)).max() < 1e-12
    checked = 0
    for k in range(len(X)):
        mode = _assembly_name(robot, q[k])
        if mode is None:
            continue
        near = q[k] + rng.normal(0, 0.02, q[k].shape)  # the numeric DGM (no dyad in a 3-RRR) needs a seed
        q2, x2 = robot.direct_geometry(q[k, robot.model.tree.actuated], assembly=mode, near=near)
        dphi = x2 - X[k]
        if robot.dof == 3:
            dphi[2] = np.angle(np.exp(1j * dphi[2]))
        assert np.abs(dphi).max() < 1e-10
        checked += 1
    assert checked >= 5  # not vacuous


@pytest.mark.parametrize("name", NAMES)
def test_rates_and_matrices_identities(robots, name, rng):
    """K qd = [0; xd] and A t + B qd_a = 0 at random states; A, B stay finite (no division)."""
    robot = robots[name]
    X, Xd, Xdd = regular_states(robot, rng, 20, spread=np.array(SPREAD[name]))
    motion = robot.joint_motion(X, Xd, Xdd)
    kin = robot.model.kinematics(motion.q)
    m = robot.model.tree.m
    lhs = np.einsum("nij,nj->ni", kin.K, motion.qd)
    assert np.abs(lhs[:, :m]).max() < 1e-12 and np.allclose(lhs[:, m:], Xd, rtol=1e-12, atol=1e-13)
    A, B = robot.kinematic_matrices(X)
    qd_a = motion.qd[:, robot.model.tree.actuated]
    res = np.einsum("nij,nj->ni", A, Xd) + np.einsum("nij,nj->ni", B, qd_a)
    scale = np.abs(np.einsum("nij,nj->ni", B, qd_a)).max(-1)
    assert (np.abs(res).max(-1) / scale).max() < 1e-11


@pytest.mark.parametrize("name", NAMES)
def test_rates_against_finite_differences_of_the_inverse_geometry(robots, name, rng):
    """qd and qdd of Eq. 7 (K qd = [0; xd], K qdd = [0; xdd] - gamma) = central differences of the IGM."""
    robot = robots[name]
    X, _, _ = regular_states(robot, rng, 5, spread=np.array(SPREAD[name]))
    h = 1e-4
    for x0 in X:
        v, a = rng.normal(0, 1, robot.dof) * 0.2, rng.normal(0, 1, robot.dof) * 0.5
        path = lambda t, x0=x0, v=v, a=a: x0 + v * t + a * t * t / 2  # noqa: E731
        q = robot.inverse_geometry(np.stack([path(-h), path(0.0), path(h)]))
        q = np.unwrap(q, axis=0)
        motion = robot.joint_motion(x0, v, a)
        fd_qd = (q[2] - q[0]) / (2 * h)
        fd_qdd = (q[2] - 2 * q[1] + q[0]) / h**2
        assert np.allclose(motion.qd, fd_qd, rtol=1e-6, atol=1e-7)
        assert np.allclose(motion.qdd, fd_qdd, rtol=1e-4, atol=1e-4)


@pytest.mark.parametrize("name", NAMES)
def test_power_balance(robots, name, rng):
    """tau . qd_a = dT/dt + dV/dt + friction power along a smooth motion (T from each body's own
    velocity, V from its height; dE/dt by the fourth-order central difference)."""
    robot = robots[name]
    X, _, _ = regular_states(robot, rng, 3, spread=0.5 * np.array(SPREAD[name]))
    model = robot.model
    h = 1e-3
    for x0 in X:
        c = rng.normal(0, 1, (3, robot.dof)) * np.array([0.1, 0.3, 1.0])[:, None]
        c[:, 2:] *= 10.0

        def motion(t, x0=x0, c=c):
            x = x0 + c[0] * t + c[1] * t**2 + c[2] * t**3
            return x, c[0] + 2 * c[1] * t + 3 * c[2] * t**2, 2 * c[1] + 6 * c[2] * t

        def energy(t):
            x, xd, xdd = motion(t)
            jm = robot.joint_motion(x, xd, xdd)
            kin = model.kinematics(jm.q[None])
            return model.kinetic_energy(kin, jm.qd[None])[0] + model.potential_energy(kin)[0]

        x, xd, xdd = motion(0.0)
        r = robot.inverse_dynamics(x, xd, xdd, fast=False)
        acts = robot.description.actuated
        friction = sum(j.viscous * w * w + j.coulomb * abs(w) for j, w in zip(acts, r.qd_a, strict=True))
        dE = (8 * (energy(h) - energy(-h)) - (energy(2 * h) - energy(-2 * h))) / (12 * h)
        power = float(r.tau @ r.qd_a)
        assert power == pytest.approx(dE + friction, rel=1e-6, abs=1e-8)
        assert abs(power) > 1e-3  # not vacuous


def _fivebar_singular_pose(robot):
    """A P on the Scherbot's forward singularity (sin at P = 0), by bisection along x = 0.06 m."""
    lo, hi = 0.08, 0.2

    def s(y):
        return robot.model.mode_sines(robot.inverse_geometry([0.06, y])[None], ["P"])[0, 0]

    assert s(lo) * s(hi) < 0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if s(mid) * s(lo) > 0 else (lo, mid)
        if hi - lo < 1e-17:
            break
    return np.array([0.06, 0.5 * (lo + hi)])


def test_kernel_of_A_at_singular_poses(robots):
    """A t_s = 0 where det Phi_p = 0: the five-bar's forward singularity, the paper's leg 3 and five-bar."""
    from decoupled_rrr.design import PAPER_DESIGN
    from decoupled_rrr.singularities import orientation_singularities

    five = robots["scherbot"]
    x = _fivebar_singular_pose(five)
    s = five.singularities(x)
    A, _ = five.kinematic_matrices(x)
    assert s["type2"] < 1e-9
    assert np.abs(A @ s["t_s"]).max() / (np.abs(A).max() * np.abs(s["t_s"]).max()) < 1e-9
    assert s["loops"].tolist() == [True]
    path = x + np.linspace(-0.02, 0.02, 41)[:, None] * np.array([0.3, 1.0])  # through the singularity
    t_s = five.singularities(path)["t_s"]
    assert (np.einsum("ni,ni->n", t_s[1:], t_s[:-1]) > 0).all()  # its sign kept along the motion
    paper = robots["decoupled_3rrr"]
    phi = orientation_singularities(PAPER_DESIGN, (-0.1, 0.45)).phi[0]
    x = np.array([-0.1, 0.45, phi])
    s = paper.singularities(x)
    A, _ = paper.kinematic_matrices(x)
    assert s["type2"] < 1e-9 and np.abs(A @ s["t_s"]).max() / np.abs(A).max() < 1e-9
    assert s["loops"].tolist() == [False, True]  # leg 3's loop (B3), not the five-bar's (C)
    assert np.allclose(s["t_s"][:2], 0, atol=1e-9)  # the platform turns about C: t_s = (0, 0, 1) up to scale


def test_type1_leg_concerned():
    """P at the full reach of leg 1 (q21 = 0): K is singular and the leg concerned is q11's."""
    robot = load_robot(ROBOTS / "scherbot.toml")
    a = np.radians(80.0)
    x = 0.35 * np.array([np.cos(a), np.sin(a)])
    s = robot.singularities(x)
    assert s["type1"] < 1e-6 and s["legs"].tolist() == [True, False]
    _, B = robot.kinematic_matrices(x)
    assert abs(np.linalg.det(B)) < 1e-12


def test_fivebar_crossing_limit_is_the_two_sided_limit():
    """On the Scherbot's forward singularity, with the crossing acceleration (residual 0, gravity on),
    tau at the instant (the jets' limit) is the limit of tau at t -> 0 from both sides."""
    robot = load_robot(ROBOTS / "scherbot.toml")
    x0 = _fivebar_singular_pose(robot)
    xd = np.array([0.05, 0.12])
    base, step = np.array([0.3, -0.2]), np.array([0.0, 1.0])
    r0 = robot.crossing_residual(x0, xd, base)
    r1 = robot.crossing_residual(x0, xd, base + step)
    xdd = base - r0 / (r1 - r0) * step  # the residual is affine in the acceleration at the singular pose
    xddd = np.array([0.4, 0.7])
    limit = robot.inverse_dynamics(x0, xd, xdd, xddd=xddd)
    assert limit.singular and limit.crossable and abs(limit.residual) < 1e-10

    def tau(t):
        x = x0 + xd * t + xdd * t * t / 2 + xddd * t**3 / 6
        return robot.inverse_dynamics(x, xd + xdd * t + xddd * t * t / 2, xdd + xddd * t).tau

    h = 1e-4
    both = 0.5 * (tau(h) + tau(-h))  # the mean of the two sides: O(h^2) from the limit
    assert np.allclose(limit.tau, both, rtol=1e-5, atol=1e-7)
    assert np.abs(tau(h) - tau(-h)).max() > 1e-6  # the sides differ: not a trivially smooth point
    assert np.abs(limit.tau).max() > 0.1  # gravity loads it
    # without the condition the torque is unbounded there
    with pytest.warns(UserWarning, match="infinite"):
        bad = robot.inverse_dynamics(x0, xd, xdd + step, xddd=xddd)
    assert not bad.crossable and np.isinf(bad.tau).all()


@pytest.mark.parametrize("name", NAMES)
def test_every_working_mode_assembles_in_its_signs_and_back(robots, name, rng):
    """IGM in each of the file's working modes near home: Phi = 0, f(q) = x, the mode's signs at its
    joints, and the DGM in the assembly mode q is in gives back x where the file names that mode."""
    robot = robots[name]
    d = robot.description
    scale = np.array([0.01, 0.01, 0.05][: robot.dof])
    X = np.array(d.home) + rng.normal(0, 1, (6, robot.dof)) * scale
    seen, back = set(), 0
    for mode in d.working_modes:
        q = robot.inverse_geometry(X, working=mode.name)
        assert np.abs(robot.model.closures(q)).max() < 1e-12
        assert np.allclose(robot.model.task(q), X, rtol=0, atol=1e-12)
        joints = [n for n, _ in mode.signs]
        signs = np.array([s for _, s in mode.signs])
        assert (np.sign(robot.model.mode_sines(q, joints)) == signs).all(), mode.name
        seen.add(tuple(np.round(q[0], 9)))
        named = [k for k in range(len(X)) if _assembly_name(robot, q[k]) is not None]
        if not named:  # the symmetric 3-RRR's one assembly mode is the default working mode's
            continue
        k = named[0]
        qa = q[k, robot.model.tree.actuated]
        _, x2 = robot.direct_geometry(qa, assembly=_assembly_name(robot, q[k]), near=q[k])
        dx = x2 - X[k]
        if robot.dof == 3:
            dx[2] = np.angle(np.exp(1j * dx[2]))
        assert np.abs(dx).max() < 1e-10, mode.name
        back += 1
    assert len(seen) == len(d.working_modes) >= 2  # not vacuous: each mode is another branch
    assert back >= 1


def test_a_3rrr_keeps_its_assembly_mode_where_its_platform_sines_pass_zero(robots):
    """The symmetric 3-RRR's assembly mode is the sign of det Phi_p: a 0.8 rad turn about home is
    regular (Type 2 ratio > 0.4) but the sine at a platform joint passes 0 on it; the DGM in the
    default mode gives the motion back, unseeded (with the sines as its mode it refused sample 41:
    "converged to another mode"). Across its Type 2 singularity (a turn the other way) det Phi_p
    changes sign and the mode names the side."""
    robot = robots["symmetric_3rrr"]
    home = np.array(robot.description.home)
    X = home + np.linspace(0.0, 1.0, 60)[:, None] * np.array([0.0, 0.0, -0.8])
    q = robot.inverse_geometry(X)
    assert robot.singularities(X)["type2"].min() > 0.4
    sines = robot.model.mode_sines(q, ["q31", "B2", "B3"])
    assert (np.sign(sines[1:]) != np.sign(sines[:-1])).any()  # not vacuous: a platform sine changes sign
    _, x2 = robot.direct_geometry(q[:, robot.model.tree.actuated])
    assert np.abs(x2 - X).max() < 1e-10
    across = home + np.linspace(0.0, 1.0, 60)[:, None] * np.array([0.0, 0.0, 0.8])
    q = robot.inverse_geometry(across)
    det = robot.model.mode_sines(q, ["det_Phi_p"])[:, 0]
    assert det[0] > 0 > det[-1]  # the turn crosses a Type 2 singularity
    assert [_assembly_name(robot, q[k]) for k in (0, -1)] == ["home", "other_side"]
    _, x2 = robot.direct_geometry(q[-1, robot.model.tree.actuated], assembly="other_side", near=q[-1])
    assert np.abs(x2 - across[-1]).max() < 1e-10
    with pytest.raises(
        InputError, match=r"det Phi_p \(its Hadamard ratio\) is -0\.0\d+, the mode asks for \+1"
    ):
        robot.direct_geometry(q[-1, robot.model.tree.actuated], near=q[-1])


def test_a_3rrr_direct_geometry_along_a_motion_far_from_home_keeps_its_mode(robots):
    """The DGM of a 3-RRR (Newton: no dyad) along a regular motion that turns the platform 1.3 rad:
    Newton from the home seed finds no assembly at the far samples, so each of those starts from
    its neighbour's solution (continuation); the motion comes back, its angles in (-pi, pi]."""
    robot = robots["symmetric_3rrr"]
    X = np.array(robot.description.home) + np.linspace(0.0, 1.0, 40)[:, None] * np.array(
        [0.019, 0.061, -1.319]
    )
    q = robot.inverse_geometry(X)
    assert robot.singularities(X)["type2"].min() > 0.3  # regular all along
    qa = q[:, robot.model.tree.actuated]
    with pytest.raises(InputError, match="sample 3[0-9]: the direct geometry found no assembly"):
        robot.direct_geometry(
            qa, near=np.broadcast_to(robot.model.home_q, q.shape)
        )  # home seeds every sample
    q2, x2 = robot.direct_geometry(qa)
    dx = x2 - X
    dx[:, 2] = np.angle(np.exp(1j * dx[:, 2]))
    assert np.abs(dx).max() < 1e-10
    revolute = robot.model.tree.revolute
    assert np.abs(q2[:, revolute]).max() <= np.pi
