"""One Dask task of the study: a few seeds of one plan under one controller, as table columns."""

from __future__ import annotations

import functools
import time as _time
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Sequence

    from numpy.typing import ArrayLike

    from ..design import Design
    from ..simulation.calibration import CalibrationSpec
    from ..simulation.conditions import Conditions, ControllerSpec
    from ..trajectory import Trajectory

__all__ = ["RUN_COLUMNS", "PART_COLUMNS", "run_part"]

RUN_COLUMNS = (
    "seed",
    "rng_seed",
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
    "calibrated",
)
"""Per-run columns of a part (``runs.parquet`` adds plan, controller and kind in front): crossings_* and
platform_flips count leg 3's crossings (flips of the platform's mode sigma), fivebar_* the five-bar's
(flips of mu); ``*_made`` the planned flips made in order, ``*_flips`` every flip made; ``calibrated``:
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


def run_part(
    design: Design,
    trajectory: Trajectory,
    tau: ArrayLike,
    controller: ControllerSpec,
    conditions: Conditions,
    seeds: Sequence[int],
    rng_seeds: Sequence[int],
    calibration: CalibrationSpec | None = None,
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

    Returns
    -------
    dict
        :data:`PART_COLUMNS` as lists of equal length, and ``seconds`` (wall time of the runs).
    """
    from ..simulation.closed_loop import run_closed_loop

    tic = _time.perf_counter()
    cols: dict[str, Any] = {c: [] for c in PART_COLUMNS}
    for index, seed in zip(seeds, rng_seeds, strict=True):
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
            "peak_tau": float(r.peak_tau),
            "saturated_fraction": float(r.saturated_fraction),
            "reason": str(r.reason),
            "calibrated": calibration is not None,
            "time": np.asarray(r.time, dtype=np.float64),
            "phi_error": np.abs(
                np.asarray(r.phi, dtype=np.float64) - np.asarray(r.phi_ref, dtype=np.float64)
            ),
        }
        for c in PART_COLUMNS:
            cols[c].append(values[c])
    cols["seconds"] = _time.perf_counter() - tic
    return cols
