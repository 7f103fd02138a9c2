"""Sampled-data control of any robot from its file in MuJoCo, on a perturbed robot (issue 23, item 5).

:func:`control_robot` runs one plan (:class:`~decoupled_rrr.planning.robot_plans.RobotPlan`) of a
robot from its file in closed loop, under the paper robot's default conditions
(:mod:`.conditions`): the controller runs at ``rate_hz`` (1 kHz), sees the actuated joints through
16-bit encoders, and its effort is held (zero-order hold) from t_k + T to t_k + 2 T (one period of
delay, T = 1 / rate_hz). It aims at t_a = t_k + 3/2 T: the reference is read there and the measured
state predicted there. The plant is the MJCF of a perturbed copy of the description
(:func:`perturbed_description`); the controller knows only the nominal robot.

The laws (``RobotController``), with q_m the quantised actuated joints at t_k, L = 3/2 T:

* ``feedforward``: tau = tau_plan(t_a), the plan's efforts (gravity and friction included), linear
  between its samples;
* ``joint_pd``: tau = tau_plan(t_a) + kp (q_a,ref(t_a) - q_m - qd_m L) + kd (qd_a,ref(t_a) - qd_m);
* ``computed_torque``: x_m = DGM(q_m) in the assembly mode whose solution is nearest the reference
  x(t_k) (the plan changes the mode at its crossing), xd_m its filtered backward difference,
  x_p = x_m + xd_m L, and

      a   = xdd_ref(t_a) + 2 zeta wn (xd_ref(t_a) - xd_m) + wn^2 (x_ref(t_a) - x_p)
      tau = IDM(x_p, xd_m, a')

  with a' = a away from a Type 2 singularity. Near one (the Hadamard ratio r of Phi_p below
  ``CROSSING_RATIO_FULL``), the crossing residual rho(a) = v_p^T Q_p (Eq. 9's condition
  t_s^T w = 0 in the general model, zero where the robot crosses with finite efforts) is affine in
  a; a* = a - rho(a) g / |g|^2 (g its gradient in a) is the nearest acceleration with rho = 0, and
  a' = w a + (1 - w) a*, w = r / CROSSING_RATIO_FULL: the law gives up, linearly, the part of its
  feedback along the direction it cannot push in, as :class:`.control.Controller` does for the
  paper's robot. IDM is affine in a, so one stacked call at a, a + e_1, .., a + e_d gives rho, g
  and tau(a') together.

  Where the reference itself is near the singularity (its ratio below ``OBSERVE_FULL``), the
  law blends linearly into the plan's efforts, all of them at ``OBSERVE_ZERO`` and below: the
  direct geometry of 16-bit encoders loses the task point there. So across the crossing itself this
  controller is the feedforward (the brief's fallback). With the defaults the projection (ratio
  below 0.1) lies inside that window, so it acts only where the measured pose is nearer the
  singularity than the reference; it is what acts with a smaller OBSERVE_ZERO.

Velocities are the backward difference of the measurements over one period, low-pass filtered at
``velocity_cutoff_hz`` (first order, as :mod:`.control`).

A run fails, with its reason, when an effort is not finite (it is not applied: the run stops
there), when MuJoCo diverges, when the assembly mode at the end is not the plan's, or when the task
point leaves the plan by more than ``tolerance``.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, SingularityWarning
from .mjcf_robot import as_robot, build_robot_mjcf, compiled_robot_model, mujoco_index
from .recording import warning_counter
from .robot_kkt import robot_assembled_state
from .settings import DEFAULT_TIMESTEP, Integrator, import_mujoco

__all__ = [
    "RobotControllerKind",
    "RobotControlResult",
    "perturbed_description",
    "control_robot",
    "CROSSING_RATIO_FULL",
    "crossing_effort",
]

CROSSING_RATIO_FULL = 0.1
"""Hadamard ratio of Phi_p below which computed torque blends its commanded acceleration into the
one with zero crossing residual (the general model gives the residual below this ratio,
``robots.model.NEAR_RATIO``)."""

OBSERVE_FULL = 0.4
OBSERVE_ZERO = 0.2
"""Hadamard ratios of Phi_p along the reference between which computed torque blends linearly into
the plan's efforts (computed torque's weight 0 at OBSERVE_ZERO and below, 1 at OBSERVE_FULL and
above): near a Type 2 singularity the direct geometry of 16-bit encoders gives the task point with
an error growing like 1 / ratio (on the Scherbot crossing plan, 1e-3 m at ratio 0.03 against
2e-5 m away from it), and its differenced velocity is noise. Measured on
``examples/scherbot_crossing.toml``, seeds 0..4: blending into the joint PD instead crossed 0 of 5
(the PD cannot hold the mechanism's free mode at the singularity); into the feedforward over
ratios 0.05..0.15 1 of 5, 0.1..0.2 3 of 5, 0.15..0.3 and 0.2..0.4 4 of 5 (the defaults); the
projection alone, without this blend, 0 of 5."""

MASS_SPREAD = 0.05
"""Relative spread of every body's mass and inertia on the perturbed robot (uniform +-)."""

LENGTH_SPREAD = 5e-4
"""Spread of every slender link's length on the perturbed robot (m, uniform +-)."""


class RobotControllerKind(str, enum.Enum):
    """The control laws of :func:`control_robot` (module docstring)."""

    FEEDFORWARD = "feedforward"
    JOINT_PD = "joint_pd"
    COMPUTED_TORQUE = "computed_torque"


@dataclass(frozen=True, repr=False)
class RobotControlResult:
    """One closed-loop run of :func:`control_robot`; rows k are the control instants t_k.

    Attributes
    ----------
    controller : RobotControllerKind
    time : ndarray, shape (K,)
        t_k (s).
    x, x_planned : ndarray, shape (K, d)
        Task coordinates made (from MuJoCo's joints, the perturbed robot's f(q)) and planned (m, rad).
    tau : ndarray, shape (K, d)
        The effort applied over [t_k, t_k + T) (N m or N), after the motors' limits; NaN after a stop.
    crossed : bool
        The assembly mode at the end is the plan's (it changed where the plan changes it).
    peak_task_error : float
        max_k |x_k - x_planned,k| over the task point (m); inf when the run stopped early.
    peak_effort : ndarray, shape (d,)
        max_k |tau_k| per actuator.
    failure : str
        Why the run failed, '' when it succeeded.
    seed : int or None
        The perturbation's seed (None: the nominal robot).
    """

    controller: RobotControllerKind
    time: np.ndarray
    x: np.ndarray
    x_planned: np.ndarray
    tau: np.ndarray
    crossed: bool
    peak_task_error: float
    peak_effort: np.ndarray
    failure: str
    seed: int | None

    @property
    def succeeded(self) -> bool:
        return not self.failure

    @property
    def task_error(self) -> np.ndarray:
        """|P - P_plan| (K,), m."""
        return np.linalg.norm(self.x[:, :2] - self.x_planned[:, :2], axis=-1)

    def __repr__(self) -> str:
        return (
            f"RobotControlResult({self.controller.value}, seed {self.seed}: crossed {self.crossed}, "
            f"peak |P - P_plan| {self.peak_task_error:.3g} m, peak |tau| {np.round(self.peak_effort, 3)}, "
            f"{'ok' if self.succeeded else 'failed: ' + self.failure})"
        )


def perturbed_description(description, seed: int):
    """A copy of a robot description with every body's mass and inertia scaled by 1 + u
    (u uniform in +-``MASS_SPREAD``) and every slender link's length changed by
    +-``LENGTH_SPREAD`` m (its ``end`` point moved along the link; its centre of mass kept), drawn
    from ``numpy.random.default_rng(seed)``. Other bodies' points (the base's motor axes, a
    platform's joints) are kept."""
    rng = np.random.default_rng(seed)
    bodies = []
    for b in description.bodies:
        scale = 1.0 + rng.uniform(-MASS_SPREAD, MASS_SPREAD)
        change = {"mass": b.mass * scale, "inertia": b.inertia * scale}
        if b.length is not None:
            L = b.length + rng.uniform(-LENGTH_SPREAD, LENGTH_SPREAD)
            change["length"] = L
            change["points"] = tuple((n, (L, 0.0) if n == "end" else p) for n, p in b.points)
        bodies.append(dataclasses.replace(b, **change))
    return dataclasses.replace(description, bodies=tuple(bodies))


class _Filter:
    """First-order filtered backward difference (as :class:`.control._Filter`)."""

    def __init__(self, period, cutoff_hz, p0):
        self.T, self.a = period, math.exp(-2.0 * math.pi * cutoff_hz * period)
        self.p, self.v = np.array(p0, dtype=float), np.zeros(len(p0))

    def __call__(self, p):
        self.v = self.a * self.v + (1.0 - self.a) * (p - self.p) / self.T
        self.p = np.array(p, dtype=float)
        return self.v


class _Controller:
    def __init__(self, kind, robot, plan, times, lead, period, gains):
        self.kind, self.robot, self.lead = kind, robot, lead
        self.kp, self.kd, self.wn, self.zeta, cutoff = gains
        ta = np.clip(times + lead, plan.time[0], plan.time[-1])
        m = plan.task_motion(ta, 3)
        after = times + lead > plan.time[-1]
        m[1:, after] = 0.0
        self.x_ref, self.xd_ref, self.xdd_ref = m[0], m[1], m[2]
        self.x_now = plan.task_motion(np.clip(times, plan.time[0], plan.time[-1]), 0)[0]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SingularityWarning)
            dyn = robot.inverse_dynamics(m[0], m[1], m[2], xddd=m[3], fast=False)
        self.q_ref, self.qd_ref = np.unwrap(dyn.q_a, axis=0), dyn.qd_a
        # the plan's efforts, linear between its samples (a non-finite one reaches the motors' check)
        self.tau_ref = np.stack([np.interp(ta, plan.time, c) for c in plan.tau.T], axis=-1)
        self.modes = [md.name for md in robot.description.assembly_modes] or [None]
        self.q_filter = _Filter(period, cutoff, self.q_ref[0])
        self.x_filter = _Filter(period, cutoff, self.x_now[0])
        self.d = robot.dof
        self.issue = ""  # why the last effort is not finite, where the law can tell
        ratio = robot.singularities(self.x_ref)["type2"]
        self.w_observe = np.clip((ratio - OBSERVE_ZERO) / (OBSERVE_FULL - OBSERVE_ZERO), 0.0, 1.0)

    def pose(self, k, q_m):
        """x from the direct geometry of q_m in the assembly mode nearest the reference at t_k."""
        best = None
        for mode in self.modes:
            try:
                _, x = self.robot.direct_geometry(q_m, assembly=mode)
            except InputError:  # not assembled in that mode
                continue
            if np.all(np.isfinite(x)) and (
                best is None or np.linalg.norm(x - self.x_now[k]) < np.linalg.norm(best - self.x_now[k])
            ):
                best = x
        return best

    def effort(self, k, q_m):
        qd = self.q_filter(q_m)
        if self.kind is RobotControllerKind.FEEDFORWARD:
            return self.tau_ref[k]
        e = self.q_ref[k] - (q_m + qd * self.lead)
        joint_pd = self.tau_ref[k] + self.kp * e + self.kd * (self.qd_ref[k] - qd)
        w = self.w_observe[k]
        if self.kind is RobotControllerKind.JOINT_PD:
            return joint_pd
        if w == 0.0:
            return self.tau_ref[k]
        tau = self._computed_torque(k, q_m)
        return tau if w == 1.0 else w * tau + (1.0 - w) * self.tau_ref[k]

    def _computed_torque(self, k, q_m):
        x = self.pose(k, q_m)
        if x is None:
            self.issue = ": the measured joints assemble in none of the assembly modes"
            return np.full(self.d, np.nan)
        xd = self.x_filter(x)
        xp = x + xd * self.lead
        a = (
            self.xdd_ref[k]
            + 2.0 * self.zeta * self.wn * (self.xd_ref[k] - xd)
            + self.wn**2 * (self.x_ref[k] - xp)
        )
        try:
            return crossing_effort(self.robot, xp, xd, a)[0]
        except InputError:  # the predicted pose is out of the nominal robot's reach
            self.issue = f": its predicted pose {np.round(xp, 5)} m is out of the nominal robot's reach"
            return np.full(self.d, np.nan)


def crossing_effort(robot, x, xd, a, *, ratio_full: float = CROSSING_RATIO_FULL):
    """(tau (d,), a' (d,)): the nominal model's efforts at pose x, rate xd and the commanded
    acceleration a (d,) blended near a Type 2 singularity into the nearest one with zero crossing
    residual (module docstring): a' = w a + (1 - w) a*, a* = a - rho(a) g / |g|^2, w = r / ratio_full
    (r the Hadamard ratio of Phi_p at x), so rho(a') = w rho(a); a' = a where r >= ratio_full.
    IDM and rho are affine in a: one stacked call at a, a + e_1, .., a + e_d gives both."""
    d = robot.dof
    acc = a + np.vstack([np.zeros(d), np.eye(d)])  # a, a + e_1, .., a + e_d
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SingularityWarning)
        dyn = robot.inverse_dynamics(np.tile(x, (d + 1, 1)), np.tile(xd, (d + 1, 1)), acc, fast=False)
        a2 = np.array(a, dtype=float)
        r = float(dyn.type2[0])
        if r < ratio_full and np.isfinite(dyn.residual[0]):
            rho = dyn.residual
            g = rho[1:] - rho[0]
            a_star = a - rho[0] * g / (g @ g)
            w = r / ratio_full
            a2 = w * a + (1.0 - w) * a_star
        J = (dyn.tau[1:] - dyn.tau[0]).T  # d tau / d a (d, d)
        tau = dyn.tau[0] + J @ (a2 - a)
        if not np.all(np.isfinite(tau)):  # on the singularity: its limit at a2
            tau = robot.inverse_dynamics(x, xd, a2, fast=False).tau
    return tau, a2


def control_robot(
    robot,
    plan,
    *,
    controller: RobotControllerKind | str = RobotControllerKind.COMPUTED_TORQUE,
    seed: int | None = 0,
    rate_hz: float = 1000.0,
    delay_periods: int = 1,
    encoder_bits: int = 16,
    timestep: float = DEFAULT_TIMESTEP,
    kp: float = 200.0,
    kd: float = 5.0,
    wn: float = 40.0,
    zeta: float = 1.0,
    velocity_cutoff_hz: float = 200.0,
    tolerance: float = 5e-3,
) -> RobotControlResult:
    """Run ``plan`` of ``robot`` in closed loop in MuJoCo on a perturbed robot (module docstring).

    Parameters
    ----------
    robot : Robot or path
        The nominal robot (the controller's model).
    plan : RobotPlan
        From :func:`~decoupled_rrr.planning.robot_plans.plan_robot`.
    controller : RobotControllerKind or its value
    seed : int or None
        The perturbation (:func:`perturbed_description`); None runs the nominal robot.
    rate_hz, delay_periods, encoder_bits
        Controller rate (Hz), delay (periods), encoder resolution (bits per revolution).
    timestep : float
        MuJoCo's RK4 step (s); rate_hz * timestep must divide 1.
    kp, kd : float
        Joint PD gains (N m/rad, N m s/rad), ``joint_pd``.
    wn, zeta : float
        Task-space natural frequency (rad/s) and damping of ``computed_torque``.
    velocity_cutoff_hz : float
        The velocity filter's cut-off (Hz).
    tolerance : float
        Largest |P - P_plan| of a successful run (m).

    Returns
    -------
    RobotControlResult
    """
    mujoco = import_mujoco()
    kind = RobotControllerKind(controller)
    robot = as_robot(robot)
    for name, v in (
        ("kp", kp),
        ("kd", kd),
        ("wn", wn),
        ("zeta", zeta),
        ("velocity_cutoff_hz", velocity_cutoff_hz),
    ):
        if not (math.isfinite(v) and v >= 0):
            raise InputError(f"control_robot: {name} must be a finite number >= 0, got {v}")
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise InputError(f"control_robot: rate_hz must be a positive number of Hz, got {rate_hz}")
    period = 1.0 / rate_hz
    sub = round(period / timestep)
    if sub < 1 or abs(sub * timestep - period) > 1e-12:
        raise InputError(f"rate_hz * timestep must divide 1: {rate_hz:g} Hz with a {timestep:g} s step")
    t0 = float(plan.time[0])
    K = int(round((plan.time[-1] - t0) / period)) + 1
    times = t0 + period * np.arange(K)
    lead = (delay_periods + 0.5) * period
    law = _Controller(kind, robot, plan, times, lead, period, (kp, kd, wn, zeta, velocity_cutoff_hz))
    plant = robot if seed is None else type(robot)(perturbed_description(robot.description, seed))
    model = compiled_robot_model(
        build_robot_mjcf(plant, pose=plan.x[0], timestep=timestep, integrator=Integrator.RK4)
    )
    data = mujoco.MjData(model)
    index = mujoco_index(model, plant)
    robot_assembled_state(model, data, plant, index, plan.x[0], plan.xd[0])
    data.time = t0
    qa_pos = index.qpos[plant.model.tree.actuated]
    res = 2.0 * math.pi / 2**encoder_bits
    lo, hi = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    limited = model.actuator_ctrllimited.astype(bool)
    warned, warn0 = warning_counter(data), None
    warn0 = warned()
    q_rows = np.full((K, model.nq), np.nan)
    tau = np.full((K, robot.dof), np.nan)
    pending = [law.tau_ref[0].copy()] * delay_periods  # before the first computed effort: the plan's
    failure = ""
    for k in range(K):
        q_rows[k] = data.qpos
        q_m = np.round(data.qpos[qa_pos] / res) * res
        pending.append(np.asarray(law.effort(k, q_m), dtype=float))
        u = pending.pop(0)
        if not np.all(np.isfinite(u)):
            failure = f"the {kind.value} effort is not finite at t = {times[k]:.4g} s{law.issue}"
            break
        u = np.where(limited, np.clip(u, lo, hi), u)
        tau[k] = u
        data.ctrl[:] = u
        for _ in range(sub):
            mujoco.mj_step(model, data)
        if warned() > warn0 or not np.all(np.isfinite(data.qpos)):
            failure = f"MuJoCo diverged at t = {data.time:.4g} s"
            break
    ok = np.isfinite(q_rows).all(-1)
    x = np.full((K, robot.dof), np.nan)
    x[ok] = plant.model.task(q_rows[ok])
    x_plan = law.x_now
    err = np.linalg.norm(x[:, :2] - x_plan[:, :2], axis=-1)
    peak = float(np.max(err)) if ok.all() and not failure else math.inf
    crossed = False
    names = [
        j for j, _ in (robot.description.assembly_modes[0].signs if robot.description.assembly_modes else ())
    ]
    if ok.all() and not failure:
        if names:
            made = np.sign(plant.model.mode_sines(q_rows[-1:], names))[0]
            want = np.sign(robot.model.mode_sines(robot.inverse_geometry(plan.x[-1:]), names))[0]
            crossed = bool(np.all(made == want))
        else:
            crossed = True
        if not crossed:
            failure = "the assembly mode at the end is not the plan's"
        elif peak > tolerance:
            failure = f"the task point left the plan by {peak:.3g} m, more than {tolerance:g} m"
    peak_tau = np.nanmax(np.abs(tau), axis=0) if np.isfinite(tau).any() else np.full(robot.dof, np.nan)
    return RobotControlResult(
        controller=kind,
        time=times,
        x=x,
        x_planned=x_plan,
        tau=tau,
        crossed=crossed,
        peak_task_error=peak,
        peak_effort=peak_tau,
        failure=failure,
        seed=seed,
    )
