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
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError, SingularityError
from .laws import PhiLaw
from .robot_crossings import (
    assembly_modes,
    crossing_coefficients,
    path_crossings,
    residual_terms,
    signed_type2,
)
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
    sigma_derivatives,
    task_motion,
)
from .robot_spec import RobotMethod, RobotObjective, RobotPlanSpec
from .robot_summary import SUMMARY_UNITS, RobotPlanSummary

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


LIMIT_TOLERANCE = 1e-9
"""Relative: a peak within ``limit * (1 + LIMIT_TOLERANCE)`` holds its limit (the time-optimal
planner's LPs round at about 1e-13 relative on a limit they hold as an equality)."""


# --- results ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RobotCrossing:
    """One Type 2 crossing of a plan.

    Attributes
    ----------
    time : float
        s.
    sigma : float
        Path parameter there.
    x : ndarray, shape (d,)
        Task pose (m, rad).
    loops : tuple of str
        The loop(s) concerned (the robot file's loop-closing joints).
    t_s : ndarray, shape (d,)
        The twist spanning ker A (m/s, rad/s per unit).
    speed : float
        sigma_d there (1/s).
    residual : float
        t_s^T w (N m) at the planned acceleration; ``relative_residual`` over |Q_p|.
    tau : ndarray, shape (d,)
        The finite limit of the efforts there (N m or N).
    assembly_before, assembly_after : str
        The robot file's assembly mode just before and just after (:func:`assembly_modes`).
    det_sign_before, det_sign_after : int
        The sign of det Phi_p just before and after: the branch of the direct geometry (it changes
        at every crossing, also where no named mode's sines change sign).
    law : str
        The time law whose acceleration meets the condition: ``"path"`` (the one sigma), or with
        ``[angle] law = "own"`` ``"point"`` or ``"angle"`` (:mod:`.robot_two_laws`; ``"none"`` for its
        ``polynomial`` plans, where no condition is imposed); ``sigma`` and ``speed`` are that law's.
    """

    time: float
    sigma: float
    x: np.ndarray
    loops: tuple
    t_s: np.ndarray
    speed: float
    residual: float
    relative_residual: float
    tau: np.ndarray
    assembly_before: str = ""
    assembly_after: str = ""
    det_sign_before: int = 0
    det_sign_after: int = 0
    law: str = "path"

    @property
    def kind(self) -> str:
        """``"loop A+B"`` naming the loops that lose rank, or ``"Type 2"`` when none is named."""
        return "loop " + "+".join(self.loops) if self.loops else "Type 2"

    def summary(self) -> dict:
        """JSON-ready (s, m, N m): the crossing's kind, loops, time, sigma, residuals and efforts."""
        return {
            "kind": self.kind,
            "loops": list(self.loops),
            "time": self.time,
            "sigma": self.sigma,
            "x": self.x.tolist(),
            "t_s": self.t_s.tolist(),
            "speed": self.speed,
            "residual": self.residual,
            "relative_residual": self.relative_residual,
            "tau": self.tau.tolist(),
            "assembly_before": self.assembly_before,
            "assembly_after": self.assembly_after,
            "det_sign_before": self.det_sign_before,
            "det_sign_after": self.det_sign_after,
            "law": self.law,
        }


@dataclass(frozen=True, repr=False)
class RobotPlan:
    """A planned rest-to-rest motion of a robot from a file.

    Attributes
    ----------
    robot_name : str
    spec : RobotPlanSpec
    law : PhiLaw
        sigma(t) (piecewise 7th degree; its knots).
    time : ndarray, shape (N,)
        s: the uniform samples with every crossing instant.
    x, xd, xdd : ndarray, shape (N, d)
        The task motion (m, rad and rates).
    q_a, qd_a, qdd_a : ndarray, shape (N, d)
        The actuated joints' motion (rad or m).
    tau : ndarray, shape (N, d)
        Efforts (N m or N), gravity and friction included; inf where unbounded (``polynomial``).
    crossings : tuple of RobotCrossing
    peak_effort : ndarray, shape (d,)
        max |tau_i| of the continuous motion (inf for an unbounded plan); ``peak_times`` (s).
    effort_limit : ndarray, shape (d,)
        The limits checked (the spec's or the robot file's); ``within_limits``.
    planning_seconds : float
    optimiser : dict
        The optimal method's report (evaluations, objective before and after, chosen instants and
        rates), or the time-optimal planner's (``objective = "time"``: intervals, passes, margin).
    speed_peak, speed_limit : ndarray, shape (d,), or None
        max |qd_a,i| (rad/s or m/s) and its limit, where the plan held one (``objective = "time"``);
        ``within_limits`` then checks it too.
    angle_law : PhiLaw or None
        sigma_phi(t), the angle's own law (``[angle] law = "own"``; ``law`` is then the point's
        sigma_p(t), :mod:`.robot_two_laws`); None: the angle moves with ``law``.
    """

    robot_name: str
    spec: RobotPlanSpec
    law: PhiLaw
    time: np.ndarray
    x: np.ndarray
    xd: np.ndarray
    xdd: np.ndarray
    q_a: np.ndarray
    qd_a: np.ndarray
    qdd_a: np.ndarray
    tau: np.ndarray
    crossings: tuple
    peak_effort: np.ndarray
    peak_times: np.ndarray
    effort_limit: np.ndarray
    planning_seconds: float = 0.0
    optimiser: dict = field(default_factory=dict)
    speed_peak: np.ndarray | None = None
    speed_limit: np.ndarray | None = None
    angle_law: PhiLaw | None = None

    @property
    def unbounded(self) -> bool:
        """True if any sample's effort ``tau`` is inf or NaN (a crossing condition not met)."""
        return bool(not np.all(np.isfinite(self.tau)))

    def task_motion(self, t, order: int = 2) -> np.ndarray:
        """The continuous task motion at any times t (N,) (s): x and its first ``order`` (<= 4) time
        derivatives, shape (order + 1, N, d) (m, rad and their rates)."""
        if self.angle_law is not None:
            from .robot_two_laws import two_law_motion

            return two_law_motion(self.spec.path, self.law, self.angle_law, t, order)
        return task_motion(self.spec.path, sigma_derivatives(self.law, np.atleast_1d(t), order))

    @property
    def within_limits(self) -> bool:
        """Whether the peak efforts (and the peak speeds, when limited) are within the robot's
        limits, to ``LIMIT_TOLERANCE`` (relative)."""
        tol = 1 + LIMIT_TOLERANCE
        speed_ok = self.speed_limit is None or bool(np.all(self.speed_peak <= self.speed_limit * tol))
        return bool(np.all(self.peak_effort <= self.effort_limit * tol)) and speed_ok

    @property
    def method_name(self) -> str:
        """The method's name, ``"time"`` for the shortest duration (``objective = "time"``)."""
        return "time" if self.spec.objective is RobotObjective.TIME else self.spec.method.value

    @property
    def max_relative_residual(self) -> float:
        """The largest ``|relative_residual|`` over the crossings (0 with none): t_s^T w relative to
        the wrench's size."""
        return max((abs(c.relative_residual) for c in self.crossings), default=0.0)

    def __repr__(self) -> str:
        peak = ", ".join(f"{p:.4g}" for p in self.peak_effort)
        return (
            f"RobotPlan({self.robot_name!r}, {self.method_name}, {self.spec.duration:g} s, "
            f"{len(self.crossings)} crossing(s), peak |tau| = [{peak}])"
        )

    def summary(self) -> dict:
        """JSON-ready (s, N m, rad): :meth:`RobotPlanSummary.as_dict
        <decoupled_rrr.planning.robot_summary.RobotPlanSummary.as_dict>`; an unbounded peak is null."""
        inf_none = lambda v: [float(a) if np.isfinite(a) else None for a in v]  # noqa: E731
        timed = self.speed_limit is not None
        return RobotPlanSummary(
            robot=self.robot_name,
            method=self.method_name,
            objective=self.spec.objective.value,
            duration=self.spec.duration,
            samples=len(self.time),
            unbounded=self.unbounded,
            peak_effort=inf_none(self.peak_effort),
            peak_times=self.peak_times.tolist(),
            effort_limit=inf_none(self.effort_limit),
            speed_peak=inf_none(self.speed_peak) if timed else None,
            speed_limit=inf_none(self.speed_limit) if timed else None,
            within_limits=self.within_limits,
            max_relative_residual=self.max_relative_residual,
            crossings=[c.summary() for c in self.crossings],
            knots=self.law.knots.tolist(),
            angle_knots=None if self.angle_law is None else self.angle_law.knots.tolist(),
            planning_seconds=self.planning_seconds,
            optimiser=self.optimiser,
        ).as_dict()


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
        from .robot_time import plan_robot_time

        return plan_robot_time(robot, spec)
    if (
        path.own_angle_law or spec.crossing_rule == "today"
    ) and path.dof == robot.dof:  # robot_two_laws' rules
        from .robot_two_laws import plan_two_laws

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


def plan_records(robot, path, law, t, dyn, sig, crossing_t) -> tuple:
    """The :class:`RobotCrossing` records of a law sigma(t) (``law``) along ``path``: crossings at
    sigma ``sig`` (K,) at the instants ``crossing_t`` (K,) (s), which are among the samples ``t`` of
    the efforts ``dyn``; the residual t_s^T w from the law's speed and acceleration there."""
    if not len(sig):
        return ()
    s = sigma_derivatives(law, crossing_t, 2)
    r, scale, t_s, loops = residual_terms(robot, path, sig, s[1], s[2])
    idx = np.searchsorted(t, crossing_t)
    names = robot.loop_names
    dt = 1e-4 * law.knots[-1]
    x_before = task_motion(path, sigma_derivatives(law, crossing_t - dt, 0))[0]
    x_after = task_motion(path, sigma_derivatives(law, crossing_t + dt, 0))[0]
    before, after = assembly_modes(robot, x_before), assembly_modes(robot, x_after)
    d_before = np.sign(signed_type2(robot, x_before)).astype(int)
    d_after = np.sign(signed_type2(robot, x_after)).astype(int)
    return tuple(
        RobotCrossing(
            time=float(crossing_t[k]),
            sigma=float(sig[k]),
            x=path.evaluate(sig[k])[0][0],
            loops=tuple(nm for nm, on in zip(names, loops[k], strict=True) if on),
            t_s=t_s[k],
            speed=float(s[1][k]),
            residual=float(r[k]),
            relative_residual=float(r[k] / scale[k]) if scale[k] > 0 else 0.0,
            tau=dyn.tau[idx[k]],
            assembly_before=before[k],
            assembly_after=after[k],
            det_sign_before=int(d_before[k]),
            det_sign_after=int(d_after[k]),
        )
        for k in range(len(sig))
    )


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


def sampled_plan(
    robot, spec: RobotPlanSpec, law, t, X, dyn, crossings, peak, when, limit, t0: float, **extra
) -> RobotPlan:
    """The :class:`RobotPlan` of a law sampled at ``t`` (N,): ``X`` the task motion (x, xd, xdd;
    each (N, dof)), ``dyn`` its dynamics (``q_a``, ``qd_a``, ``qdd_a``, ``tau``), ``crossings`` the
    :class:`RobotCrossing` records, ``peak``/``when`` the peaks of |effort| and their instants,
    ``limit`` the effort limits, ``t0`` the ``perf_counter`` at the start of planning; ``extra``: the
    other fields (``optimiser``, ``angle_law``)."""
    return RobotPlan(
        robot_name=robot.name,
        spec=spec,
        law=law,
        time=t,
        x=X[0],
        xd=X[1],
        xdd=X[2],
        q_a=dyn.q_a,
        qd_a=dyn.qd_a,
        qdd_a=dyn.qdd_a,
        tau=dyn.tau,
        crossings=crossings,
        peak_effort=peak,
        peak_times=when,
        effort_limit=limit,
        planning_seconds=_time.perf_counter() - t0,
        **extra,
    )
