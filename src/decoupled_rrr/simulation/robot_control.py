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
* ``computed_torque``: x_m, the estimate of the task pose from q_m (:func:`estimate_pose`: one
  damped Gauss-Newton step on the nominal inverse geometry from the previous estimate moved by the
  plan's step, so that the branch is chosen by continuity), xd_m its filtered backward
  difference, x_p = x_m + xd_m L, and

      a   = xdd_ref(t_a) + 2 zeta wn (xd_ref(t_a) - xd_m) + wn^2 (x_ref(t_a) - x_p)
      tau = IDM(x_ref, xd_ref, a')     (the nominal model along the reference, robot_law.ReferenceModel)

  with a' = a away from a Type 2 singularity. Near one (the Hadamard ratio r of Phi_p at x_ref
  below ``CROSSING_RATIO_FULL``), the crossing residual rho(a) = v_p^T Q_p (Eq. 9's condition
  t_s^T w = 0 in the general model, zero where the robot crosses with finite efforts) is affine in
  a; a* = a - rho(a) g / |g|^2 (g its gradient in a) is the nearest acceleration with rho = 0, and
  a' = w a + (1 - w) a*, w = r / CROSSING_RATIO_FULL: the law gives up, linearly, the part of its
  feedback along the direction it cannot push in, as :class:`.control.Controller` does for the
  paper's robot. IDM is affine in a, so one batched call of the general model at xdd_ref,
  xdd_ref + e_1, .., xdd_ref + e_d along the whole reference gives tau, d tau / d a, rho and g
  at every control instant before the run (:func:`reference_model`; :func:`crossing_effort` is
  the same law at a measured pose).

  The model is taken at the reference, not at the estimate, because near the singularity the
  estimate is not the pose: on a robot whose lengths are off by 0.5 mm, the nominal inverse
  geometry's fold (where the two assembly modes merge) is not the robot's, and the estimate along
  t_s is off by centimetres there (measured on the Scherbot crossing plan: up to 4e-2 m at the
  crossing, 2-3e-3 m at ratio 0.5, against 2e-5 m from the encoders' quantum alone).

  Where the reference itself is near the singularity (its ratio below ``OBSERVE_FULL``), the
  feedback's component along t_s (the unit t_s at x_ref) is scaled by w_obs, linearly from 1 at
  ``OBSERVE_FULL`` to 0 at ``OBSERVE_ZERO`` and below:

      a = xdd_ref + (I - (1 - w_obs) t t^T) (2 zeta wn (xd_ref - xd_m) + wn^2 (x_ref - x_p))

  The estimate's error along t_s there would command accelerations the motors cannot give; across
  t_s (along the aligned links of the Scherbot) the pose is seen and the motors push, so the
  feedback stays. Across the crossing the controller is the plan's motion along t_s and computed
  torque across it.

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
from .conditions import POINT_RESOLUTION
from .filters import FilteredDifference
from .mjcf_robot import as_robot, build_robot_mjcf, compiled_robot_model, mujoco_index
from .recording import warning_counter
from .robot_kkt import robot_assembled_state
from .robot_law import CROSSING_RATIO_FULL, crossing_effort, estimate_pose, reference_model
from .settings import DEFAULT_TIMESTEP, Integrator, import_mujoco

__all__ = [
    "RobotControllerKind",
    "RobotControlResult",
    "perturbed_description",
    "control_robot",
    "CROSSING_RATIO_FULL",
    "crossing_effort",
    "estimate_pose",
    "reference_model",
]

OBSERVE_FULL = 0.4
OBSERVE_ZERO = 0.2
"""Hadamard ratios of Phi_p along the reference between which computed torque gives up, linearly,
its feedback along t_s (all of it at OBSERVE_ZERO and below, none at OBSERVE_FULL and above):
near a Type 2 singularity the nominal model's estimate of the task point of a perturbed robot is off
along t_s by far more than the encoders' quantum (module docstring). Measured on
``examples/scherbot_crossing.toml``, seeds 0..4, with the earlier estimate (the closed-form direct
geometry in the assembly mode nearest the reference): blending into the joint PD instead crossed 0
of 5 (the PD cannot hold the mechanism's free mode at the singularity); into the feedforward over
ratios 0.05..0.15 1 of 5, 0.1..0.2 3 of 5, 0.15..0.3 and 0.2..0.4 4 of 5 (the defaults); the
projection alone, without this blend, 0 of 5. With :func:`estimate_pose` (seeds 0..4), blending
all of the law into the plan's efforts: 0.2..0.4 crossed 5 of 5 (peak |P - P_plan| 2.7-7.6 mm),
0.1..0.25 5 of 5 (2.9-9.6 mm), 0.03..0.1 5 of 5 but 8-20 mm off; and with the model along the
reference 299 of 300 (one robot stalled on the singularity, its mode changing three times, the
feedback across t_s being off too); giving up only the feedback along t_s: every one of 8 (that
one among them) once, 1.7-10 mm."""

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
    mode_flips : int
        Changes of the assembly mode (of the signs of the file's assembly-mode sines) between
        consecutive control instants.
    final_task_error : float
        |P - P_plan| at the last instant (m); inf when the run stopped early.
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
    mode_flips: int = 0
    final_task_error: float = math.inf

    @property
    def succeeded(self) -> bool:
        """True if the run reached its end with no failure (``failure`` empty)."""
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


def perturbed_description(
    description,
    seed: int,
    *,
    mass_error: float = MASS_SPREAD,
    inertia_error: float = MASS_SPREAD,
    length_error: float = LENGTH_SPREAD,
):
    """A copy of a robot description with every body's mass scaled by 1 + mass_error u and its
    inertia by 1 + inertia_error u (u uniform in +-1, one draw per body: the body scaled as a whole
    when the two errors are equal) and every slender link's length changed by u' length_error m
    (u' uniform in +-1; its ``end`` point moved along the link, its centre of mass kept), drawn from
    ``numpy.random.default_rng(seed)``. Other bodies' points (the base's motor axes, a platform's
    joints) are kept. Defaults: +-``MASS_SPREAD``, +-``LENGTH_SPREAD`` m."""
    rng = np.random.default_rng(seed)
    bodies = []
    for b in description.bodies:
        u = rng.uniform(-1.0, 1.0)
        change = {"mass": b.mass * (1.0 + mass_error * u), "inertia": b.inertia * (1.0 + inertia_error * u)}
        if b.length is not None:
            L = b.length + length_error * rng.uniform(-1.0, 1.0)
            change["length"] = L
            change["points"] = tuple((n, (L, 0.0) if n == "end" else p) for n, p in b.points)
        bodies.append(dataclasses.replace(b, **change))
    return dataclasses.replace(description, bodies=tuple(bodies))


class _Controller:
    def __init__(
        self, kind, robot, plan, times, lead, period, gains, sensed=(), ratio_full=CROSSING_RATIO_FULL
    ):
        self.kind, self.robot, self.lead, self.sensed = kind, robot, lead, tuple(sensed)
        self.ratio_full = ratio_full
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
        self.q_filter = FilteredDifference(period, cutoff, self.q_ref[0])
        self.x_filter = FilteredDifference(period, cutoff, self.x_now[0])
        self.d = robot.dof
        self.period, self.x_est = period, None
        self.issue = ""  # why the last effort is not finite, where the law can tell
        ratio = robot.singularities(self.x_ref)["type2"]
        if kind is RobotControllerKind.COMPUTED_TORQUE:
            self.model = reference_model(robot, self.x_ref, self.xd_ref, self.xdd_ref)
        t_s = robot.singularities(self.x_ref)["t_s"]
        self.t_hat = t_s / np.linalg.norm(t_s, axis=-1, keepdims=True)
        self.w_observe = np.clip((ratio - OBSERVE_ZERO) / (OBSERVE_FULL - OBSERVE_ZERO), 0.0, 1.0)
        if self.sensed:  # the sensed coordinates keep the pose observable along t_s: all the feedback
            self.w_observe[:] = 1.0

    def pose(self, k, q_m, x_m=None):
        """x at t_k from the encoders (:func:`estimate_pose`), from the prediction x_est + the plan's
        step over the period; None where the prediction is out of the nominal robot's reach."""
        if self.x_est is None:  # the start: at rest on the plan
            self.x_est = self.x_now[0].copy()
        step = self.x_now[k] - self.x_now[k - 1] if k else 0.0
        try:
            self.x_est = estimate_pose(self.robot, q_m, self.x_est + step, sensed=self.sensed, x_m=x_m)
        except InputError:
            return None
        return self.x_est

    def effort(self, k, q_m, x_m=None):
        qd = self.q_filter(q_m)
        if self.kind is RobotControllerKind.COMPUTED_TORQUE:  # the estimate sees every sample
            self._x = self.pose(k, q_m, x_m)
            self._xd = None if self._x is None else self.x_filter(self._x)
        if self.kind is RobotControllerKind.FEEDFORWARD:
            return self.tau_ref[k]
        e = self.q_ref[k] - (q_m + qd * self.lead)
        joint_pd = self.tau_ref[k] + self.kp * e + self.kd * (self.qd_ref[k] - qd)
        if self.kind is RobotControllerKind.JOINT_PD:
            return joint_pd
        return self._computed_torque(k, q_m)

    def _computed_torque(self, k, q_m):
        x, xd = self._x, self._xd
        w = self.w_observe[k]
        if x is None:
            if w == 0.0:  # no feedback used: the model at the reference
                return self.model.effort(k, self.xdd_ref[k], ratio_full=self.ratio_full)
            self.issue = ": the estimated pose left the nominal robot's reach"
            return np.full(self.d, np.nan)
        xp = x + xd * self.lead
        feedback = 2.0 * self.zeta * self.wn * (self.xd_ref[k] - xd) + self.wn**2 * (self.x_ref[k] - xp)
        if w < 1.0:  # along t_s only the share w of the feedback
            t = self.t_hat[k]
            feedback = feedback - (1.0 - w) * t * (t @ feedback)
        if self.sensed:  # the estimate is the pose: the model at it (as control.Controller)
            return crossing_effort(
                self.robot, xp, xd, self.xdd_ref[k] + feedback, ratio_full=self.ratio_full
            )[0]
        return self.model.effort(k, self.xdd_ref[k] + feedback, ratio_full=self.ratio_full)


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
    mass_error: float = MASS_SPREAD,
    inertia_error: float = MASS_SPREAD,
    length_error: float = LENGTH_SPREAD,
    task_sensors=(),
    crossing_ratio: float = CROSSING_RATIO_FULL,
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
    mass_error, inertia_error, length_error : float
        The perturbation's spreads (relative, relative, m; :func:`perturbed_description`).
    task_sensors : sequence of int
        Indices of task coordinates measured too: phi (2, the paper's platform sensor) quantised as
        the encoders, x and y (0, 1, a sensor on the task point) to ``POINT_RESOLUTION`` m (the
        paper's sensor on C). ``computed_torque``'s estimate fits them with the encoders
        (:func:`estimate_pose`), keeps all its feedback along t_s and takes the model at the estimate
        (:func:`crossing_effort`) rather than along the reference. Without one, a task angle that
        the encoders cannot see near a Type 2 singularity runs open loop along t_s there: on
        ``examples/decoupled_3rrr_fivebar_crossing.toml`` (the reference within 0.007 of leg 3's
        singularity, smallest singular value of Phi_p, for 0.7 s between its two crossings) phi
        drifts by radians, as it does with the paper's controller without its platform sensor.
    crossing_ratio : float
        The Hadamard ratio of Phi_p below which ``computed_torque`` blends its acceleration into the
        crossing condition's (``CROSSING_RATIO_FULL``; robot_law). On that plan the reference stays
        below 0.1 for 1 s (0.48-1.46 s, near leg 3's singularity between its crossings), and with the
        platform sensor 0.1 gave 7.6-9.6 mm at the five-bar's crossing (seeds 0..7 and the nominal
        robot), 0.03 0.9-1.7 mm, peak efforts 20-90 N m (the plan's 15).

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
    if not (math.isfinite(crossing_ratio) and 0.0 < crossing_ratio <= 1.0):
        raise InputError(f"control_robot: crossing_ratio must be a number in (0, 1], got {crossing_ratio}")
    sensed = tuple(int(i) for i in task_sensors)
    if any(not 0 <= i < robot.dof for i in sensed) or len(set(sensed)) < len(sensed):
        raise InputError(
            f"control_robot: task_sensors must be distinct task coordinate indices in 0..{robot.dof - 1}, "
            f"got {list(task_sensors)}"
        )
    law = _Controller(
        kind, robot, plan, times, lead, period, (kp, kd, wn, zeta, velocity_cutoff_hz), sensed, crossing_ratio
    )
    plant = (
        robot
        if seed is None
        else type(robot)(
            perturbed_description(
                robot.description,
                seed,
                mass_error=mass_error,
                inertia_error=inertia_error,
                length_error=length_error,
            )
        )
    )
    model = compiled_robot_model(
        build_robot_mjcf(plant, pose=plan.x[0], timestep=timestep, integrator=Integrator.RK4)
    )
    data = mujoco.MjData(model)
    index = mujoco_index(model, plant)
    robot_assembled_state(model, data, plant, index, plan.x[0], plan.xd[0])
    data.time = t0
    qa_pos = index.qpos[plant.model.tree.actuated]
    res = 2.0 * math.pi / 2**encoder_bits
    quantum = np.array([res if i == 2 else POINT_RESOLUTION for i in sensed])  # phi as the encoders; x, y (m)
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
        x_m = (
            np.round(plant.model.task(data.qpos[None])[0, list(sensed)] / quantum) * quantum
            if sensed
            else None
        )
        pending.append(np.asarray(law.effort(k, q_m, x_m), dtype=float))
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
    stopped = bool(failure)  # a non-finite effort or MuJoCo's divergence ended the run
    ok = np.isfinite(q_rows).all(-1)
    x = np.full((K, robot.dof), np.nan)
    x[ok] = plant.model.task(q_rows[ok])
    x_plan = law.x_now
    err = np.linalg.norm(x[:, :2] - x_plan[:, :2], axis=-1)
    peak = float(np.max(err)) if ok.all() and not failure else math.inf
    crossed, flips = False, 0
    names = [
        j for j, _ in (robot.description.assembly_modes[0].signs if robot.description.assembly_modes else ())
    ]
    if names and ok.any():
        signs = np.sign(plant.model.mode_sines(q_rows[ok], names))
        flips = int(np.any(signs[1:] != signs[:-1], axis=-1).sum())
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
        mode_flips=flips,
        final_task_error=float(err[-1]) if ok.all() and not stopped else math.inf,
    )
