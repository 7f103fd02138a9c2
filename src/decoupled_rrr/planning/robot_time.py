"""A robot spec's shortest duration: :func:`~decoupled_rrr.planning.robot_time.plan_robot_time`.

The result is a :class:`~decoupled_rrr.planning.robot_result.RobotPlan`.

The spec's path (a fixed point with an angle, a segment or a polyline; :class:`.robot_spec.TaskPath`)
becomes the polyline of :func:`.time_optimal.plan_time_optimal` (for a 3-DOF robot the vertices
(x, y, phi) with phi = phi_start + phi_delta sigma at each vertex: the same path, phi linear in
sigma), planned within the spec's ``[limits]`` (the robot file's by default). Its law, s(t) exactly
quadratic in time on each interval of its grid (s_dd = A_i), is sigma(t) = sigma(s(t)), sigma(s)
linear on each segment of the polyline (whose vertices are grid nodes): a piecewise quadratic
:class:`~.laws.PhiLaw` with the grid's node times as knots. The plan is then sampled as every robot
plan is (uniform samples with every crossing and rest instant, the model's finite limit at each
crossing, :func:`.robot_laws.evaluate_plan`), its crossings recorded by :func:`.robot_result.plan_records`
(the residual t_s^T w recomputed from the law: an independent check of the planner's (T2)), and its
peaks are the larger of the planner's dense check and the samples' refined maxima.
"""

from __future__ import annotations

import dataclasses
import time as _time

import numpy as np

from ..errors import InputError
from .laws import PhiLaw
from .robot_laws import evaluate_plan, peaks, sample_times
from .robot_result import RobotPlan, plan_records, sampled_plan
from .robot_spec import RobotObjective, RobotPlanSpec, TaskPath
from .time_optimal import TimeOptimalPlan, plan_time_optimal

__all__ = ["polyline_of", "time_law", "plan_robot_time"]


def polyline_of(path: TaskPath) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (K, d), sigma at each vertex (K,)) of a spec's path; InputError for a circle."""
    if path.kind == "circle":
        raise InputError("path.kind = 'circle' is not planned for objective = 'time'; give a polyline")
    if path.kind == "fixed":
        sigma = np.array([0.0, 1.0])
    else:
        sigma = np.concatenate([[0.0], path.vertices(), [1.0]])
    return path.evaluate(sigma)[0], sigma


def time_law(plan: TimeOptimalPlan, sigma_nodes: np.ndarray, s_vertices: np.ndarray) -> PhiLaw:
    """sigma(t) of a time-optimal plan: on interval i, s = s_i + r_i tau + A_i tau^2 / 2 (r_i =
    sqrt(B_i), tau = t - t_i), and sigma = sigma_j + g_j (s - S_j) on segment j (g_j = its
    d sigma / ds, S_j its start, ``s_vertices``); returns the piecewise quadratic law, knots the
    node times (s)."""
    s, A, t = plan.nodes_s, plan.nodes_A, plan.nodes_t
    r = np.sqrt(np.maximum(plan.nodes_B[:-1], 0.0))
    j = np.clip(np.searchsorted(s_vertices, s[:-1], side="right") - 1, 0, len(s_vertices) - 2)
    g = np.diff(sigma_nodes)[j] / np.diff(s_vertices)[j]
    c0 = sigma_nodes[j] + g * (s[:-1] - s_vertices[j])
    from scipy.interpolate import PPoly

    return PhiLaw(PPoly(np.stack([0.5 * g * A, g * r, c0]), t), t)


def plan_robot_time(robot, spec: RobotPlanSpec) -> RobotPlan:
    """The shortest rest-to-rest plan of ``spec``'s path for ``robot`` (module docstring), as a
    :class:`RobotPlan` whose ``spec.duration`` is the duration found (s) and whose ``optimiser``
    reports the planner (``objective``, ``intervals``, ``passes``, ``margin``).

    Examples
    --------
    >>> import numpy as np
    >>> from pathlib import Path
    >>> from decoupled_rrr.robots import load_robot
    >>> from decoupled_rrr.planning.robot_spec import RobotPlanSpec, TaskPath
    >>> robot = load_robot(Path(__file__).parents[3] / "examples" / "robots" / "scherbot.toml")
    >>> path = TaskPath("polyline", np.array([[0.06, 0.08], [0.06, 0.02]]))
    >>> plan = plan_robot_time(robot, RobotPlanSpec(path=path, objective=RobotObjective.TIME, intervals=120))
    >>> plan.within_limits, len(plan.crossings), round(plan.spec.duration, 2)
    (True, 1, 0.44)
    """
    t0 = _time.perf_counter()
    path = spec.path
    if path.dof != robot.dof:
        raise InputError(
            f"the spec's task has {path.dof} coordinates but robot {robot.name!r} has {robot.dof}"
        )
    points, sigma_v = polyline_of(path)
    best = plan_time_optimal(
        robot,
        points,
        intervals=spec.intervals,
        effort_limit=spec.effort_limit,
        speed_limit=spec.speed_limit,
        samples=spec.samples,
        check_points=spec.check_points,
    )
    s_v = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    law = time_law(best, sigma_v, s_v)
    T = best.duration
    sig = np.interp([c.s for c in best.crossings], s_v, sigma_v)
    crossing_t = np.array([c.t for c in best.crossings])
    t = sample_times(
        T, spec.samples, np.concatenate([crossing_t, law.knots[np.isin(best.nodes_s, s_v[1:-1])]])
    )
    dyn, X = evaluate_plan(robot, path, law, t)
    peak, when = peaks(t, dyn.tau, lambda v: evaluate_plan(robot, path, law, v)[0].tau)
    peak = np.maximum(peak, best.tau_peak)
    timed = dataclasses.replace(spec, duration=T, objective=RobotObjective.TIME)
    records = plan_records(robot, path, law, t, dyn, sig, crossing_t)
    return sampled_plan(
        robot,
        timed,
        law,
        t,
        X,
        dyn,
        records,
        peak,
        when,
        best.effort_limit,
        t0,
        optimiser={
            "objective": "time",
            "intervals": len(best.nodes_A),
            "passes": best.passes,
            "margin": best.margin,
            "planner_within_limits": best.within_limits,
        },
        speed_peak=np.maximum(best.speed_peak, np.abs(dyn.qd_a).max(0)),
        speed_limit=best.speed_limit,
    )
