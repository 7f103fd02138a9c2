"""The closed loop's per-plan tables (simulation.plan_tables): kept once per plan and conditions,
read-only, and a run on them is the very run computed from scratch."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from decoupled_rrr.design import PAPER_DESIGN
from decoupled_rrr.errors import InputError
from decoupled_rrr.simulation import plan_tables as pt
from decoupled_rrr.simulation.closed_loop import run_closed_loop
from decoupled_rrr.simulation.conditions import Conditions, ControllerKind, ControllerSpec
from decoupled_rrr.simulation.plan_checks import check_plan_conditions

FIELDS = ("time", "phi", "phi_ref", "tau", "q", "C", "C_ref")


def _fields(r):
    return {f.name: getattr(r, f.name) for f in dataclasses.fields(r) if f.name != "wall_seconds"}


def test_a_run_on_cached_tables_is_the_run_from_scratch(case2):
    tr, tau = case2.trajectory, case2.dynamics.tau
    spec, c = ControllerSpec(kind=ControllerKind.COMPUTED_TORQUE), Conditions(rate_hz=500.0)
    pt._CACHE.clear()
    cold = _fields(run_closed_loop(PAPER_DESIGN, tr, tau, spec, c, seed=3))
    assert len(pt._CACHE) == 1
    warm = _fields(run_closed_loop(PAPER_DESIGN, tr, tau, spec, c, seed=3))
    assert len(pt._CACHE) == 1  # the same plan and conditions: no second entry
    for name, v in cold.items():
        if name in FIELDS:
            np.testing.assert_array_equal(warm[name], v, err_msg=name)  # the very doubles
        else:
            assert warm[name] == v or (v != v and warm[name] != warm[name]), name
    warm["phi_ref"][0] = 1.0  # a result's arrays are its own, not the shared tables
    (tables,) = pt._CACHE.values()
    assert tables.x_ref[0, 2] != 1.0
    with pytest.raises(ValueError, match="read-only"):
        tables.reference.tau[0, 0] = 0.0


def test_conditions_the_plan_cannot_take_are_refused_every_time_and_not_kept(case2):
    tr, tau = case2.trajectory, case2.dynamics.tau
    slow = Conditions(rate_hz=2.0, timestep=5e-4)
    pt._CACHE.clear()
    for _ in range(2):
        with pytest.raises(InputError, match="rate_hz = 2 Hz is too slow"):
            pt.plan_tables(PAPER_DESIGN, PAPER_DESIGN, tr, tau, slow, 10, check=check_plan_conditions)
    assert not pt._CACHE
