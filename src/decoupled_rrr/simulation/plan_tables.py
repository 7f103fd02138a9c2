"""What every closed-loop run of one plan under one set of conditions shares, computed once per process.

:func:`~decoupled_rrr.simulation.closed_loop.run_closed_loop` tabulates the plan at its control
instants t_k = t_0 + k T and the controller's reference at the aim instants t_k + (d + 1/2) T
(:func:`~decoupled_rrr.simulation.control.make_reference`); a study runs the same plan and conditions
on hundreds of robots, so :func:`~decoupled_rrr.simulation.plan_tables.plan_tables` keeps these
tables (read-only) per plan, designs and conditions: each run then builds only its own robot.
"""

from __future__ import annotations

import dataclasses
import hashlib
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..design import Design
from ..trajectory import Trajectory
from .conditions import Conditions
from .control import Reference, make_reference
from .reference import torque_interpolant
from .result import planned_mode_flips
from .settings import Interpolation

__all__ = ["PlanTables", "plan_tables", "CACHE_SIZE"]

CACHE_SIZE = 32
"""Tables kept per process: plans x conditions of one worker's share (an envelope of 2 plans x 12
conditions has 24)."""


@dataclass(frozen=True)
class PlanTables:
    """The tables of a plan under conditions (arrays read-only: the runs share them).

    Attributes
    ----------
    t_k : ndarray, shape (M,)
        The control instants (s).
    reference : Reference
        The controller's reference at the aim instants t_k + (d + 1/2) T, in its model of the robot.
    x_ref : ndarray, shape (M, 3)
        The plan's pose at t_k in the nominal design (m, m, rad).
    pending : tuple
        The d torques (each a list of 3, N m) pending when the run starts: the plan's at t_0 + (j + 1/2) T.
    flips : tuple
        The plan's planned flips of the platform's and the five-bar's assembly modes
        (:func:`~decoupled_rrr.simulation.result.planned_mode_flips`).
    """

    t_k: np.ndarray
    reference: Reference
    x_ref: np.ndarray
    pending: tuple
    flips: tuple


_CACHE: dict = {}


def plan_tables(
    design: Design,
    own: Design,
    trajectory: Trajectory,
    tau: np.ndarray,
    conditions: Conditions,
    periods: int,
    *,
    check: Callable[[Design, Trajectory, Conditions], None],
) -> PlanTables:
    """The :class:`~decoupled_rrr.simulation.plan_tables.PlanTables` of a plan (``trajectory``, its
    torques ``tau`` (N, 3), N m) under ``conditions`` for ``periods`` control periods, the reference
    in the controller's model ``own`` (``design`` the nominal one). Cached on the plan's numbers, the
    designs and the conditions; on a miss ``check(design, trajectory, conditions)`` runs first (it
    raises for conditions that cannot be served, and nothing is kept)."""
    tr, c = trajectory, conditions
    h = hashlib.blake2b(digest_size=16)
    for a in (tr.time, tr.x, tr.xd, tr.xdd, tau):
        h.update(np.ascontiguousarray(a, dtype=float).tobytes())
    key = (design, own, h.hexdigest(), c, int(periods))
    hit = _CACHE.get(key)
    if hit is not None:
        return hit
    check(design, tr, c)
    T, d = c.period, c.delay_periods
    t_k = tr.time[0] + T * np.arange(periods)
    tau_of = torque_interpolant(tr.time, tau, Interpolation.CUBIC)
    ref = make_reference(own, tr, tau_of, t_k + (d + 0.5) * T)
    x_ref = make_reference(design, tr, tau_of, t_k).x
    for a in (t_k, x_ref, *(getattr(ref, f.name) for f in dataclasses.fields(ref))):
        if isinstance(a, np.ndarray):
            a.flags.writeable = False
    pending = tuple(tau_of(np.array([tr.time[0] + (j + 0.5) * T]))[0].tolist() for j in range(d))
    tables = PlanTables(t_k, ref, x_ref, pending, planned_mode_flips(design, tr))
    if len(_CACHE) >= CACHE_SIZE:
        _CACHE.pop(next(iter(_CACHE)))
    _CACHE[key] = tables
    return tables
