"""The paper's robot through the general model equals its hand-derived kernels (its fast path).

Random seeded designs written as robot files (``robot_from_design``), random regular motions, and
singular instants of both kinds (leg 3's orientation singularity and the five-bar's), with the
crossing condition met: the general model (spanning tree, Q, Cramer's rule on jets at the instant)
and ``dynamics.inverse_dynamics`` (Eqs. 3-6 by hand) agree to 1e-10 relative.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_design, random_poses

from decoupled_rrr.dynamics import crossing_acceleration, inverse_dynamics, type2_acceleration
from decoupled_rrr.geometry import inverse_geometry
from decoupled_rrr.robots import Robot, robot_from_design
from decoupled_rrr.singularities import orientation_singularities, singularity_indicators

RTOL = 1e-10
N_DESIGNS = 8


def _rel(a, b):
    return float((np.abs(a - b).max(-1) / np.abs(b).max(-1)).max())


@pytest.fixture(scope="module")
def designs():
    rng = np.random.default_rng(20120622)
    return [random_design(rng) for _ in range(N_DESIGNS)]


def test_robot_of_a_design_runs_the_fast_path(designs):
    for d in designs:
        robot = Robot(robot_from_design(d))
        assert robot.fast_path is not None
        for name in ("R", "L1", "L2", "xO2", "m1", "I1", "r1", "r2", "mp", "Ip", "rp", "working"):
            assert np.allclose(getattr(robot.design, name), getattr(d, name), rtol=1e-14, atol=0), name


def test_general_model_equals_the_fast_path_on_random_designs(designs, rng):
    worst = 0.0
    for d in designs:
        robot = Robot(robot_from_design(d))
        X = random_poses(rng, d, 15)
        Xd = np.column_stack([rng.normal(0, 0.3, (len(X), 2)), rng.normal(0, 3.0, len(X))])
        Xdd = np.column_stack([rng.normal(0, 2.0, (len(X), 2)), rng.normal(0, 20.0, len(X))])
        general = robot.inverse_dynamics(X, Xd, Xdd, fast=False)
        fast = robot.inverse_dynamics(X, Xd, Xdd)
        worst = max(worst, _rel(general.tau, fast.tau))
        j = inverse_geometry(d, X)
        tree = robot.model.tree
        assert np.allclose(general.q_a, j.q, rtol=0, atol=1e-12)
        distal = [tree.coordinates.index(f"q2{i}") for i in (1, 2, 3)]
        absolute = np.angle(np.exp(1j * (general.q[:, distal] + j.q - j.q2)))  # q2_i = q1i + (q2_i - q1i)
        assert np.abs(absolute).max() < 1e-12
        assert np.allclose(general.qd_a, fast.qd_a, rtol=1e-11, atol=1e-12)
    assert worst < RTOL, worst


def _fivebar_sine(d, C):
    """sin of the angle from A1 C to A2 C (legs 1 and 2 only; NaN where they do not reach C)."""
    C = np.atleast_2d(C)
    X = np.column_stack([C, np.zeros(len(C))])
    j = inverse_geometry(d, X, mask=True)
    u, v = C - j.A[:, 0], C - j.A[:, 1]
    return (u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]) / (d.L2[0] * d.L2[1])


def _fivebar_instant(d, rng):
    """A pose on the five-bar's singularity (A1, C, A2 aligned) of design d, by bisection on its sine
    along a vertical line through C, with phi where leg 3 is regular; None if there is none."""
    cx = 0.5 * d.xO2
    ys = np.linspace(-0.8, 0.8, 800)
    s = _fivebar_sine(d, np.column_stack([np.full_like(ys, cx), ys]))
    change = np.nonzero(np.isfinite(s[:-1]) & np.isfinite(s[1:]) & (np.sign(s[:-1]) != np.sign(s[1:])))[0]
    if not len(change):
        return None
    lo, hi = ys[change[0]], ys[change[0] + 1]
    f = lambda y: _fivebar_sine(d, [cx, y])[0]  # noqa: E731
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if np.sign(f(mid)) == np.sign(f(lo)) else (lo, mid)
    x = np.array([cx, 0.5 * (lo + hi), 0.0])
    for phi in rng.uniform(-np.pi, np.pi, 50):
        x[2] = phi
        if inverse_geometry(d, x, mask=True).reachable.all():
            s = singularity_indicators(d, x)
            if abs(s.orientation) > 0.1 and np.abs(s.type1).min() > 0.1:
                return x
    return None


def test_general_model_equals_the_fast_path_at_singular_instants(designs, rng):
    """The finite limit at crossing instants of leg 3 and of the five-bar, condition met (Eq. 5)."""
    cases = {"leg 3": 0, "five-bar": 0}
    worst = 0.0
    for d in designs:
        robot = Robot(robot_from_design(d))
        rows = []
        for C in random_poses(rng, d, 3)[:, :2]:
            for phi in orientation_singularities(d, C).phi:
                x = np.array([C[0], C[1], phi])
                if np.abs(singularity_indicators(d, x).type1).min() < 0.1:
                    continue
                xd = np.array([*rng.normal(0, 0.1, 2), rng.normal(0, 2.0)])
                xdd = np.array([*rng.normal(0, 1.0, 2), 0.0])
                xdd[2] = crossing_acceleration(d, x, xd, xdd)
                rows.append(("leg 3", x, xd, xdd))
        x = _fivebar_instant(d, rng)
        if x is not None:
            xd = np.array([*rng.normal(0, 0.1, 2), rng.normal(0, 2.0)])
            xdd = np.array([*rng.normal(0, 1.0, 2), rng.normal(0, 5.0)])
            xdd += type2_acceleration(d, x, xd, xdd, [0.0, 1.0, 0.0], kind="five-bar") * np.array([0, 1.0, 0])
            rows.append(("five-bar", x, xd, xdd))
        for kind, x, xd, xdd in rows:
            xddd = np.array([*rng.normal(0, 1.0, 2), rng.normal(0, 10.0)])
            fast = inverse_dynamics(d, x, xd, xdd, xddd=xddd)
            general = robot.inverse_dynamics(x, xd, xdd, xddd=xddd, fast=False)
            assert fast.singular and general.singular and general.crossable, kind
            worst = max(worst, _rel(general.tau[None], fast.tau[None]))
            cases[kind] += 1
    assert cases["leg 3"] >= 8 and cases["five-bar"] >= 3, cases  # not vacuous
    assert worst < RTOL, worst


@pytest.mark.parametrize("kind", ["leg 3", "five-bar"])
def test_general_model_equals_the_fast_path_at_a_stop_on_the_singularity(rng, kind):
    """A motion that stops on the singularity (xd = 0, both conditions met): the limit needs the
    snap, and the general model's (jets to order 4) equals the fast path's; with the jerk only,
    both say more derivatives are needed (not finite)."""
    from test_type2_limits import singular_motion, singular_pose

    design, x0 = singular_pose(rng, kind, None)
    D = singular_motion(rng, design, x0, kind, stop=True, conditions=2)
    assert np.abs(D[1]).max() == 0.0  # at rest on the singularity
    robot = Robot(robot_from_design(design))
    fast = inverse_dynamics(design, *D[:3], xddd=D[3], xdddd=D[4])
    general = robot.inverse_dynamics(*D[:3], xddd=D[3], xdddd=D[4], fast=False)
    assert general.singular and general.crossable and np.isfinite(general.tau).all()
    assert _rel(general.tau[None], fast.tau[None]) < RTOL
    assert np.abs(fast.tau).max() > 1e-3  # not vacuous: a loaded instant
    with pytest.warns(UserWarning):
        short = robot.inverse_dynamics(*D[:3], xddd=D[3], fast=False)
    assert not np.isfinite(short.tau).all()
