"""A plan run on a real robot: a perturbed MuJoCo model under a sampled-data controller.

The loop advances MuJoCo one control period at a time (``mj_step`` with ``nstep``, RK4 at the
conditions' time step, the torque held over the period), with no Python callback inside a step:

    for k = 0, 1, ...:  t_k = k T
        measure q_m = Q(q(t_k)) (and phi_m = Q(phi(t_k)) with the platform sensor), Q = encoder quantiser
        tau_k = controller(k, q_m, phi_m)              # computed at t_k ...
        apply tau_(k-d), saturated and rippled, over [t_k, t_k + T)   # ... applied d periods later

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

import math
import time as _time
from dataclasses import dataclass

import numpy as np

from ..design import Design
from ..errors import InputError
from ..trajectory import Trajectory
from .conditions import Conditions, ControllerSpec, Sensor, perturbed_design
from .control import Controller, make_reference
from .kkt import assembled_state, site_ids
from .mjcf import load_model
from .reference import checked_torques, torque_interpolant
from .result import mode_flips, planned_mode_flips
from .settings import ACTUATED, PHI_TOLERANCE, Interpolation, import_mujoco

__all__ = ["ClosedLoopResult", "run_closed_loop", "robot_model", "GOAL_TOLERANCE", "MAX_PERIODS"]

GOAL_TOLERANCE = 0.05
"""|phi - goal| (rad) at the end of the hold below which a run succeeds."""

MAX_PERIODS = 10_000_000
"""Most control periods one run may take (plan duration + hold over the period)."""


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
        max |phi - phi_ref| over the run and |phi - goal| at its end (rad).
    peak_tau : float
        max |tau applied| over the run and the actuators (N m).
    saturated_fraction : float
        Fraction of control periods with an actuator at its limit.
    reason : str
        '' on success, else what failed, in words.
    time, phi, phi_ref : ndarray, shape (M,)
        s, rad, rad.
    tau : ndarray, shape (M, 3)
        Applied torque (N m).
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

    def row(self) -> dict:
        """The scalar fields, for a table."""
        return {
            k: getattr(self, k)
            for k in (
                "success",
                "crossings_made",
                "crossings_planned",
                "platform_flips",
                "fivebar_made",
                "fivebar_planned",
                "fivebar_flips",
                "peak_phi_error",
                "final_phi_error",
                "peak_tau",
                "saturated_fraction",
                "reason",
            )
        }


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
        Seed of the robot's errors (``numpy.random.default_rng(seed)``).
    perturb : bool
        False: the simulated robot is the nominal one, without friction (the ideal case).
    """
    mujoco = import_mujoco()
    c, tr = conditions, trajectory
    tau, _ = checked_torques(tr, tau, None)
    limit = c.torque_factor * float(np.abs(tau).max())
    T, n_sub, d = c.period, c.steps_per_period, c.delay_periods
    n = int(math.ceil((tr.time[-1] - tr.time[0] + c.hold) / T))
    if n > MAX_PERIODS:
        raise InputError(
            f"the run needs {n} control periods, more than {MAX_PERIODS} "
            "(decoupled_rrr.simulation.closed_loop.MAX_PERIODS); lower rate_hz or the duration"
        )
    tic = _time.perf_counter()
    x0 = tr.x[0]
    robot, model = robot_model(design, c, x0, np.random.default_rng(seed) if perturb else None)
    data = mujoco.MjData(model)
    assembled_state(model, data, robot, x0, tr.xd[0])
    t_k = tr.time[0] + T * np.arange(n)
    tau_of = torque_interpolant(tr.time, tau, Interpolation.CUBIC)
    ref = make_reference(design, tr, tau_of, t_k + (d + 0.5) * T)
    law = Controller(controller, design, ref, c)
    phi_ref_k = make_reference(design, tr, tau_of, t_k).x[:, 2]
    pending = [tau_of(np.array([tr.time[0] + (j + 0.5) * T]))[0] for j in range(d)]
    sites = site_ids(model)
    i_C, i_B3, i_A3 = sites["C"], sites["B3"], sites["A3"]
    res = c.resolution
    platform = Sensor.PLATFORM in c.sensors
    phi = np.empty(n)
    sine = np.empty(n)
    det5 = np.empty(n)
    O, L1 = robot.base, robot.L1
    applied = np.empty((n, 3))
    qpos, xs = data.qpos, data.site_xpos
    for k in range(n):
        q = (qpos[0], qpos[3], qpos[5])  # ACTUATED
        phi[k] = qpos[0] + qpos[1] + qpos[2]
        if not math.isfinite(phi[k]):
            phi[k:], sine[k:], det5[k:], applied[k:] = np.nan, np.nan, np.nan, np.nan
            break
        # the five-bar's mode: cross(C - A1, C - A2), A_i = O_i + L1_i (cos q1i, sin q1i) of the simulated robot
        u1x, u1y = (
            xs[i_C, 0] - O[0, 0] - L1[0] * math.cos(q[0]),
            xs[i_C, 1] - O[0, 1] - L1[0] * math.sin(q[0]),
        )
        u2x, u2y = (
            xs[i_C, 0] - O[1, 0] - L1[1] * math.cos(q[1]),
            xs[i_C, 1] - O[1, 1] - L1[1] * math.sin(q[1]),
        )
        det5[k] = u1x * u2y - u1y * u2x
        ex, ey = xs[i_B3, 0] - xs[i_C, 0], xs[i_B3, 1] - xs[i_C, 1]
        ux, uy = xs[i_B3, 0] - xs[i_A3, 0], xs[i_B3, 1] - xs[i_A3, 1]
        sine[k] = ex * uy - ey * ux  # its sign is the platform assembly mode (as result._platform_sine)
        q_m = (_quantise(q[0], res), _quantise(q[1], res), _quantise(q[2], res))
        pending.append(law.torque(k, q_m, _quantise(phi[k], res) if platform else None))
        u = np.clip(pending.pop(0), -limit, limit)
        if c.ripple:
            u = u * (1.0 + c.ripple * np.sin(6.0 * np.array(q)))
        applied[k] = u
        data.ctrl[:] = u
        mujoco.mj_step(model, data, nstep=n_sub)
    return _outcome(design, tr, t_k, phi, phi_ref_k, sine, det5, applied, limit, _time.perf_counter() - tic)


def _matched(planned, made) -> int:
    """How many of the ``planned`` flips (t, sign after) ``made`` begins with, in order and sign."""
    good = 0
    for (_, s_plan), (_, s_sim) in zip(planned, made):
        if s_plan != s_sim:
            break
        good += 1
    return good


def _outcome(design, tr, t_k, phi, phi_ref, sine, det5, applied, limit, wall) -> ClosedLoopResult:
    planned, planned5 = planned_mode_flips(design, tr)  # the platform's and the five-bar's
    made_flips = mode_flips(t_k, np.nan_to_num(sine))
    good = _matched(planned, made_flips)
    made5 = mode_flips(t_k, np.nan_to_num(det5))
    good5 = _matched(planned5, made5)
    err = np.abs(phi - phi_ref)
    finite = np.isfinite(phi).all()
    final = float(abs(phi[-1] - tr.x[-1, 2])) if finite else math.inf
    reasons = []
    if not finite:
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
    if not final < GOAL_TOLERANCE:
        reasons.append(f"|phi - goal| = {final:.3g} rad after the hold (tolerance {GOAL_TOLERANCE} rad)")
    sat = np.any(np.abs(applied) >= limit * (1 - 1e-12), axis=1)
    return ClosedLoopResult(
        success=not reasons,
        crossings_made=good,
        crossings_planned=len(planned),
        peak_phi_error=float(np.nanmax(err)) if finite else math.inf,
        final_phi_error=final,
        peak_tau=float(np.nanmax(np.abs(applied))),
        saturated_fraction=float(sat.mean()),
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


_ = PHI_TOLERANCE  # the ideal-run tolerance of simulate(); GOAL_TOLERANCE is the success criterion
