"""Drive the MuJoCo model with a plan's torques: :func:`simulate` and its steps.

A run is four steps, each a function: the set-up (:func:`_set_up`: inputs checked, the step grid,
the torque source and the reference), the model assembled at the plan's start (:func:`_start`),
the stepping loop of the chosen :class:`ControlHold` (:func:`_run_stage`, :func:`_run_step`,
recording with :func:`~.recording.record`, or for the default run with MuJoCo's control table and
``rollout``, :mod:`.engine`), and the outcome (:func:`_outcome`, measured by :func:`~.result.evaluate_run`).
"""

from __future__ import annotations

import copy
import dataclasses
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..design import Design
from ..errors import InputError
from ..trajectory import Trajectory
from .engine import CHUNK, record_with_table
from .kkt import assembled_state
from .mjcf import build_mjcf, compiled_model
from .recording import Recording, record
from .reference import (
    Hermite,
    Interpolant,
    checked_torques,
    feedback_torques,
    joint_reference,
    parse_feedback,
    torque_interpolant,
)
from .result import PlannedSamples, SimulationResult, evaluate_run, planned_mode_flips, run_timing
from .settings import (
    CROSSING_WINDOW,
    DEFAULT_TIMESTEP,
    PHI_TOLERANCE,
    ControlHold,
    Integrator,
    Interpolation,
    import_mujoco,
)

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from ..planning import Plan

__all__ = ["simulate", "MAX_STEPS", "step_count"]

MAX_STEPS = 5_000_000
"""Most MuJoCo steps a run may take unless ``max_steps`` raises it (each keeps about 0.5 kB of
recordings and tables: 5 million steps are about 2.5 GB)."""


@dataclass(frozen=True)
class _Setup:
    """A checked run: what drives it and what it is compared with.

    ``tau_of(t)`` is the planned torque (N m) at times t, shape t.shape + (3,) (``tau_of.grid`` on a
    uniform grid); ``motion`` the plan's quintic Hermite in time, columns the actuated joints q (rad)
    then the pose x (m, m, rad); ``lim`` the torque limit or inf; ``planned`` the plan on the step
    grid t_k = t_0 + k dt, k = 0..n.
    """

    dt: float
    fb: tuple[float, float] | None
    torque_limit: float | None
    lim: float
    interpolation: Interpolation
    hold: ControlHold
    tau_of: Interpolant
    motion: Hermite
    planned: PlannedSamples

    @property
    def time(self) -> np.ndarray:
        return self.planned.time

    def ref(self, t, nu: int = 0) -> np.ndarray:
        """The nu-th derivative of the actuated joints' reference at times t, shape t.shape + (3,)."""
        return self.motion(t, nu)[..., :3]


def step_count(t0: float, t1: float, dt: float, max_steps: int | None) -> int:
    """Steps of a run over [t0, t1], refused before anything is allocated when over the limit."""
    cap = MAX_STEPS if max_steps is None else max_steps
    steps = math.floor((t1 - t0) / dt + 1e-9)
    if steps > cap:
        raise InputError(
            f"the run needs {steps:,} MuJoCo steps ({t1 - t0:g} s at a time step of {dt:g} s), more than the "
            f"limit of {cap:,} (about {cap * 500 / 1e9:.2g} GB): use a larger time step (--dt), or raise the "
            "limit (--max-steps N, max_steps= in the API) if you have the memory"
        )
    return int(steps)


def _set_up(
    design,
    trajectory,
    tau,
    *,
    feedback,
    torque_limit,
    dt,
    q_ref,
    qd_ref,
    qdd_ref,
    interpolation,
    hold,
    max_steps=None,
) -> _Setup:
    """Check the inputs of :func:`simulate` (same names) and tabulate what the run follows."""
    fb = parse_feedback(feedback)
    dt = DEFAULT_TIMESTEP if dt is None else float(dt)
    if not (dt > 0 and math.isfinite(dt)):
        raise InputError(f"time step must be a positive number of seconds, got {dt}")
    tr = trajectory
    if len(tr) < 2:
        raise InputError("the trajectory needs at least 2 samples")
    n = step_count(float(tr.time[0]), float(tr.time[-1]), dt, max_steps)
    tau, torque_limit = checked_torques(tr, tau, torque_limit)
    interpolation = Interpolation(interpolation)
    hold = ControlHold(hold)
    q_ref, qd_ref, qdd_ref = joint_reference(design, tr, q_ref, qd_ref, qdd_ref)

    time = float(tr.time[0]) + dt * np.arange(n + 1)
    tau_of = torque_interpolant(tr.time, tau, interpolation)
    # q and the pose in one quintic, evaluated once on the step grid
    motion = Hermite(
        tr.time, *(np.concatenate(v, axis=1) for v in ((q_ref, tr.x), (qd_ref, tr.xd), (qdd_ref, tr.xdd)))
    )
    on_grid = motion.grid(float(tr.time[0]), dt, n + 1)
    return _Setup(
        dt=dt,
        fb=fb,
        torque_limit=torque_limit,
        lim=np.inf if torque_limit is None else torque_limit,
        interpolation=interpolation,
        hold=hold,
        tau_of=tau_of,
        motion=motion,
        planned=PlannedSamples(time=time, q=on_grid[:, :3], phi=on_grid[:, 5], C=on_grid[:, 3:5]),
    )


def _table_run(setup: _Setup) -> bool:
    """Whether the run takes each stage's torque from MuJoCo's control table (:mod:`.engine`): the
    default run (``ControlHold.STAGE`` without feedback), at the bare engine's pace."""
    return setup.hold is ControlHold.STAGE and setup.fb is None


def _start(design: Design, trajectory: Trajectory, setup: _Setup, integrator):
    """The model (built at the plan's first pose) and its data, assembled at the first state."""
    mujoco = import_mujoco()
    tr = trajectory
    # the compiled model itself, not load_model's copy (0.2-0.8 ms a run): the run only reads it,
    # and the replay after a divergence copies it before changing it
    model = compiled_model(
        build_mjcf(
            design,
            tr.x[0],
            torque_limit=setup.torque_limit,
            timestep=setup.dt,
            integrator=integrator,
            ctrl_table=CHUNK if _table_run(setup) else 0,
        )
    )
    data = mujoco.MjData(model)
    assembled_state(model, data, design, tr.x[0], tr.xd[0])
    data.time = float(tr.time[0])
    return model, data


def _run_step(model, data, setup: _Setup, progress) -> tuple[Recording, np.ndarray]:
    """mj_step loop with ctrl held over each step at the planned torque of its midpoint.

    Returns the recording and the applied torque of each step, shape (n + 1, 3) (N m).
    """
    s, time = setup, setup.time
    fb, lim = s.fb, s.lim
    n = len(time) - 1
    tau_ff = s.tau_of.grid(float(time[0]) + 0.5 * s.dt, s.dt, n + 1)
    ctrl = data.ctrl
    if fb is None:
        held = np.clip(tau_ff, -lim, lim)

        def before_step(k):
            ctrl[:] = held[k]
    else:
        qr, qdr = s.planned.q, s.ref(time, 1)

        def before_step(k):
            ctrl[:] = np.clip(feedback_torques(tau_ff[k], qr[k], qdr[k], fb, data.qpos, data.qvel), -lim, lim)

    rec = record(model, data, n, progress, before_step)
    applied = (
        held if fb is None else np.clip(feedback_torques(tau_ff, qr, qdr, fb, rec.qpos, rec.qvel), -lim, lim)
    )
    applied[np.isnan(rec.qpos[:, 0])] = np.nan
    return rec, applied


def _run_stage(model, data, setup: _Setup, progress) -> tuple[Recording, np.ndarray]:
    """The torque set at every RK4 stage: from MuJoCo's control table without feedback
    (:mod:`.engine`), else by MuJoCo's control callback in an mj_step loop.

    The stage times of RK4 are t, t + dt/2, t + dt/2, t + dt, so the feedforward (and the
    feedback reference) is tabulated on the half-step grid, and the engine or the callback only
    looks it up. Returns the recording and the applied torque of each step, shape (n + 1, 3) (N m).
    """
    mujoco = import_mujoco()
    s, time = setup, setup.time
    fb, lim = s.fb, s.lim
    n = len(time) - 1
    t0 = float(time[0])
    h = 0.5 * s.dt
    table = s.tau_of.grid(t0, h, 2 * n + 2)
    if fb is not None:
        th = t0 + h * np.arange(2 * n + 2)
        qr, qdr = s.ref(th), s.ref(th, 1)
    last = len(table) - 1

    if fb is None:  # the callback runs at every RK4 stage: keep it a table look-up
        clipped = table if math.isinf(lim) else np.clip(table, -lim, lim)
        if _table_run(s):
            spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
            start, warm = np.empty(mujoco.mj_stateSize(model, spec)), data.qacc_warmstart.copy()
            mujoco.mj_getState(model, data, start, spec)
            rec = record_with_table(model, data, clipped, s.dt, progress)
            if rec is not None:
                return rec, clipped[0 : 2 * n + 1 : 2]
            # MuJoCo warned of a diverging state: replay with the callback (fresh data, the table
            # off: with no delay the motors read ctrl) so that the run stops where MuJoCo did
            model = copy.copy(model)
            data = mujoco.MjData(model)
            model.actuator_delay[:] = 0.0
            mujoco.mj_setState(model, data, start, spec)
            data.qacc_warmstart[:] = warm

        def control(m, d):
            d.ctrl[:] = clipped[min(int((d.time - t0) / h + 0.5), last)]
    else:

        def control(m, d):
            j = min(int((d.time - t0) / h + 0.5), last)
            d.ctrl[:] = np.clip(feedback_torques(table[j], qr[j], qdr[j], fb, d.qpos, d.qvel), -lim, lim)

    rec = record(model, data, n, progress, control=control)
    # torque at the step instants t_k (the first RK4 stage), recomputed from the recorded states
    j = np.arange(0, 2 * n + 1, 2)
    applied = np.clip(
        feedback_torques(
            table[j], None if fb is None else qr[j], None if fb is None else qdr[j], fb, rec.qpos, rec.qvel
        ),
        -lim,
        lim,
    )
    return rec, applied


def _outcome(
    design, trajectory, setup: _Setup, integrator, rec: Recording, applied, *, phi_tolerance, crossing_window
) -> SimulationResult:
    """The :class:`SimulationResult` of a run: its settings, and the comparison with the plan."""
    s = setup
    settings = {
        "timestep": s.dt,
        "integrator": Integrator(integrator).value,
        "interpolation": s.interpolation.value,
        "hold": s.hold.value,
        **run_timing(rec, s.time),
        "feedback": None if s.fb is None else {"kp": s.fb[0], "kd": s.fb[1]},
        "torque_limit": s.torque_limit,
    }
    platform_flips, fivebar_flips = planned_mode_flips(design, trajectory)
    return evaluate_run(
        s.planned,
        rec,
        applied,
        planned_flips=platform_flips,
        planned_fivebar_flips=fivebar_flips,
        torque_limit=s.torque_limit,
        phi_tolerance=phi_tolerance,
        crossing_window=crossing_window,
        settings=settings,
    )


def _design_difference(a: Design, b: Design) -> str:
    """The fields where design ``a`` (given) differs from ``b`` (the plan's), for a message."""
    diff = [
        f"{f.name} {getattr(a, f.name)} given, {getattr(b, f.name)} in the plan's"
        for f in dataclasses.fields(Design)
        if f.compare and getattr(a, f.name) != getattr(b, f.name)
    ]
    return ", ".join(diff[:4]) + (f" and {len(diff) - 4} more" if len(diff) > 4 else "")


def _from_plan(plan, design: Design | None, refs):
    """(design, trajectory, tau, (q_ref, qd_ref, qdd_ref)) of a :class:`~decoupled_rrr.planning.Plan`
    (one a plan folder was read back as, :func:`~decoupled_rrr.formats.plans.read_plan`, included);
    ``design``, if given, must be the plan's own (refused in one line otherwise)."""
    from ..planning.plan import Plan

    if not isinstance(plan, Plan):
        raise InputError(
            "simulate takes a Plan (planning.plan_motion, or a plan folder read by formats.plans.read_plan), "
            f"or (design, trajectory, tau); got {type(plan).__name__}"
        )
    own, where = plan.design, "the plan"
    tr, tau, motion = (
        plan.trajectory,
        plan.dynamics.tau,
        (plan.dynamics.q, plan.dynamics.qd, plan.dynamics.qdd),
    )
    if design is not None and own is not None and design != own:
        raise InputError(
            f"the design given is not the one {where} was made for ({_design_difference(design, own)}): "
            "simulate the plan alone, or plan the motion for this design"
        )
    refs = tuple(r if r is not None else m for r, m in zip(refs, motion, strict=True))
    return own if own is not None else design, tr, tau, refs


def _inputs(plan, trajectory, tau, design, refs):
    """What :func:`simulate` was given, as (design, trajectory, tau, (q_ref, qd_ref, qdd_ref))."""
    if isinstance(plan, Design) and isinstance(trajectory, Trajectory):
        if design is not None:
            raise InputError(
                "give the design once: simulate(design, trajectory, tau) or simulate(plan, design=...)"
            )
        if tau is None:
            raise InputError("simulate(design, trajectory, tau) needs the planned torques tau, shape (N, 3)")
        return plan, trajectory, tau, refs
    if isinstance(plan, Design):  # simulate(design, plan): the plan must have been made for that design
        if design is not None:
            raise InputError("give the design once: simulate(design, plan) or simulate(plan, design=...)")
        plan, trajectory, design = trajectory, None, plan
    if trajectory is not None or tau is not None:
        raise InputError("a plan carries its trajectory and torques: call simulate(plan) without them")
    return _from_plan(plan, design, refs)


def simulate(
    plan: Plan | Design,
    trajectory: Trajectory | None = None,
    tau: ArrayLike | None = None,
    *,
    design: Design | None = None,
    feedback: tuple[float, float] | None = None,
    torque_limit: float | None = None,
    dt: float | None = None,
    progress: bool = False,
    q_ref: ArrayLike | None = None,
    qd_ref: ArrayLike | None = None,
    qdd_ref: ArrayLike | None = None,
    integrator: Integrator = Integrator.RK4,
    interpolation: Interpolation = Interpolation.CUBIC,
    hold: ControlHold = ControlHold.STAGE,
    phi_tolerance: float = PHI_TOLERANCE,
    crossing_window: float = CROSSING_WINDOW,
    max_steps: int | None = None,
) -> SimulationResult:
    """Drive the MuJoCo model with a plan's torques and record what it does.

    Call it as ``simulate(plan)`` with a :class:`~decoupled_rrr.planning.Plan` (from
    ``plan_motion``) or a plan folder read by :func:`~decoupled_rrr.formats.plans.read_plan` (its
    trajectory, torques, joint reference and design), or as ``simulate(design, trajectory, tau)``.
    A design given with a plan (``simulate(plan, design=d)`` or ``simulate(d, plan)``) must be the
    plan's own: another is refused (:class:`InputError`, one line naming the fields that differ).

    Parameters
    ----------
    plan : Plan or Design
        The plan to simulate, or the design of a ``(design, trajectory, tau)`` call.
    trajectory : Trajectory
        The planned platform motion (its first sample is the start state); not with a plan.
    tau : array_like, shape (N, 3)
        Planned torques at the trajectory's samples (N m), e.g. ``inverse_dynamics(...).tau``.
        Infinite samples (Case 1 at a singular instant) need a ``torque_limit``. Not with a plan.
    design : Design, optional
        With a plan: checked to be the design the plan was made for (needed for a plan folder
        without ``design.toml``).
    feedback : (kp, kd), optional
        PD on q added to the feedforward: tau + kp (q_ref - q) + kd (qd_ref - qd), in N m/rad and
        N m s/rad, the same for the three actuators.
    torque_limit : float, optional
        |tau_i| <= torque_limit (N m) for the applied torque (planned samples are clipped before
        interpolation, the applied torque after the feedback), also written as the motors'
        ``ctrlrange``.
    dt : float, optional
        MuJoCo step (s); default :data:`DEFAULT_TIMESTEP`.
    progress : bool
        Show a tqdm progress bar.
    q_ref, qd_ref, qdd_ref : array_like, shape (N, 3), optional
        The plan's actuated motion (``inverse_dynamics(...).q, .qd, .qdd``), the reference of the
        feedback; a plan's own by default, else computed from the trajectory with the package's
        kinematics.
    integrator, interpolation, hold
        See :class:`Integrator`, :class:`Interpolation`, :class:`ControlHold`. ``ControlHold.STAGE``
        without feedback (the default) gives MuJoCo the torque of every stage in its control table
        and steps in its ``rollout`` (:mod:`.engine`); with feedback it installs a MuJoCo control
        callback for the duration of the call (restored afterwards): that is process-wide, so do
        not run two such simulations at once in threads of one process.
    phi_tolerance, crossing_window : float
        Thresholds of ``crossings_made`` (rad, s).
    max_steps : int, optional
        Most MuJoCo steps (default :data:`MAX_STEPS`); a longer run raises :class:`InputError`
        before anything is allocated.

    Returns
    -------
    SimulationResult
        Sampled at every step t_k = t_0 + k dt up to the trajectory's last instant.
    """
    import_mujoco()  # ImportError before any other check
    design, trajectory, tau, (q_ref, qd_ref, qdd_ref) = _inputs(
        plan, trajectory, tau, design, (q_ref, qd_ref, qdd_ref)
    )
    setup = _set_up(
        design,
        trajectory,
        tau,
        feedback=feedback,
        torque_limit=torque_limit,
        dt=dt,
        q_ref=q_ref,
        qd_ref=qd_ref,
        qdd_ref=qdd_ref,
        interpolation=interpolation,
        hold=hold,
        max_steps=max_steps,
    )
    model, data = _start(design, trajectory, setup, integrator)
    run = _run_stage if setup.hold is ControlHold.STAGE else _run_step
    rec, applied = run(model, data, setup, progress)
    return _outcome(
        design,
        trajectory,
        setup,
        integrator,
        rec,
        applied,
        phi_tolerance=phi_tolerance,
        crossing_window=crossing_window,
    )
