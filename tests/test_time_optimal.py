"""The time-optimal plan along a path through a Type 2 singularity (issue 23, objective = "time").

Oracles: the robot's own inverse dynamics (the path coefficients T1 against it at random states),
its finite limit at a singular instant (``robots.limits``, Taylor series in time: l'Hopital's limit
T3 against it), a dense re-evaluation of the continuous motion by the model, and an independent
direct collocation in time (CasADi + IPOPT, ``planning.collocation``) for the duration.
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from decoupled_rrr.errors import InputError, SingularityWarning
from decoupled_rrr.planning.time_optimal import (
    PolylinePath,
    path_dynamics,
    plan_time_optimal,
)
from decoupled_rrr.planning.time_tasks import read_time_tasks
from decoupled_rrr.robots import load_robot

ROOT = Path(__file__).resolve().parents[1]
TASKS = ROOT / "examples" / "scherbot_time.toml"


@pytest.fixture(scope="module")
def tasks():
    return read_time_tasks(TASKS)[1]


@pytest.fixture(scope="module")
def plans(scherbot, tasks):
    return {name: t.plan(scherbot) for name, t in tasks.items()}


def _law(plan, t):
    """s, s_d, s_dd of the plan's piecewise-quadratic law at times t, from its nodes."""
    i = np.clip(np.searchsorted(plan.nodes_t, t, side="right") - 1, 0, len(plan.nodes_A) - 1)
    dt = t - plan.nodes_t[i]
    r = np.sqrt(plan.nodes_B)
    return (
        plan.nodes_s[i] + r[i] * dt + 0.5 * plan.nodes_A[i] * dt**2,
        r[i] + plan.nodes_A[i] * dt,
        plan.nodes_A[i],
    )


def test_path_coefficients_give_the_models_efforts(scherbot):
    """(T1): tau = (N_A s_dd + N_B s_d^2 + N_C) / D + friction equals Robot.inverse_dynamics at
    random (s, s_d, s_dd) along a segment, away from its singularity."""
    rng = np.random.default_rng(23)
    path = PolylinePath([[0.05, 0.09], [0.07, 0.02]])
    s = rng.uniform(0, 0.045, 50)
    sd, sdd = rng.uniform(-0.5, 0.5, 50), rng.uniform(-5, 5, 50)
    pd = path_dynamics(scherbot, path, s)
    visc = np.array([j.viscous for j in scherbot.description.actuated])
    tau = (pd.N_A * sdd[:, None] + pd.N_B * (sd**2)[:, None] + pd.N_C) / pd.D[:, None] + visc * pd.q_as * sd[
        :, None
    ]
    x, x_s, _ = path.evaluate(s)
    ref = scherbot.inverse_dynamics(x, x_s * sd[:, None], x_s * sdd[:, None], fast=False).tau
    assert np.abs(pd.D).min() > 1e-3  # not vacuous: regular samples, the pole's factor D well away from 0
    np.testing.assert_allclose(tau, ref, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("name", ["within_2Nm", "within_1p4Nm"])
def test_the_crossing_is_made_with_the_models_finite_limit(scherbot, plans, name):
    """At the crossing the residual (T2) vanishes and the plan's l'Hopital limit (T3) is the model's
    limit in time (``robots.limits``, Taylor series) at that instant (constant s_dd: no jerk)."""
    plan = plans[name]
    (c,) = plan.crossings
    assert scherbot.singularities(c.x)["type2"] < 1e-9  # on the singularity
    x_s = np.diff(plan.x[[0, -1]], axis=0)[0] / np.linalg.norm(np.diff(plan.x[[0, -1]], axis=0))
    r = scherbot.inverse_dynamics(c.x, x_s * c.s_d, x_s * c.s_dd, xddd=np.zeros(2), fast=False)
    assert r.singular and r.crossable
    np.testing.assert_allclose(c.tau, r.tau, rtol=1e-6, atol=1e-7)
    assert abs(c.residual) < 1e-8
    assert c.s_d > 0.01  # not vacuous: crossed at speed


@pytest.mark.parametrize("name", ["within_2Nm", "within_1p4Nm"])
def test_efforts_within_the_limits_on_a_dense_time_grid(scherbot, plans, name):
    """The continuous motion, re-evaluated by the model on 20 000 instants (not the planner's check
    points), keeps |tau| within the limit; the plan's own uniform samples too; the limit is reached
    (time-optimal: some actuator saturates)."""
    plan = plans[name]
    t = np.linspace(0, plan.duration, 20_000)
    s, sd, sdd = _law(plan, t)
    path = PolylinePath(plan.x[[0, -1]])
    x, x_s, _ = path.evaluate(np.clip(s, 0, path.length))
    with warnings.catch_warnings():
        warnings.simplefilter("error", SingularityWarning)
        tau = scherbot.inverse_dynamics(x, x_s * sd[:, None], x_s * sdd[:, None], fast=False).tau
    limit = plan.effort_limit
    assert plan.within_limits
    assert (np.abs(tau) <= limit * (1 + 1e-9)).all()
    assert (np.abs(plan.tau) <= limit * (1 + 1e-9)).all()
    assert np.abs(tau).max() > 0.999 * limit.max()


def test_the_assembly_mode_changes_across_the_crossing(scherbot, plans):
    """Through the forward singularity: sin of the angle at P changes sign between the ends."""
    plan = plans["within_2Nm"]
    q = scherbot.inverse_geometry(plan.x[[0, -1]])
    sines = scherbot.model.mode_sines(q, ["P"])
    assert sines[0, 0] * sines[1, 0] < 0


def test_the_time_law_is_rest_to_rest_and_consistent(plans):
    """s(0) = 0, s(T) = L, at rest at both ends, s_d the derivative of s (finite differences), the
    nodes' times from B: t_(i+1) - t_i = 2 Delta / (sqrt B_i + sqrt B_(i+1))."""
    plan = plans["within_2Nm"]
    L = plan.nodes_s[-1]
    assert plan.s[0] == 0 and abs(plan.s[-1] - L) < 1e-12
    assert plan.s_d[0] == 0 and abs(plan.s_d[-1]) < 1e-9
    np.testing.assert_allclose(np.gradient(plan.s, plan.t)[1:-1], plan.s_d[1:-1], atol=2e-3 * plan.s_d.max())
    r = np.sqrt(plan.nodes_B)
    np.testing.assert_allclose(
        np.diff(plan.nodes_t), 2 * np.diff(plan.nodes_s) / (r[:-1] + r[1:]), rtol=1e-12
    )
    np.testing.assert_allclose(r[1:] ** 2 - r[:-1] ** 2, 2 * plan.nodes_A * np.diff(plan.nodes_s), atol=1e-12)


def test_a_finer_grid_is_not_slower(scherbot, tasks):
    """The discretised optimum decreases towards the continuous one as the grid is refined."""
    t = tasks["within_2Nm"]
    T = [plan_time_optimal(scherbot, t.points, intervals=n).duration for n in (100, 200, 400)]
    assert T[0] > T[1] > T[2]
    assert T[1] - T[2] < T[0] - T[1]


@pytest.mark.parametrize("name", ["within_2Nm", "within_1p4Nm"])
def test_no_longer_than_direct_collocation_plus_one_percent(scherbot, tasks, plans, name):
    """The issue's comparison: the plan's duration <= the collocation's (CasADi + IPOPT, 100 nodes)
    plus 1 %, and not shorter by more than 1 % either (the two solve the same problem)."""
    pytest.importorskip("casadi")
    from decoupled_rrr.planning.collocation import collocate_time_optimal

    t, plan = tasks[name], plans[name]
    col = collocate_time_optimal(scherbot, t.points, nodes=100, effort_limit=t.effort_limit)
    assert col.success, col.status
    assert plan.duration <= 1.01 * col.duration
    assert plan.duration >= 0.99 * col.duration
    assert (np.abs(col.tau) <= plan.effort_limit * (1 + 1e-6)).all()


def test_an_end_the_robot_cannot_hold_is_refused(scherbot):
    """Within 1.4 N m the robot cannot hold P at (0.065, 0.035) (static 1.47 N m): one line naming where."""
    with pytest.raises(InputError, match=r"none is left at s = .* x = \[0\.06"):
        plan_time_optimal(scherbot, [[0.055, 0.09], [0.065, 0.035]], intervals=100, effort_limit=1.4)


def test_bad_task_files_are_refused(tmp_path):
    f = tmp_path / "t.toml"
    f.write_text(
        f'robot = "{ROOT / "examples" / "robots" / "scherbot.toml"}"\n[tasks.a]\npath = [[0.06, 0.09]]\n'
    )
    with pytest.raises(InputError, match=r"tasks\.a\.path must be a list of at least 2"):
        read_time_tasks(f)
    f.write_text(
        f'robot = "{ROOT / "examples" / "robots" / "scherbot.toml"}"\n'
        "[tasks.a]\npath = [[0, 0.09], [0, 0.05]]\nlimit = 1\n"
    )
    with pytest.raises(InputError, match=r"unknown key tasks\.a\.limit"):
        read_time_tasks(f)
    f.write_text('robot = "nothere.toml"\n[tasks.a]\npath = [[0, 0.09], [0, 0.05]]\n')
    with pytest.raises(InputError, match="names no file"):
        read_time_tasks(f)


def test_the_collocation_names_its_missing_extra(scherbot, monkeypatch):
    from decoupled_rrr.planning import collocation

    monkeypatch.setitem(sys.modules, "casadi", None)
    with pytest.raises(InputError, match=r"needs casadi: pip install decoupled-rrr\[optimal\]"):
        collocation.collocate_time_optimal(scherbot, [[0.06, 0.09], [0.06, 0.035]])


def test_a_crossing_the_collocation_misses_between_its_nodes_is_refused(scherbot):
    """On (0.06, 0.08) to (0.07, 0.02) within 2 N m the collocation (limits at its nodes only) crosses
    the singularity between two nodes without the crossing condition (its torques have a pole there),
    and the time-optimal planner finds no admissible law: the window of crossing speeds where the
    finite limit is within 2 N m cannot be reached and left within the limits."""
    pytest.importorskip("casadi")
    from decoupled_rrr.planning.collocation import collocate_time_optimal
    from decoupled_rrr.planning.time_path import type2_crossings

    points = [[0.06, 0.08], [0.07, 0.02]]
    with pytest.raises(InputError, match=r"none is left at s = 0\.0396"):
        plan_time_optimal(scherbot, points, intervals=200)
    col = collocate_time_optimal(scherbot, points, nodes=80)
    assert col.success and (np.abs(col.tau) <= 2 + 1e-6).all()
    path = PolylinePath(points)
    (sk,) = type2_crossings(scherbot, path, working=None)
    j = int(np.searchsorted(col.s, sk))
    w = (sk - col.s[j - 1]) / (col.s[j] - col.s[j - 1])
    sd, sdd = ((1 - w) * v[j - 1] + w * v[j] for v in (col.s_d, col.s_dd))
    x, x_s, _ = path.evaluate([sk])
    residual = scherbot.crossing_residual(x, x_s * sd, x_s * sdd)[0]
    gravity = scherbot.crossing_residual(x, 0 * x_s, 0 * x_s)[0]
    assert abs(residual) > 0.5 * abs(gravity) > 0  # the crossing condition fails: a pole of tau


def test_a_speed_limit_holds_between_the_nodes_by_the_refit(scherbot):
    """With |qd| <= 3 rad/s on a coarse grid the nodes' limits let the speed overshoot between
    them; the refit tightens that limit until the model's joint rates on 20 000 instants hold it."""
    plan = plan_time_optimal(scherbot, [[0.05, 0.09], [0.07, 0.02]], intervals=20, speed_limit=3.0)
    assert plan.margin > 0  # not vacuous: the refit was needed
    assert plan.within_limits and plan.speed_peak.max() > 0.999 * 3.0
    t = np.linspace(0, plan.duration, 20_000)
    s, sd, sdd = _law(plan, t)
    path = PolylinePath(plan.x[[0, -1]])
    x, x_s, _ = path.evaluate(np.clip(s, 0, path.length))
    motion = scherbot.joint_motion(x, x_s * sd[:, None], x_s * sdd[:, None])
    qd_a = motion.qd[:, list(scherbot.model.tree.actuated)]
    assert np.abs(qd_a).max() <= 3.0 * (1 + 1e-9)


def test_a_polyline_stops_at_its_corner(scherbot):
    """A corner is a rest node (the direction of xd jumps there): B = 0 at it, the limits hold."""
    corner = [0.06, 0.085]
    plan = plan_time_optimal(scherbot, [[0.04, 0.09], corner, [0.06, 0.02]], intervals=200)
    k = int(np.argmin(np.abs(plan.nodes_s - np.hypot(0.02, 0.005))))
    assert plan.nodes_B[k] == 0 and 0 < plan.nodes_t[k] < plan.duration
    assert plan.within_limits and len(plan.crossings) == 1


def test_any_robot_from_its_file_a_3rrr_agrees_with_the_collocation():
    """The same planner on the symmetric 3-RRR (x, y, phi; m = 4 closure equations, horizontal),
    |tau| <= 5 N m, a regular path: its duration within 1 % of the collocation's (IPOPT stops on
    a vanishing search direction there, at the optimum to the digits compared)."""
    pytest.importorskip("casadi")
    from decoupled_rrr.planning.collocation import collocate_time_optimal

    robot = load_robot(ROOT / "examples" / "robots" / "symmetric_3rrr.toml")
    home = np.array(robot.description.home)
    points = [home, home + [0.05, 0.02, 0.2]]
    plan = plan_time_optimal(robot, points, intervals=200, effort_limit=5.0)
    col = collocate_time_optimal(robot, points, nodes=60, effort_limit=5.0)
    assert plan.within_limits and not plan.crossings
    assert abs(plan.duration / col.duration - 1) < 0.01
    assert (np.abs(col.tau) <= 5.0 * (1 + 1e-6)).all()


def test_limits_that_bound_nothing_are_refused(scherbot):
    with pytest.raises(InputError, match="no actuator an effort_limit or a speed_limit"):
        plan_time_optimal(scherbot, [[0.06, 0.09], [0.06, 0.035]], effort_limit=np.inf)
    with pytest.raises(InputError, match="must be > 0"):
        plan_time_optimal(scherbot, [[0.06, 0.09], [0.06, 0.035]], effort_limit=[1.4, 0.0])


def test_a_stop_on_the_singularity_is_refused(scherbot, plans):
    """A vertex on the singularity (the 2 N m task's crossing point) is a stop there: refused, named."""
    (c,) = plans["within_2Nm"].crossings
    with pytest.raises(InputError, match=r"path point 1 .* is on a Type 2 singularity"):
        plan_time_optimal(scherbot, [[0.05, 0.09], c.x, [0.07, 0.02]], intervals=100)
