"""A plan run on a real robot: a perturbed MuJoCo model under a sampled-data controller.

The loop advances MuJoCo one control period at a time (``mj_step`` with ``nstep``, RK4 at the
conditions' time step, the torque held over the period), with no Python callback inside a step:

    for k = 0, 1, ...:  t_k = k T
        measure q_m = Q(q(t_k)) (and phi_m = Q(phi(t_k)) with the platform sensor), Q = encoder quantiser
        tau_k = controller(k, q_m, phi_m)              # computed at t_k ...
        apply tau_(k-d), saturated and rippled, over [t_k, t_k + T)   # ... applied d periods later

The controller is the C library of ``controller/`` that a real robot runs
(:func:`~.c_controller.make_controller`, through ctypes), or with ``code="python"`` the reference
:class:`~.control.Controller`, which gives the same torques (``tests/test_c_controller.py``).

The simulated robot is :func:`~.conditions.perturbed_design` of the nominal one, with viscous and
Coulomb friction on the actuated joints (MuJoCo's ``dof_damping`` and ``dof_frictionloss``); the
controller keeps the nominal design.

Success (issue 12): every planned flip of the platform assembly mode sigma of the simulated robot
(leg 3's crossings) happens, once, in the planned direction and order, no other flip happens, the
same holds for the five-bar's assembly mode mu = sign cross(C - A1, C - A2) (the five-bar's
crossings, issue 14; a plan whose C does not cross has none), and |phi - goal| < 0.05 rad at the
end of the hold after the plan.
"""

from __future__ import annotations

import dataclasses
import math
import time as _time
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import checks
from ..design import Design
from ..errors import InputError
from ..trajectory import Trajectory
from .c_controller import ControllerCode, make_controller
from .conditions import (
    MAX_PERIODS,
    POINT_RESOLUTION,
    Conditions,
    ControllerSpec,
    Sensor,
    perturbed_design,
)
from .kkt import assembled_state, site_ids
from .mjcf import load_model
from .plan_checks import check_controller_rate, check_plan_conditions, run_periods
from .plan_tables import plan_tables
from .reference import checked_torques, torque_interpolant  # noqa: F401 (read here by benchmarks, tests)
from .result import mode_flips, planned_mode_flips
from .settings import ACTUATED, PHI_TOLERANCE, RUN_FIELDS, Interpolation, import_mujoco  # noqa: F401 (as above)

__all__ = [
    "ClosedLoopResult",
    "run_closed_loop",
    "robot_model",
    "GOAL_TOLERANCE",
    "MAX_PERIODS",
]

GOAL_TOLERANCE = 0.05
"""|phi - goal| (rad) at the end of the hold below which a run succeeds."""


@dataclass(frozen=True)
class ClosedLoopResult:
    """One closed-loop run. Arrays are sampled at the control instants t_k (M samples).

    Attributes
    ----------
    success : bool
        Every planned crossing made once, in order and direction, and |phi - goal| < GOAL_TOLERANCE
        after the hold.
    crossings_made, crossings_planned : int
        Planned flips of the platform assembly mode sigma (leg 3's crossings) that the simulated
        robot made (in order and direction, before any wrong one), and how many the plan has.
    peak_phi_error, final_phi_error : float
        max |phi - phi_ref| over the run's control instants and |phi - goal| at its end (rad); inf
        where the simulation diverged (final: also where the run stopped).
    peak_C_error, final_C_error : float
        max |C - C_plan| over the run's control instants, C the simulated robot's point C (MuJoCo's
        site) and C_plan the plan's at the same instant, and |C - C_goal| at its end (m); inf as the
        phi errors.
    peak_tau : float
        max |tau applied| over the run and the actuators (N m); inf where the controller's torque
        was not finite (the run stops there, before applying it).
    saturated_fraction : float
        Fraction of the control periods run with an actuator at its limit.
    reason : str
        '' on success, else what failed, in words (a controller's non-finite torque first: when,
        its value, and why where the law knows).
    time, phi, phi_ref : ndarray, shape (M,)
        s, rad, rad; phi is NaN after a divergence or a stop.
    tau : ndarray, shape (M, 3)
        Applied torque (N m); NaN after a divergence or a stop.
    wall_seconds : float
    fivebar_made, fivebar_planned : int
        The same for the five-bar's assembly mode mu (its crossings): flips made as planned, planned.
    platform_flips, fivebar_flips : int
        Every flip of sigma and of mu the simulated robot made (planned or not): a kind's crossings
        are made exactly as planned when made == planned == flips.
    """

    success: bool
    crossings_made: int
    crossings_planned: int
    peak_phi_error: float
    final_phi_error: float
    peak_tau: float
    saturated_fraction: float
    reason: str
    time: np.ndarray
    phi: np.ndarray
    phi_ref: np.ndarray
    tau: np.ndarray
    wall_seconds: float
    fivebar_made: int = 0
    fivebar_planned: int = 0
    platform_flips: int = 0
    fivebar_flips: int = 0
    peak_C_error: float = math.nan
    final_C_error: float = math.nan
    C: np.ndarray | None = None  # the simulated robot's C at the instants (M, 2), m; NaN as phi
    C_ref: np.ndarray | None = None  # the plan's C there (M, 2), m
    q: np.ndarray | None = None
    """The simulated robot's actuated joints q11, q12, q13 at the control instants (M, 3), rad (exact,
    before the encoders; NaN after a divergence or a stop): what a calibration reads."""

    def row(self) -> dict:
        """The scalar fields (:data:`~decoupled_rrr.simulation.settings.RUN_FIELDS`), for a table."""
        return {k: getattr(self, k) for k in RUN_FIELDS}


def _quantise(v: float, q: float) -> float:
    """An encoder reading: ``v`` (rad) rounded to the nearest count of size ``q`` (rad)."""
    return round(v / q) * q


def robot_model(design: Design, conditions: Conditions, pose, rng: np.random.Generator | None):
    """The simulated robot: (its design, its MuJoCo model assembled at ``pose``).

    With ``rng``, the design is :func:`~.conditions.perturbed_design` and the actuated joints get
    the conditions' viscous (``dof_damping``) and Coulomb (``dof_frictionloss``) friction; with
    None, the nominal robot without friction.
    """
    robot = design if rng is None else perturbed_design(design, conditions, rng)
    model = load_model(robot, pose, timestep=conditions.timestep)
    if rng is not None:
        act = np.array(ACTUATED)  # q11, q12, q13 in qpos and qvel: (0, 3, 5)
        model.dof_damping[act] = conditions.viscous
        model.dof_frictionloss[act] = conditions.coulomb
    return robot, model


def run_closed_loop(
    design: Design,
    trajectory: Trajectory,
    tau,
    controller: ControllerSpec,
    conditions: Conditions,
    *,
    seed: int,
    perturb: bool = True,
    code: ControllerCode | str | None = None,
    calibrated: Any = None,
) -> ClosedLoopResult:
    """Run the plan (``trajectory`` with its torques ``tau``, shape (N, 3), N m) on one perturbed robot.

    Parameters
    ----------
    design : Design
        The nominal design (the plan's and the controller's).
    trajectory : Trajectory
        The plan's samples (time (N,), x, xd, xdd (N, 3)).
    tau : array_like, shape (N, 3)
        The plan's torques (finite).
    controller : ControllerSpec
    conditions : Conditions
    seed : int
        Seed of the robot's errors (``numpy.random.default_rng(seed)``), >= 0.
    perturb : bool
        False: the simulated robot is the nominal one, without friction (the ideal case).
    code : ControllerCode or str, optional
        Which code runs the controller: ``"c"``, the C library of ``controller/`` that a real robot
        runs (default, where it is built; :func:`~.c_controller.make_controller`), or ``"python"``,
        the reference :class:`~.control.Controller` (the same torques).
    calibrated : CalibratedModel, optional
        The model identified on this robot (:func:`~.calibration.calibrate`): the controller then
        uses its design (the reference's joint motion and the law) in place of the nominal one, and
        adds its friction at the reference's joint rates, tau += f_v qd_r + f_c sign(qd_r).

    Raises
    ------
    InputError
        For an argument of the wrong type (naming it), a seed < 0, torques of the wrong shape or
        not finite, and conditions under which the plan cannot be run or judged
        (:func:`check_plan_conditions`: a rate too slow for the plan, too many periods, a length
        error as large as a link) or a controller the rate cannot serve (:func:`check_controller_rate`).
        A controller whose torque is not finite does not raise: its run fails, ``reason`` saying so.
    """
    checks.instance("design", design, Design)
    checks.instance("trajectory", trajectory, Trajectory)
    if isinstance(controller, str):
        raise InputError(
            f"controller must be a ControllerSpec, got the string {controller!r} "
            f"(write ControllerSpec(kind={controller!r}))"
        )
    checks.instance("controller", controller, ControllerSpec)
    checks.instance("conditions", conditions, Conditions)
    seed = checks.integer("seed", seed, minimum=0)
    if not isinstance(perturb, (bool, np.bool_)):
        raise InputError(f"perturb must be True or False, got {perturb!r}")
    c, tr = conditions, trajectory
    tau = checks.samples("tau", tau, shape=(len(tr.time), 3), like="the trajectory", finite=False)
    tau, _ = checked_torques(tr, tau, None)
    own = design if calibrated is None else calibrated.design  # the controller's model of the robot
    plan = plan_tables(design, own, tr, tau, c, run_periods(tr, c), check=check_plan_conditions)
    check_controller_rate(controller, c)
    mujoco = import_mujoco()
    limit = c.torque_factor * float(np.abs(tau).max())
    n_sub = c.steps_per_period
    n = run_periods(tr, c)
    tic = _time.perf_counter()
    x0 = tr.x[0]
    robot, model = robot_model(design, c, x0, np.random.default_rng(seed) if perturb else None)
    data = mujoco.MjData(model)
    assembled_state(model, data, robot, x0, tr.xd[0])
    t_k, ref = plan.t_k.copy(), plan.reference
    law = make_controller(controller, own, ref, c, code=code)
    friction = None if calibrated is None else calibrated.friction_torque(ref.qd)
    phi_ref_k, C_ref_k = plan.x_ref[:, 2].copy(), plan.x_ref[:, :2].copy()
    pending = list(plan.pending)
    sites = site_ids(model)
    i_C, i_B3, i_A3 = sites["C"], sites["B3"], sites["A3"]
    res = c.resolution
    platform, point = Sensor.PLATFORM in c.sensors, Sensor.POINT in c.sensors
    (O1x, O1y), (O2x, O2y) = robot.base[0].tolist(), robot.base[1].tolist()
    L11, L12 = float(robot.L1[0]), float(robot.L1[1])
    # the state read as Python floats once a period, records in lists: the same doubles as numpy's
    qpos, xs, ctrl = data.qpos, data.site_xpos, data.ctrl
    step, isfinite = mujoco.mj_step, math.isfinite
    rec_q, rec_C, rec_phi, rec_sine, rec_det5, rec_u = [], [], [], [], [], []
    failure = ""  # why the run stopped before its end, if the controller made it stop
    for k in range(n):
        j, sx = qpos.tolist(), xs.tolist()  # JOINTS order: q11, q21, platform, q12, q22, q13, q23
        q = (j[0], j[3], j[5])  # ACTUATED
        (Cx, Cy, _), (Bx, By, _), (Ax, Ay, _) = sx[i_C], sx[i_B3], sx[i_A3]
        rec_q.append(q)
        rec_C.append((Cx, Cy))
        phi_k = j[0] + j[1] + j[2]
        if not isfinite(phi_k):
            break
        # the five-bar's mode: cross(C - A1, C - A2), A_i = O_i + L1_i (cos q1i, sin q1i), simulated robot
        u1x, u1y = Cx - O1x - L11 * math.cos(q[0]), Cy - O1y - L11 * math.sin(q[0])
        u2x, u2y = Cx - O2x - L12 * math.cos(q[1]), Cy - O2y - L12 * math.sin(q[1])
        ex, ey = Bx - Cx, By - Cy
        ux, uy = Bx - Ax, By - Ay
        rec_phi.append(phi_k)
        rec_det5.append(u1x * u2y - u1y * u2x)
        rec_sine.append(ex * uy - ey * ux)  # its sign is the platform assembly mode (result._platform_sine)
        q_m = (_quantise(q[0], res), _quantise(q[1], res), _quantise(q[2], res))
        C_m = (_quantise(Cx, POINT_RESOLUTION), _quantise(Cy, POINT_RESOLUTION)) if point else None
        tau_k = law.torque(k, q_m, _quantise(phi_k, res) if platform else None, C_m).tolist()
        if not (isfinite(tau_k[0]) and isfinite(tau_k[1]) and isfinite(tau_k[2])):
            # never applied: the run fails here, saying why
            failure = _non_finite(controller, tau_k, t_k[k], k, law.issue)
            break
        if friction is not None:
            tau_k = (np.asarray(tau_k) + friction[min(k, len(friction) - 1)]).tolist()
        pending.append(tau_k)
        t1, t2, t3 = pending.pop(0)
        u = [min(max(t1, -limit), limit), min(max(t2, -limit), limit), min(max(t3, -limit), limit)]
        if c.ripple:
            u = (np.asarray(u) * (1.0 + c.ripple * np.sin(6.0 * np.array(q)))).tolist()
        rec_u.append(u)
        ctrl[:] = u
        step(model, data, nstep=n_sub)
    phi, sine, det5 = _padded(rec_phi, n), _padded(rec_sine, n), _padded(rec_det5, n)
    applied = _padded(rec_u, n, 3)
    q_true, C_true = _padded(rec_q, n, 3), _padded(rec_C, n, 2)
    wall = _time.perf_counter() - tic
    out = _outcome(design, tr, t_k, phi, phi_ref_k, sine, det5, applied, limit, wall, failure, plan.flips)
    C_true[~np.isfinite(phi)] = np.nan  # as phi: NaN after a divergence or a stop
    C_err = np.linalg.norm(C_true - C_ref_k, axis=1)
    finite = np.isfinite(phi).all()
    return dataclasses.replace(
        out,
        q=q_true,
        C=C_true,
        C_ref=C_ref_k,
        peak_C_error=float(np.nanmax(C_err)) if finite or failure else math.inf,
        final_C_error=float(np.linalg.norm(C_true[-1] - tr.x[-1, :2])) if finite else math.inf,
    )


def _padded(rows: list, n: int, width: int = 0) -> np.ndarray:
    """The records of a run as an array (n,) or (n, width), NaN past those recorded."""
    out = np.full((n, width) if width else n, np.nan)
    if rows:
        out[: len(rows)] = rows
    return out


def _non_finite(controller: ControllerSpec, tau, t: float, k: int, why: str) -> str:
    values = ", ".join(f"{float(v):.6g}" for v in tau)
    return (
        f"the {controller.name} controller's torque is not finite at t = {t:.6g} s (control sample {k}): "
        f"tau = [{values}]" + (f"; {why}" if why else "") + "; the run stopped there, before applying it"
    )


def _matched(planned, made) -> int:
    """How many of the ``planned`` flips (t, sign after) ``made`` begins with, in order and sign."""
    good = 0
    for (_, s_plan), (_, s_sim) in zip(planned, made, strict=False):
        if s_plan != s_sim:
            break
        good += 1
    return good


def _outcome(
    design, tr, t_k, phi, phi_ref, sine, det5, applied, limit, wall, failure="", flips=None
) -> ClosedLoopResult:
    planned, planned5 = flips or planned_mode_flips(design, tr)  # the platform's and the five-bar's
    made_flips = mode_flips(t_k, np.nan_to_num(sine))
    good = _matched(planned, made_flips)
    made5 = mode_flips(t_k, np.nan_to_num(det5))
    good5 = _matched(planned5, made5)
    err = np.abs(phi - phi_ref)
    finite = np.isfinite(phi).all()
    final = float(abs(phi[-1] - tr.x[-1, 2])) if finite else math.inf
    reasons = []
    if failure:  # the controller's torque was not finite: the run stopped there
        reasons.append(failure)
    elif not finite:
        reasons.append("the simulation diverged")
    if len(made_flips) != len(planned) or good != len(planned):
        reasons.append(
            f"{len(made_flips)} platform-mode flips for {len(planned)} planned "
            f"({good} made as planned before the first wrong one)"
        )
    if len(made5) != len(planned5) or good5 != len(planned5):
        reasons.append(
            f"{len(made5)} five-bar-mode flips for {len(planned5)} planned "
            f"({good5} made as planned before the first wrong one)"
        )
    if not failure and not final < GOAL_TOLERANCE:
        reasons.append(f"|phi - goal| = {final:.3g} rad after the hold (tolerance {GOAL_TOLERANCE} rad)")
    ran = np.isfinite(applied).all(axis=1)  # the periods run (all, unless it diverged or stopped)
    sat = np.any(np.abs(applied[ran]) >= limit * (1 - 1e-12), axis=1)
    return ClosedLoopResult(
        success=not reasons,
        crossings_made=good,
        crossings_planned=len(planned),
        peak_phi_error=float(np.nanmax(err)) if finite or failure else math.inf,
        final_phi_error=final,
        peak_tau=math.inf if failure else float(np.max(np.abs(applied[ran]), initial=0.0)),
        saturated_fraction=float(sat.mean()) if len(sat) else 0.0,
        reason="; ".join(reasons),
        time=t_k,
        phi=phi,
        phi_ref=phi_ref,
        tau=applied,
        wall_seconds=wall,
        fivebar_made=good5,
        fivebar_planned=len(planned5),
        platform_flips=len(made_flips),
        fivebar_flips=len(made5),
    )


_ = PHI_TOLERANCE  # the ideal-run tolerance of simulate(); GOAL_TOLERANCE is the issue's success criterion
