"""A robot plan as a result: :class:`~decoupled_rrr.planning.robot_result.RobotPlan` and its crossings.

A plan of a robot from a file (:func:`.robot_plans.plan_robot`, :func:`.robot_time.plan_robot_time`,
:func:`.robot_two_laws.plan_two_laws`) is a :class:`RobotPlan`: the time law sigma(t) (and the angle's
own law, if any), the samples of the task and of the actuated joints, the efforts, the
:class:`RobotCrossing` records, the peaks and limits. The planners make it through
:func:`sampled_plan` and :func:`plan_records`; the plan folder keeps all of it
(:mod:`decoupled_rrr.formats.robot_plans`), so that a folder reads back as the same plan: the
laws' pieces exactly (:func:`.robot_summary.law_fields`), so torques at any instant agree.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from .laws import PhiLaw
from .robot_crossings import assembly_modes, residual_terms, signed_type2
from .robot_laws import sigma_derivatives, task_motion, two_law_motion
from .robot_spec import RobotObjective, RobotPlanSpec
from .robot_summary import RobotPlanSummary, law_fields

__all__ = ["RobotCrossing", "RobotPlan", "plan_records", "sampled_plan", "LIMIT_TOLERANCE"]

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

    @classmethod
    def from_summary(cls, data: dict, where: str) -> RobotCrossing:
        """The crossing of its :meth:`summary` (a crossing of a robot plan's summary.json; ``where``
        names the file and the crossing in errors); :class:`InputError` in one line for a missing
        key or a value of the wrong kind. Null efforts read as inf (a crossing without condition)."""
        try:
            vector = lambda k: np.array([np.inf if v is None else v for v in data[k]], dtype=float)  # noqa: E731
            return cls(
                time=float(data["time"]),
                sigma=float(data["sigma"]),
                x=vector("x"),
                loops=tuple(str(n) for n in data["loops"]),
                t_s=vector("t_s"),
                speed=float(data["speed"]),
                residual=float(data["residual"]),
                relative_residual=float(data["relative_residual"]),
                tau=vector("tau"),
                assembly_before=str(data["assembly_before"]),
                assembly_after=str(data["assembly_after"]),
                det_sign_before=int(data["det_sign_before"]),
                det_sign_after=int(data["det_sign_after"]),
                law=str(data["law"]),
            )
        except KeyError as exc:
            raise InputError(f"{where}: missing key {exc}") from None
        except (TypeError, ValueError) as exc:
            raise InputError(f"{where}: a value of the wrong kind ({exc})") from None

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
    task_names, task_units : tuple of str, length d
        The task coordinates (``x``, ``y``, ``phi``) and their units (``m``, ``rad``).
    effort_units : tuple of str, length d
        ``"N m"`` or ``"N"`` (a prismatic actuator) per actuator, in the robot file's order.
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
    task_names: tuple[str, ...] = ()
    task_units: tuple[str, ...] = ()
    effort_units: tuple[str, ...] = ()

    @property
    def unbounded(self) -> bool:
        """True if any sample's effort ``tau`` is inf or NaN (a crossing condition not met)."""
        return bool(not np.all(np.isfinite(self.tau)))

    def task_motion(self, t, order: int = 2) -> np.ndarray:
        """The continuous task motion at any times t (N,) (s): x and its first ``order`` (<= 4) time
        derivatives, shape (order + 1, N, d) (m, rad and their rates)."""
        return two_law_motion(self.spec.path, self.law, self.angle_law, t, order)

    @property
    def xddd(self) -> np.ndarray:
        """(N, d): the task's jerk at the samples (m/s^3, rad/s^3), from the law."""
        return self.task_motion(self.time, 3)[3]

    @property
    def duration(self) -> float:
        """T (s): the spec's, or the one found (``objective = "time"``)."""
        return self.spec.duration

    @property
    def crossing_times(self) -> np.ndarray:
        """(K,): the crossing instants (s)."""
        return np.array([c.time for c in self.crossings], dtype=float)

    @property
    def crossing_kinds(self) -> tuple[str, ...]:
        """The crossings' kinds (``"loop P"``), in time order."""
        return tuple(c.kind for c in self.crossings)

    @property
    def mode_changes(self) -> int:
        """How many crossings change the assembly mode (the changes a closed-loop run must make)."""
        return sum(c.assembly_before != c.assembly_after for c in self.crossings)

    @property
    def within_limits(self) -> bool:
        """Whether the peak efforts (and the peak speeds, when limited) are within the robot's
        limits, to ``LIMIT_TOLERANCE`` (relative)."""
        tol = 1 + LIMIT_TOLERANCE
        speed_ok = self.speed_limit is None or bool(np.all(self.speed_peak <= self.speed_limit * tol))
        return bool(np.all(self.peak_effort <= self.effort_limit * tol)) and speed_ok

    @property
    def method(self) -> str:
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
            f"RobotPlan({self.robot_name!r}, {self.method}, {self.spec.duration:g} s, "
            f"{len(self.crossings)} crossing(s), peak |tau| = [{peak}])"
        )

    def summary(self) -> dict:
        """JSON-ready (s, N m, rad): :meth:`RobotPlanSummary.as_dict
        <decoupled_rrr.planning.robot_summary.RobotPlanSummary.as_dict>`; an unbounded peak is null."""
        inf_none = lambda v: [float(a) if np.isfinite(a) else None for a in v]  # noqa: E731
        timed = self.speed_limit is not None
        form, coefficients = law_fields(self.law)
        angle = None if self.angle_law is None else law_fields(self.angle_law)
        return RobotPlanSummary(
            robot=self.robot_name,
            method=self.method,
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
            law_form=form,
            law_coefficients=coefficients,
            angle_law_form=None if angle is None else angle[0],
            angle_law_coefficients=None if angle is None else angle[1],
            planning_seconds=self.planning_seconds,
            optimiser=self.optimiser,
        ).as_dict()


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
        task_names=tuple(robot.task_names),
        task_units=tuple("rad" if i == 2 else "m" for i in range(robot.dof)),
        effort_units=tuple(j.effort_unit for j in robot.description.actuated),
        **extra,
    )
