"""``simulation.csv`` of a plan folder: a simulation's samples, one row per MuJoCo step (SI units, radians)."""

from __future__ import annotations

import csv

import numpy as np

from .atomic import atomic_path

__all__ = ["SIMULATION_COLUMNS", "write_simulation_csv"]

SIMULATION_COLUMNS = ("t", "x", "y", "phi", "phi_error", "q1", "q2", "q3", "closure_error", "sigma", "tau1", "tau2",
                      "tau3")


def write_simulation_csv(path, result) -> None:
    """Write a simulation's samples as CSV (atomically): one row per MuJoCo step.

    ``result`` is a :class:`~decoupled_rrr.simulation.SimulationResult`; the columns are
    :data:`SIMULATION_COLUMNS`.
    """
    table = np.column_stack([result.time, result.C, result.phi, result.phi_error, result.q, result.closure_error,
                             result.sigma, result.tau_applied])
    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(SIMULATION_COLUMNS)
            w.writerows([repr(v) for v in row] for row in table.tolist())
