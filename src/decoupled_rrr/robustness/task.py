"""One Dask task of the study: a few seeds of one plan under one controller, as table columns
(:func:`~decoupled_rrr.robustness.task.run_part` for the paper robot,
:func:`~decoupled_rrr.robustness.task.run_robot_part` for a robot from its file)."""

from __future__ import annotations

import functools
import time as _time
from typing import TYPE_CHECKING, Any

import numpy as np

from ..simulation.settings import RUN_FIELDS

if TYPE_CHECKING:
    from collections.abc import Sequence

    from numpy.typing import ArrayLike

    from ..design import Design
    from ..simulation.calibration import CalibrationSpec
    from ..simulation.conditions import Conditions, ControllerSpec
    from ..trajectory import Trajectory
    from .spec import RobotConditions

__all__ = [
    "RUN_COLUMNS",
    "PART_COLUMNS",
    "run_part",
    "run_robot_part",
    "ROBOT_GOAL_TOLERANCE",
    "robot_run_options",
    "calibrate_block",
]

ROBOT_GOAL_TOLERANCE = 5e-3
"""|P - P_plan| (m) at the plan's end below which a run of a robot from its file succeeds (with its
crossings made as planned), as ``closed_loop.GOAL_TOLERANCE`` is the paper robot's in phi."""

RUN_COLUMNS = ("seed", "rng_seed", *RUN_FIELDS, "calibrated")
"""Per-run columns of a part (``runs.parquet`` adds plan, controller and kind in front): crossings_* and
platform_flips count leg 3's crossings (flips of the platform's mode sigma), fivebar_* the five-bar's
(flips of mu); ``*_made`` the planned flips made in order, ``*_flips`` every flip made; ``peak_C_error``
and ``final_C_error`` the peak |C - C_plan| and final |C - C_goal| (m) of the point C (a robot from its
file: of its task point, and ``*_phi_error`` of its task angle, :func:`run_robot_part`); ``calibrated``:
the controller used the model identified on its robot (``--calibrate``)."""

PART_COLUMNS = RUN_COLUMNS + ("time", "phi_error")
"""A part's columns: :data:`RUN_COLUMNS`, then each run's control instants (s) and |phi - phi_ref|
(rad) there, as list cells of shape (M_r,)."""


@functools.lru_cache(maxsize=64)
def _calibrated(design, conditions, calibration, seed: int):
    """The calibration of one robot (deterministic in its arguments): once per process for every plan and
    controller of a seed that the process runs."""
    from ..simulation.calibration import calibrate

    return calibrate(design, conditions, calibration, seed=seed)


def calibrate_block(
    design: Design, conditions: Conditions, calibration: CalibrationSpec, rng_seeds: Sequence[int]
) -> tuple:
    """The calibrations (:class:`~decoupled_rrr.simulation.calibration.CalibratedModel`, one per seed of
    ``rng_seeds``) of one block of robots: one Dask task that every plan's and controller's part of
    those seeds takes as its input, so that each robot is calibrated once per study (a cache per worker
    process calibrated it again for each controller whose part ran in another process)."""
    return tuple(_calibrated(design, conditions, calibration, int(seed)) for seed in rng_seeds)


def run_part(
    design: Design,
    trajectory: Trajectory,
    tau: ArrayLike,
    controller: ControllerSpec,
    conditions: Conditions,
    seeds: Sequence[int],
    rng_seeds: Sequence[int],
    calibration: CalibrationSpec | None = None,
    models: Sequence | None = None,
) -> dict:
    """Closed-loop runs of one plan and controller, one per seed.

    Parameters
    ----------
    design : Design
        The nominal robot (each run perturbs it from its own seed).
    trajectory : Trajectory
        The plan's samples: time (N,), x, xd, xdd, xddd (N, 3).
    tau : ndarray, shape (N, 3)
        The planned torques (N m).
    controller : ControllerSpec
    conditions : Conditions
    seeds : sequence of int
        Seed indices of the runs (0-based within the plan and controller).
    rng_seeds : sequence of int
        The runs' seeds (``run_closed_loop(..., seed=)``), same length.
    calibration : CalibrationSpec, optional
        Calibrate each run's robot first (:func:`~decoupled_rrr.simulation.calibration.calibrate`, the
        same for every plan and controller of a seed) and give the controller the identified model.
    models : sequence of CalibratedModel, optional
        The robots' calibrations already made
        (:func:`~decoupled_rrr.robustness.task.calibrate_block`, one per seed, in order): used instead
        of calibrating here.

    Returns
    -------
    dict
        :data:`PART_COLUMNS` as lists of equal length, and ``seconds`` (wall time of the runs).
    """
    from ..simulation.closed_loop import run_closed_loop

    tic = _time.perf_counter()
    cols: dict[str, Any] = {c: [] for c in PART_COLUMNS}
    if models is not None and len(models) != len(rng_seeds):
        raise ValueError(f"run_part: {len(models)} calibrations for {len(rng_seeds)} seeds")
    for i, (index, seed) in enumerate(zip(seeds, rng_seeds, strict=True)):
        if models is not None:
            model = models[i]
        else:
            model = None if calibration is None else _calibrated(design, conditions, calibration, int(seed))
        r = run_closed_loop(design, trajectory, tau, controller, conditions, seed=int(seed), calibrated=model)
        values = {
            "seed": int(index),
            "rng_seed": int(seed),
            "success": bool(r.success),
            "crossings_made": int(r.crossings_made),
            "crossings_planned": int(r.crossings_planned),
            "fivebar_made": int(r.fivebar_made),
            "fivebar_planned": int(r.fivebar_planned),
            "platform_flips": int(r.platform_flips),
            "fivebar_flips": int(r.fivebar_flips),
            "peak_phi_error": float(r.peak_phi_error),
            "final_phi_error": float(r.final_phi_error),
            "peak_C_error": float(r.peak_C_error),
            "final_C_error": float(r.final_C_error),
            "peak_tau": float(r.peak_tau),
            "saturated_fraction": float(r.saturated_fraction),
            "reason": str(r.reason),
            "calibrated": model is not None,
            "time": np.asarray(r.time, dtype=np.float64),
            "phi_error": np.abs(
                np.asarray(r.phi, dtype=np.float64) - np.asarray(r.phi_ref, dtype=np.float64)
            ),
        }
        for c in PART_COLUMNS:
            cols[c].append(values[c])
    cols["seconds"] = _time.perf_counter() - tic
    return cols


def robot_run_options(
    controller: ControllerSpec, conditions: Conditions, robot: RobotConditions | None = None
) -> dict:
    """The keyword options of :func:`~decoupled_rrr.simulation.robot_control.control_robot` that a
    study's controller and conditions give: the kind and gains (kp, kd, wn, zeta,
    velocity_cutoff_hz), the rate, delay, encoders, physics step, the spreads of mass, inertia
    and length, and ``robot``'s task sensors (as indices of x, y, phi) and crossing ratio (default:
    :class:`~decoupled_rrr.robustness.spec.RobotConditions`'s). The robot's friction and effort
    limits are its file's."""
    from .spec import TASK_COORDINATES, RobotConditions

    robot = RobotConditions() if robot is None else robot
    return {
        "controller": controller.kind.value,
        "rate_hz": conditions.rate_hz,
        "delay_periods": conditions.delay_periods,
        "encoder_bits": conditions.encoder_bits,
        "timestep": conditions.timestep,
        "kp": controller.kp,
        "kd": controller.kd,
        "wn": controller.wn,
        "zeta": controller.zeta,
        "velocity_cutoff_hz": controller.velocity_cutoff_hz,
        "mass_error": conditions.mass_error,
        "inertia_error": conditions.inertia_error,
        "length_error": conditions.length_error,
        "task_sensors": tuple(TASK_COORDINATES.index(c) for c in robot.task_sensors),
        "crossing_ratio": robot.crossing_ratio,
    }


def run_robot_part(
    robot_file: str,
    plan,
    controller: ControllerSpec,
    conditions: Conditions,
    seeds: Sequence[int],
    rng_seeds: Sequence[int],
    crossings_planned: int,
    robot_conditions: RobotConditions | None = None,
) -> dict:
    """Closed-loop runs of one plan of a robot from its file and one controller, one per seed
    (:func:`~decoupled_rrr.simulation.robot_control.control_robot`), as the columns of
    :func:`run_part`.

    Parameters
    ----------
    robot_file : str
        The plan folder's ``robot.toml`` (the nominal robot; each run perturbs it from its seed).
    plan : RobotPlan
        The plan read back from its folder (:class:`~decoupled_rrr.planning.robot_result.RobotPlan`).
    controller, conditions, seeds, rng_seeds
        As :func:`run_part`'s (:func:`robot_run_options`).
    crossings_planned : int
        The plan's Type 2 crossings (each changes the assembly mode).
    robot_conditions : RobotConditions, optional
        ``[conditions]``'s ``task_sensors`` and ``crossing_ratio`` (:func:`robot_run_options`).

    Returns
    -------
    dict
        :data:`PART_COLUMNS`, with: ``crossings_made`` the planned crossings made (all or none:
        the assembly mode ends as planned after exactly as many changes as planned),
        ``platform_flips`` every change of the assembly mode, the ``fivebar_*`` columns 0,
        ``calibrated`` False, ``peak_C_error`` and ``final_C_error`` the peak and final error
        |P - P_plan| (m) of the task point P (the paper robot's C), ``phi_error`` its series (m),
        ``peak_phi_error`` and ``final_phi_error`` the peak and final |phi - phi_plan| (rad) of a
        3-DOF robot's task angle (NaN for a 2-DOF robot, which has none; inf, as the task point's,
        when the run stopped early), ``peak_tau``
        the largest effort in size (N m or N), ``saturated_fraction`` the fraction of instants with an
        effort at its file's limit;
        ``success`` when the crossings are made and the final error is below
        :data:`ROBOT_GOAL_TOLERANCE`. And ``seconds``.
    """
    import math

    from ..robots import load_robot
    from ..simulation.robot_control import control_robot

    tic = _time.perf_counter()
    robot = load_robot(robot_file)
    limit = np.array([j.effort_limit for j in robot.description.actuated], dtype=float)
    options = robot_run_options(controller, conditions, robot_conditions)
    cols: dict[str, Any] = {c: [] for c in PART_COLUMNS}
    for index, seed in zip(seeds, rng_seeds, strict=True):
        r = control_robot(robot, plan, seed=int(seed), tolerance=math.inf, **options)
        made = r.crossed and r.mode_flips == crossings_planned
        stopped = not math.isfinite(r.final_task_error)
        reasons = [r.failure] if r.failure else []
        if not stopped and not made:
            reasons.append(f"{r.mode_flips} change(s) of the assembly mode, {crossings_planned} planned")
        if not stopped and not r.final_task_error < ROBOT_GOAL_TOLERANCE:
            reasons.append(
                f"|P - P_plan| = {r.final_task_error:.3g} m at the end (tolerance {ROBOT_GOAL_TOLERANCE} m)"
            )
        applied = r.tau[np.isfinite(r.tau).all(-1)]
        err = r.task_error
        peak_phi, final_phi = _phi_errors(r, stopped)
        values = {
            "seed": int(index),
            "rng_seed": int(seed),
            "success": not reasons,
            "crossings_made": crossings_planned if made else 0,
            "crossings_planned": int(crossings_planned),
            "fivebar_made": 0,
            "fivebar_planned": 0,
            "platform_flips": int(r.mode_flips),
            "fivebar_flips": 0,
            "peak_phi_error": peak_phi,  # rad; NaN for a 2-DOF robot (no task angle)
            "final_phi_error": final_phi,
            "peak_C_error": float(r.peak_task_error),  # m: the task point P, the paper robot's C
            "final_C_error": float(r.final_task_error),
            "peak_tau": float(np.max(np.abs(applied))) if len(applied) else math.nan,
            "saturated_fraction": float(np.mean(np.any(np.abs(applied) >= limit * (1 - 1e-12), axis=-1)))
            if len(applied)
            else 0.0,
            "reason": "; ".join(reasons),
            "calibrated": False,  # calibration is the paper robot's (refused for a robot's study)
            "time": np.asarray(r.time[np.isfinite(err)], dtype=np.float64),
            "phi_error": np.asarray(err[np.isfinite(err)], dtype=np.float64),
        }
        for c in PART_COLUMNS:
            cols[c].append(values[c])
    cols["seconds"] = _time.perf_counter() - tic
    return cols


def _phi_errors(run, stopped: bool) -> tuple[float, float]:
    """The peak and final |phi - phi_plan| (rad, wrapped) of a robot run
    (:class:`~decoupled_rrr.simulation.robot_control.RobotControlResult`): NaN for a 2-DOF robot, inf
    (as its task point's) when the run stopped early."""
    import math

    if run.x.shape[1] < 3:
        return math.nan, math.nan
    if stopped or not np.isfinite(run.peak_task_error):
        return math.inf, math.inf
    e = np.abs(np.angle(np.exp(1j * (run.x[:, 2] - run.x_planned[:, 2]))))
    return float(np.max(e)), float(e[-1])
