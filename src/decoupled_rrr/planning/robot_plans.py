"""Plans for any robot from a file: a path x(sigma) with a time law sigma(t) through its Type 2 crossings.

The task path x(sigma), sigma in [0, 1] (:class:`.robot_spec.TaskPath`), is travelled with a
time law sigma(t), piecewise 7th-degree polynomial as Eq. (9) (:meth:`.laws.PhiLaw.hermite`, the
planning package's closed-form Hermite pieces), with knots at

* t = 0 and T: rest, sigma = 0 and 1 (zero speed, acceleration and jerk);
* each inner vertex of a polyline: rest at that vertex;
* each Type 2 crossing sigma_k of the path: det Phi_p(q(x(sigma))) changes sign there (found by
  bracketing on a grid of sigma and the Illinois method on the model, :mod:`.robot_crossings`).

sigma is continuous up to the jerk. At a crossing the crossing condition t_s^T w = v_p^T Q_p = 0
(Eqs. 5-6, gravity included) is imposed. With xd = x' sd, xdd = x'' sd^2 + x' sdd (x' = dx/dsigma)
and Q = M qdd + h - g, the residual is exactly r = g_k + a_k sd^2 + c_k sdd: g_k (gravity), a_k
and c_k are found once per crossing from three evaluations of the model, and

    sdd_k = -(g_k + a_k sd_k^2) / c_k,

refused (naming the crossing) where c_k vanishes. The jerk there is 0. Methods:

* ``polynomial`` (Case 1, Eq. 8): rest-to-rest septic laws between the rests, no crossing condition:
  the effort is unbounded at a crossing;
* ``crossing`` (Case 2): the knots equally spaced in time, t_j = T j / (J + 1) for the J inner knots
  (rests and crossings in path order), and at crossing k the stated rule
  sd_k = rate * (sigma_k - sigma_(k-1)), sigma_(k-1) that of the knot before (the paper's rule:
  phid = rate times the angle of the segment that ends there);
* ``optimal``: the knot instants and the crossings' rates chosen by scipy's Powell method for the
  smallest peak |effort| (the p-norm surrogate, p = ``spec.norm``, 8 as :func:`.optimise.effort`,
  on :data:`.optimise.GRID` midpoints of every segment), with the parametrisation and penalties of
  :mod:`.optimise` (:func:`.robot_laws.optimise_knots`); the ``crossing`` plan kept if valid and lower.

Efforts at a crossing instant are the model's finite limit (``Robot.inverse_dynamics`` with the jerk);
peaks are of the continuous motion (:func:`.robot_laws.peaks`). For the paper's robot from its file
this reproduces ``plan_motion``'s Case 1, Case 2 and optimal plans to 1e-10 (tests/test_robot_plans.py).

With ``[angle] law = "own"`` the angle of a 3-DOF task follows its own law and the task point the
path's (:mod:`.robot_two_laws`, methods ``polynomial`` and ``crossing``): each crossing's condition
on the law it reads most. The paper's robot moving C through its five-bar's singularity while phi
turns then gives ``plan_motion``'s plans of ``examples/fivebar_crossing.toml`` (Case 1 and crossing)
and ``fivebar_crossing_fast.toml`` to 1e-10.
"""

from __future__ import annotations

import time as _time
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError, SingularityError
from .laws import PhiLaw
from .robot_crossings import crossing_coefficients, path_crossings
from .robot_laws import (
    check_crossing_speeds,
    crossing_times,
    effort_limits,
    evaluate_plan,
    inner_knots,
    law_data,
    optimise_knots,
    peaks,
    sample_times,
)
from .robot_result import LIMIT_TOLERANCE, RobotCrossing, RobotPlan, plan_records, sampled_plan
from .robot_spec import RobotMethod, RobotObjective, RobotPlanSpec
from .robot_summary import SUMMARY_UNITS
from .robot_time import plan_robot_time
from .robot_two_laws import plan_two_laws

if TYPE_CHECKING:
    from ..robots.robot import RobotDynamics

__all__ = [
    "RobotCrossing",
    "RobotPlan",
    "plan_robot",
    "plan_records",
    "sampled_plan",
    "SUMMARY_UNITS",
    "LIMIT_TOLERANCE",
]
"""``RobotCrossing``, ``RobotPlan``, ``plan_records``, ``sampled_plan`` and ``LIMIT_TOLERANCE``
live in :mod:`decoupled_rrr.planning.robot_result` (the result, which every planner builds) and
``SUMMARY_UNITS`` in :mod:`decoupled_rrr.planning.robot_summary`; named here too for callers."""


def plan_robot(robot, spec: RobotPlanSpec) -> RobotPlan:
    """Plan the spec's rest-to-rest task for ``robot`` (a :class:`~decoupled_rrr.robots.Robot`).

    Raises :class:`UnreachableError` or :class:`SingularityError` saying where if the path leaves the
    workspace, meets a Type 1 singularity, rests on a Type 2 one, or a crossing's condition cannot
    be imposed; the crossing and optimal methods never return an unbounded plan.

    Examples
    --------
    >>> from pathlib import Path
    >>> from decoupled_rrr.robots import load_robot
    >>> from decoupled_rrr.planning.robot_spec import load_robot_spec
    >>> root = Path(__file__).parents[3] / "examples"
    >>> robot = load_robot(root / "robots" / "scherbot.toml")
    >>> plan = plan_robot(robot, load_robot_spec(root / "scherbot_crossing.toml", robot.dof))
    >>> len(plan.crossings), plan.crossings[0].loops, plan.within_limits
    (1, ('P',), True)
    """
    t0 = _time.perf_counter()
    path = spec.path
    if spec.objective is RobotObjective.TIME:  # the shortest duration (planning.robot_time)
        return plan_robot_time(robot, spec)
    if (
        path.own_angle_law or spec.crossing_rule == "today"
    ) and path.dof == robot.dof:  # robot_two_laws' rules
        return plan_two_laws(robot, spec)
    if path.dof != robot.dof:
        raise InputError(
            f"the spec's task has {path.dof} coordinates but robot {robot.name!r} has {robot.dof} "
            f"({', '.join(robot.task_names)}): " + ("add" if robot.dof == 3 else "remove") + " [angle]"
        )
    sig = path_crossings(robot, path)
    kn = inner_knots(path, sig)
    J, n = len(kn.sigma), kn.n_crossings
    T = spec.duration
    limit = effort_limits(robot, spec)
    info: dict = {}
    if spec.method is RobotMethod.POLYNOMIAL:
        rests = path.vertices()
        knots = T * np.arange(len(rests) + 2) / (len(rests) + 1)
        data = np.zeros((len(rests) + 2, 4))
        data[:, 0] = np.concatenate([[0.0], rests, [1.0]])
        law = PhiLaw.hermite(knots, data)
        crossing_t = crossing_times(law, sig)
        coef = None
    else:
        coef = crossing_coefficients(robot, path, sig) if n else np.zeros((3, 0))
        times = T * np.arange(1, J + 1) / (J + 1)
        rates = np.full(n, spec.crossing_rate)
        candidates = [(times, rates)]
        if spec.method is RobotMethod.OPTIMAL and J:
            t_opt, r_opt, info = optimise_knots(robot, spec, kn, coef, times, rates, limit)
            candidates.insert(0, (t_opt, r_opt))
        best, error = None, None
        for which, (times, rates) in enumerate(
            candidates
        ):  # optimal: the optimiser's, unless the rule's is better
            knots, data = law_data(kn, coef, times, rates, T)
            law = PhiLaw.hermite(knots, data)
            try:
                if which == len(candidates) - 1:  # the stated rule's rates
                    check_crossing_speeds(robot, spec, kn, knots, data)
                _check_law(robot, path, law, kn, sig, T, spec.samples)
            except SingularityError as exc:
                error = error or exc
                continue
            made = (law, knots[1:-1][kn.crossing], *_sampled(robot, spec, law, knots[1:-1][kn.crossing]))
            # the largest peak relative to its limit (or in N m where there is none)
            score = float(np.max(made[-2] / np.where(np.isfinite(limit), limit, 1.0)))
            if best is None or score < best[0]:
                best = (score, made, which)
        if best is None:
            assert error is not None  # there is a candidate, so every one failed: the first's error
            raise error
        law, crossing_t, t, dyn, X, peak, when = best[1]
        if len(candidates) > 1:
            info["kept"] = "optimiser" if best[2] == 0 else "crossing rule (its peak is lower)"
    if spec.method is RobotMethod.POLYNOMIAL:
        t, dyn, X, peak, when = _sampled(robot, spec, law, crossing_t)
    records = plan_records(robot, path, law, t, dyn, sig, crossing_t)
    return sampled_plan(robot, spec, law, t, X, dyn, records, peak, when, limit, t0, optimiser=info)


def _sampled(
    robot, spec: RobotPlanSpec, law: PhiLaw, crossing_t
) -> tuple[np.ndarray, RobotDynamics, np.ndarray, np.ndarray, np.ndarray]:
    """(t, dyn, X, peak, when) of a law: the samples (uniform, with every crossing instant and every
    rest at a polyline vertex), their efforts, the task motion, the continuous motion's peaks."""
    path, T = spec.path, spec.duration
    t = sample_times(T, spec.samples, np.concatenate([crossing_t, law.knots[1:-1]]))
    dyn, X = evaluate_plan(robot, path, law, t)
    if spec.method is not RobotMethod.POLYNOMIAL and not np.all(np.isfinite(dyn.tau)):
        k = int(np.argmax(~np.isfinite(dyn.tau).all(-1)))
        raise SingularityError(
            f"the {spec.method.value} plan of robot {robot.name!r} is unbounded at t = {t[k]:.6g} s: "
            "the model's limit there is not finite"
        )
    peak, when = peaks(t, dyn.tau, lambda v: evaluate_plan(robot, path, law, v)[0].tau)
    return t, dyn, X, peak, when


def _check_law(robot, path, law, kn, sig, T, samples) -> None:
    """sigma(t) increases (the path is travelled forwards) and stays in [0, 1]: refuse a law that
    runs backwards, naming the segment."""
    t = np.linspace(0.0, T, max(4 * samples, 4001))
    sd = law.poly(t, 1)
    s = law.poly(t)
    bad = (sd < -1e-12) | (s < -1e-12) | (s > 1 + 1e-12)
    if bad.any():
        k = int(np.argmax(bad))
        seg = int(np.searchsorted(law.knots, t[k], side="right"))
        raise SingularityError(
            f"the crossing law of robot {robot.name!r} runs backwards along the path near t = {t[k]:.6g} s "
            f"(segment {seg} of {len(law.knots) - 1}): the crossing condition's acceleration is too large "
            'for the stated crossing speed; try method = "optimal" or another [crossing] rate'
        )
