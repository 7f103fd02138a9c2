"""The Scherbot's static-torque map (docs/robots.md, ``figures.static_torque``): the efforts at rest
against the virtual work of gravity (finite differences of the potential along the direct
geometry), the mirror symmetry, and the forward-singularity curve drawn where the model has it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from decoupled_rrr.figures.static_torque import draw_static_torque, static_torque_map
from decoupled_rrr.robots import load_robot

ROBOTS = Path(__file__).resolve().parents[1] / "examples" / "robots"


@pytest.fixture(scope="module")
def scherbot():
    return load_robot(ROBOTS / "scherbot.toml")


@pytest.fixture(scope="module")
def near_the_motors(scherbot):
    """The map between the motors, near P = (0.06, 0.04) m, on a 2.5 mm grid."""
    return static_torque_map(scherbot, np.linspace(0.02, 0.10, 33), np.linspace(0.0, 0.08, 33))


def _potential(robot, q_a, mode):
    q, _ = robot.direct_geometry(q_a, assembly=mode)
    kin = robot.model.kinematics(np.atleast_2d(q))
    return float(robot.model.potential_energy(kin)[0])


def test_static_torque_is_the_virtual_work_of_gravity(scherbot, near_the_motors, rng):
    """At rest tau_i = dV/dq_a,i (no friction at zero speed): central differences of V(q_a) through
    the DGM in the point's assembly mode, at random reachable points of the map."""
    m = near_the_motors
    ok = np.argwhere(np.isfinite(m.tau_max) & (np.abs(m.type2) > 0.2))
    h = 1e-6
    for iy, ix in ok[rng.choice(len(ok), 4, replace=False)]:
        P = np.array([m.x[ix], m.y[iy]])
        r = scherbot.inverse_dynamics(P, [0.0, 0.0], [0.0, 0.0])
        assert np.abs(r.tau).max() == pytest.approx(m.tau_max[iy, ix], rel=1e-12)
        sin_P = scherbot.model.mode_sines(scherbot.inverse_geometry(P)[None], ["P"])[0, 0]
        mode = "down" if sin_P < 0 else "up"
        grad = []
        for i in range(2):
            e = np.zeros(2)
            e[i] = h
            grad.append(
                (_potential(scherbot, r.q_a + e, mode) - _potential(scherbot, r.q_a - e, mode)) / (2 * h)
            )
        assert np.allclose(r.tau, grad, rtol=1e-6, atol=1e-8), (P, r.tau, grad)


def test_the_region_near_the_motors_and_the_home_pose(scherbot, near_the_motors):
    """Issue 22: a region between the motors near P = (0.06, 0.04) m holds within 1.4 N m; the
    forward singularity crosses x = 0.06 m there (at y = 0.0408 m, docs/robots.md); at home the
    motors hold 0.476 N m each (the file's comment), mirror images of each other."""
    m = near_the_motors
    X, Y = np.meshgrid(m.x, m.y)
    close = np.hypot(X - 0.06, Y - 0.04) < 0.005
    assert (m.tau_max[close] <= 1.4).sum() >= 5
    col = np.argmin(np.abs(m.x - 0.06))
    s = m.type2[:, col]
    flip = np.nonzero(np.sign(s[:-1]) != np.sign(s[1:]))[0]
    assert len(flip) == 1 and m.y[flip[0]] < 0.0408 < m.y[flip[0] + 1]
    far = np.isfinite(m.tau_max) & ~close
    assert (m.tau_max[far] > 2.0).any()  # not vacuous: most of the window is beyond the limit
    home = scherbot.inverse_dynamics([0.06, 0.08], [0.0, 0.0], [0.0, 0.0]).tau
    assert home[0] == pytest.approx(0.476, abs=5e-4) and home[1] == pytest.approx(-home[0], rel=1e-12)


def test_the_figure_draws_the_models_singularity_curve(scherbot, near_the_motors):
    fig = Figure()
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    draw_static_torque(ax, near_the_motors, limits=[1.4, 2.0])
    (curve,) = [c for c in ax.collections if c.get_gid() == "type2 curve"]
    xy = np.concatenate([p.vertices for p in curve.get_paths()])
    on = scherbot.singularities(xy)["type2"]
    assert np.abs(on).max() < 0.05  # every drawn vertex is on the curve (to the grid's interpolation)
    assert np.hypot(xy[:, 0] - 0.06, xy[:, 1] - 0.0408).min() < 1e-3
