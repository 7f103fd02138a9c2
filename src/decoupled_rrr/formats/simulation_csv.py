"""``simulation.csv`` of a plan folder: a simulation's samples, one row per MuJoCo step (SI units,
radians; the headers carry their unit, :mod:`.units`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .trajectory_csv import write_csv_table

if TYPE_CHECKING:
    import os
    from typing import Any

__all__ = ["SIMULATION_COLUMNS", "write_simulation_csv"]

SIMULATION_COLUMNS = (
    "time_s",
    "x_m",
    "y_m",
    "phi_rad",
    "phi_error_rad",
    "q11_rad",
    "q12_rad",
    "q13_rad",
    "closure_error_m",
    "sigma",
    "tau1_Nm",
    "tau2_Nm",
    "tau3_Nm",
)
"""Before issue 16: t, x, y, phi, phi_error, q1..q3, closure_error, sigma, tau1..tau3
(:data:`~.units.ALIASES`)."""


def write_simulation_csv(path: str | os.PathLike, result: Any) -> None:
    """Write a simulation's samples as CSV (atomically): one row per MuJoCo step.

    ``result`` is a :class:`~decoupled_rrr.simulation.SimulationResult`; the columns are
    :data:`SIMULATION_COLUMNS` (``tau*_Nm``: the torque applied, after any limit).
    """
    table = np.column_stack(
        [
            result.time,
            result.C,
            result.phi,
            result.phi_error,
            result.q,
            result.closure_error,
            result.sigma,
            result.tau_applied,
        ]
    )
    write_csv_table(path, SIMULATION_COLUMNS, table)
