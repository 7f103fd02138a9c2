"""A simulation folder read back as the :class:`~.result.SimulationResult` that was written.

``decoupled-rrr simulate`` (and :func:`decoupled_rrr.formats.plans.write_simulation`) writes a
simulation folder: ``simulation.csv``, one row per MuJoCo step, and a ``summary.json`` of kind
``"simulation"`` whose ``"simulation"`` entry is :func:`~.result.simulation_summary` of the run.
:func:`read_simulation_folder` reads both back into a :class:`~.result.SimulationResult` (its
``details`` that entry); :func:`simulated_plan` reads the plan it simulated
(:func:`~decoupled_rrr.formats.plans.read_plan`).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .. import checks
from ..design import Design
from ..errors import InputError
from ..formats.folders import FolderKind, folder_kind, read_summary
from ..formats.plans import find_simulation, read_plan, read_simulation
from ..formats.simulation_csv import SIMULATION_COLUMNS
from ..planning.plan import Plan
from .result import SimulationResult

if TYPE_CHECKING:
    import os

__all__ = ["read_simulation_folder", "simulated_plan"]


def _csv_of(folder: Path) -> Path:
    """The ``simulation.csv`` of a simulation folder (or of a plan folder written before issue 16)."""
    kind = folder_kind(folder)
    csv = find_simulation(folder) if kind in (FolderKind.SIMULATION, FolderKind.PLAN) else None
    if csv is None or csv.parent != folder:
        raise InputError(
            f"{folder} is not a simulation folder (simulation.csv and a summary.json of kind 'simulation', "
            "what decoupled-rrr simulate writes)"
        )
    return csv


def read_simulation_folder(folder: str | os.PathLike) -> SimulationResult:
    """The run of a simulation folder as a :class:`~.result.SimulationResult`.

    Its arrays are the columns of ``simulation.csv``
    (:data:`~decoupled_rrr.formats.simulation_csv.SIMULATION_COLUMNS`): time (N,) s, C (N, 2) m,
    phi and phi_error (N,) rad, q (N, 3) rad, closure_error (N,) m, sigma (N,), tau_applied (N, 3)
    N m; its peaks and verdict are those of the ``"simulation"`` entry of
    ``summary.json``, which is also its ``details``. Raises :class:`InputError` naming the file.
    """
    folder = Path(folder)
    csv = _csv_of(folder)
    cols = read_simulation(csv)
    missing = [c for c in SIMULATION_COLUMNS if c not in cols]
    if missing:
        raise InputError(f"{csv}: not a simulation CSV (no {', '.join(missing)})")
    where = folder / "summary.json"
    sim = read_summary(folder).get("simulation")
    if not isinstance(sim, dict):
        raise InputError(f"{where} has no 'simulation' entry (an object): not a simulation's summary")
    try:
        peaks = [checks.number(k, sim[k]) for k in ("peak_phi_error", "peak_closure_error")]
        made = sim["crossings_made"]
    except (KeyError, InputError) as exc:
        raise InputError(
            f"{where}: simulation.{exc} (peak_phi_error, peak_closure_error, crossings_made)"
        ) from None

    def stack(*names):
        return np.column_stack([cols[n] for n in names])

    return SimulationResult(
        time=cols["time_s"],
        q=stack("q11_rad", "q12_rad", "q13_rad"),
        phi=cols["phi_rad"],
        C=stack("x_m", "y_m"),
        closure_error=cols["closure_error_m"],
        tau_applied=stack("tau1_Nm", "tau2_Nm", "tau3_Nm"),
        phi_error=cols["phi_error_rad"],
        sigma=cols["sigma"],
        peak_phi_error=peaks[0],
        peak_closure_error=peaks[1],
        crossings_made=bool(made),
        details=dict(sim),
    )


def simulated_plan(folder: str | os.PathLike, *, design: Design | None = None) -> Plan:
    """The plan that the run in the simulation folder ``folder`` simulated, read back
    (:func:`~decoupled_rrr.formats.plans.read_plan`; ``design`` as there): the folder its summary
    names, else the folder holding it (``DIR/simulation/``), else ``folder`` itself (a plan folder
    written before issue 16, its run at its top)."""
    folder = Path(folder)
    sim = read_summary(folder).get("simulation") or {}
    named = sim.get("plan") if isinstance(sim, dict) else None
    for candidate in (Path(named) if isinstance(named, str) else None, folder.parent, folder):
        if candidate is not None and folder_kind(candidate) == FolderKind.PLAN:
            return read_plan(candidate, design=design)
    raise InputError(
        f"{folder}: cannot find the plan it simulated (no plan folder at {named or folder.parent})"
    )
