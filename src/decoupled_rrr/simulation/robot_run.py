"""MuJoCo driven by the model's efforts: any robot from its file along a task motion.

:func:`simulate_robot` checks the general model against MuJoCo in the time domain: the model's
inverse dynamics (:meth:`~decoupled_rrr.robots.Robot.inverse_dynamics`, gravity and friction
included) gives the motors' efforts, MuJoCo integrates the robot of
:func:`.mjcf_robot.build_robot_mjcf` under them, and the task motion it makes is compared with the
one asked for.

The run, step by step:

1. the motion x(t) (samples of x, xd, xdd) is the C2 quintic Hermite through them (as
   :func:`.run.simulate` follows a plan), evaluated on the half-step grid t0 + k dt / 2: RK4's
   stages fall on it (t, t + dt/2, t + dt/2, t + dt), so each stage gets the model's effort at its
   own instant, exact for the interpolated motion (no interpolation of the torque itself);
2. the model is assembled at x(t0) (joint values from the inverse geometry, rates from MuJoCo's
   Jacobians) and stepped by ``mj_step`` with MuJoCo's control callback setting, at every stage,

       tau = tau_model(t) + kp (q_a,ref(t) - q_a) + kd (qd_a,ref(t) - qd_a)

   (the PD on the actuated joints about the planned joint motion only when ``feedback=(kp, kd)``
   is given; the plain feedforward otherwise), clipped by the motors' ``ctrlrange``;
3. the task coordinates the run made are the file's f(q) of MuJoCo's joint values (the ``task``
   site's ``framepos`` sensor equals them to rounding), the closure error the distance of each
   connect's two sites.

Why a PD at all: a robot can be open-loop unstable about its motion. The Scherbot under gravity is
(issue 23): a mode of its linearisation about the motion grows at about 8/s. Measured on the
2 s motions of ``tests/test_robots_mujoco.py``: the feedforward alone, exact to rounding at every
RK4 stage, keeps P within 1.3e-5 m, but its error grows 2200-fold from 1 s to 2 s (e^(7.7 t)), so
a longer motion, or efforts exact to only 1e-8, leaves the path; the joint PD of that test
(200 N m/rad, 5 N m s/rad) holds P within 1e-10 m. The 3-RRRs (horizontal) need none (1e-12 ..
6e-10 m, 1e-10 .. 1.3e-8 rad open loop). ``docs/robots.md`` has the table.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .. import checks
from ..display import html_table, numbers, short_repr
from ..errors import InputError
from .mjcf_robot import as_robot, build_robot_mjcf, compiled_robot_model, mujoco_index
from .recording import record
from .reference import Hermite
from .robot_kkt import robot_assembled_state
from .run import step_count
from .settings import DEFAULT_TIMESTEP, Integrator, import_mujoco

if TYPE_CHECKING:
    import os

    from numpy.typing import ArrayLike

    from ..robots.robot import Robot

__all__ = ["simulate_robot", "RobotSimulation"]


@dataclass(frozen=True, repr=False)
class RobotSimulation:
    """A robot from its file driven in MuJoCo (:func:`simulate_robot`); rows k = 0..n are the step
    instants t_k = t0 + k dt (NaN after a divergence).

    Attributes
    ----------
    robot : str
        The robot's name.
    time : ndarray, shape (n + 1,)
        s.
    x, x_planned : ndarray, shape (n + 1, d)
        The task coordinates made and asked for (m, m[, rad]), in the file's order.
    q_a, q_a_planned : ndarray, shape (n + 1, d)
        The actuated joints made and planned (rad or m).
    tau : ndarray, shape (n + 1, d)
        The efforts applied at each step's start (N m or N), feedforward plus feedback, clipped.
    tau_model : ndarray, shape (n + 1, d)
        The model's efforts there (the feedforward).
    closure_error : ndarray, shape (n + 1,)
        The largest distance between a connect's two sites (m).
    feedback : tuple of float or None
        (kp, kd) of the PD on the actuated joints (N m/rad, N m s/rad), or None.
    timestep : float
        s.
    completed : bool
        Every step was made (MuJoCo did not stop on a diverging state).
    wall_seconds : float
        Wall time of the stepping.
    """

    robot: str
    time: np.ndarray
    x: np.ndarray
    x_planned: np.ndarray
    q_a: np.ndarray
    q_a_planned: np.ndarray
    tau: np.ndarray
    tau_model: np.ndarray
    closure_error: np.ndarray
    feedback: tuple | None
    timestep: float
    completed: bool
    wall_seconds: float

    @property
    def position_error(self) -> np.ndarray:
        """|P made - P asked| (n + 1,), m: the task point's distance to its plan."""
        return np.linalg.norm(self.x[:, :2] - self.x_planned[:, :2], axis=-1)

    @property
    def angle_error(self) -> np.ndarray | None:
        """|phi made - phi asked| (n + 1,), rad (3-DOF robots; None for a five-bar)."""
        return None if self.x.shape[1] < 3 else np.abs(self.x[:, 2] - self.x_planned[:, 2])

    @property
    def peak_position_error(self) -> float:
        """max |P - P_plan| (m); inf when the run did not complete."""
        return float(np.max(self.position_error)) if self.completed else math.inf

    @property
    def peak_angle_error(self) -> float | None:
        """max |phi - phi_plan| (rad), None for a five-bar; inf when the run did not complete."""
        e = self.angle_error
        if e is None:
            return None
        return float(np.max(e)) if self.completed else math.inf

    def summary(self) -> dict:
        """The run in JSON-ready numbers (SI units)."""
        return {
            "robot": self.robot,
            "completed": self.completed,
            "peak_position_error": self.peak_position_error,
            "peak_angle_error": self.peak_angle_error,
            "peak_closure_error": float(np.nanmax(self.closure_error)),
            "peak_tau": np.nanmax(np.abs(self.tau), axis=0).tolist(),
            "feedback": None if self.feedback is None else {"kp": self.feedback[0], "kd": self.feedback[1]},
            "timestep": self.timestep,
            "steps": len(self.time) - 1,
            "wall_seconds": self.wall_seconds,
        }

    def _rows(self):
        rows = [
            ("robot", self.robot),
            ("steps", f"{len(self.time) - 1} of {self.timestep:g} s"),
            ("completed", str(self.completed)),
            ("peak |P - P_plan|", numbers([self.peak_position_error], "m")),
        ]
        if self.peak_angle_error is not None:
            rows.append(("peak |phi - phi_plan|", numbers([self.peak_angle_error], "rad")))
        rows.append(("peak closure error", numbers([float(np.nanmax(self.closure_error))], "m")))
        fb = (
            "none (feedforward)"
            if self.feedback is None
            else f"kp {self.feedback[0]:g}, kd {self.feedback[1]:g}"
        )
        rows.append(("joint PD", fb))
        return rows

    def __repr__(self) -> str:
        return short_repr("RobotSimulation", [], "; ".join(f"{k} = {v}" for k, v in self._rows()))

    def _repr_html_(self) -> str:
        return html_table("RobotSimulation", self._rows())


def _checked_feedback(feedback):
    if feedback is None:
        return None
    try:
        kp, kd = (float(v) for v in feedback)
    except (TypeError, ValueError):
        raise InputError(f"feedback must be (kp, kd), two numbers, got {feedback!r}") from None
    if not (math.isfinite(kp) and math.isfinite(kd) and kp >= 0 and kd >= 0):
        raise InputError(f"feedback gains must be finite and >= 0, got kp = {kp}, kd = {kd}")
    return kp, kd


def simulate_robot(
    robot: Robot | str | os.PathLike,
    time: ArrayLike,
    x: ArrayLike,
    xd: ArrayLike,
    xdd: ArrayLike,
    *,
    feedback: tuple[float, float] | None = None,
    dt: float | None = None,
    working: str | None = None,
    torque_limit: float | None = None,
    progress: bool = False,
    max_steps: int | None = None,
) -> RobotSimulation:
    """Drive the MuJoCo model of ``robot`` with its model's efforts along a task motion.

    Parameters
    ----------
    robot : Robot or path
        From :func:`~decoupled_rrr.robots.load_robot`, or a robot file's path.
    time : array_like, shape (N,)
        Sample times, strictly increasing (s), N >= 2.
    x, xd, xdd : array_like, shape (N, d)
        The task motion (m, m[, rad]), its rate and acceleration at the samples.
    feedback : (float, float), optional
        (kp, kd): a PD on the actuated joints about the planned joint motion (N m/rad, N m s/rad;
        N/m, N s/m for a prismatic joint), added to the model's efforts.
    dt : float, optional
        MuJoCo time step (s), default :data:`~.settings.DEFAULT_TIMESTEP`.
    working : str, optional
        The working mode (default the file's).
    torque_limit : float, optional
        |tau| limit of every motor (N m or N), in place of the file's ``effort_limit``.
    progress : bool
        A progress bar on stderr.
    max_steps : int, optional
        Most MuJoCo steps (default :data:`.run.MAX_STEPS`).

    Returns
    -------
    RobotSimulation

    Raises
    ------
    InputError
        Malformed motion, or a motion on which the model's efforts are not finite (a Type 1
        singularity, or a Type 2 one it does not cross with finite efforts).
    """
    mujoco = import_mujoco()
    robot = as_robot(robot)
    fb = _checked_feedback(feedback)
    dt = DEFAULT_TIMESTEP if dt is None else float(dt)
    if not (dt > 0 and math.isfinite(dt)):
        raise InputError(f"time step must be a positive number of seconds, got {dt}")
    t = np.asarray(time, dtype=float)
    if t.ndim != 1 or len(t) < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise InputError("time must be at least 2 finite, strictly increasing sample times (s)")
    X, Xd, Xdd = (checks.samples(n, v, robot.dof) for n, v in (("x", x), ("xd", xd), ("xdd", xdd)))
    for name, v in (("x", X), ("xd", Xd), ("xdd", Xdd)):
        if v.shape != (len(t), robot.dof):
            raise InputError(f"{name} must have shape ({len(t)}, {robot.dof}), got {v.shape}")
    n = step_count(float(t[0]), float(t[-1]), dt, max_steps)
    if n < 1:
        raise InputError(f"the motion lasts {t[-1] - t[0]:g} s, less than one time step of {dt:g} s")
    h = 0.5 * dt
    motion = Hermite(t, X, Xd, Xdd)
    th = float(t[0]) + h * np.arange(2 * n + 2)
    ref = [motion(th, k) for k in range(3)]
    dyn = robot.inverse_dynamics(*ref, working=working)
    if not np.all(np.isfinite(dyn.tau)):
        k = int(np.argmax(~np.isfinite(dyn.tau).all(-1)))
        raise InputError(
            f"the model's efforts are not finite at t = {th[k]:g} s of the motion (a singularity it "
            "cannot cross with finite efforts): simulate a motion the model can follow"
        )
    table, qr, qdr = dyn.tau, dyn.q_a, dyn.qd_a
    model = compiled_robot_model(
        build_robot_mjcf(
            robot,
            pose=X[0],
            working=working,
            torque_limit=torque_limit,
            timestep=dt,
            integrator=Integrator.RK4,
        )
    )
    data = mujoco.MjData(model)
    index = mujoco_index(model, robot)
    robot_assembled_state(model, data, robot, index, X[0], Xd[0], working=working)
    data.time = float(t[0])
    t0, last, act = float(t[0]), len(table) - 1, index.actuated
    qa_pos = index.qpos[robot.model.tree.actuated]

    if fb is None:

        def control(m, d):
            d.ctrl[:] = table[min(int((d.time - t0) / h + 0.5), last)]
    else:
        kp, kd = fb

        def control(m, d):
            j = min(int((d.time - t0) / h + 0.5), last)
            d.ctrl[:] = table[j] + kp * (qr[j] - d.qpos[qa_pos]) + kd * (qdr[j] - d.qvel[act])

    rec = record(model, data, n, progress, control=control)
    q = rec.qpos[:, index.qpos]
    ok = np.isfinite(q).all(-1)
    x_made = np.full((n + 1, robot.dof), np.nan)
    closure = np.full(n + 1, np.nan)
    x_made[ok] = robot.model.task(q[ok])
    phi = robot.model.closures(q[ok]).reshape(int(ok.sum()), -1, 2)
    closure[ok] = np.linalg.norm(phi, axis=-1).max(-1) if phi.shape[1] else 0.0
    j = np.arange(0, 2 * n + 1, 2)
    applied = table[j].copy()
    if fb is not None:
        applied += kp * (qr[j] - rec.qpos[:, qa_pos]) + kd * (qdr[j] - rec.qvel[:, act])
    lo, hi = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    limited = model.actuator_ctrllimited.astype(bool)
    applied = np.where(limited, np.clip(applied, lo, hi), applied)
    return RobotSimulation(
        robot=robot.name,
        time=t0 + dt * np.arange(n + 1),
        x=x_made,
        x_planned=ref[0][j],
        q_a=q[:, robot.model.tree.actuated],
        q_a_planned=qr[j],
        tau=applied,
        tau_model=table[j],
        closure_error=closure,
        feedback=fb,
        timestep=dt,
        completed=rec.completed,
        wall_seconds=rec.wall,
    )
