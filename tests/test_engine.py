"""The default run at the engine's pace (issue 13): each RK4 stage's torque from MuJoCo's own
control table and the steps in its rollout, the same run as the control callback's."""

from __future__ import annotations

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from decoupled_rrr import simulation as sim  # noqa: E402
from decoupled_rrr.design import PAPER_DESIGN  # noqa: E402
from decoupled_rrr.planning import Method, plan_paper  # noqa: E402
from decoupled_rrr.simulation import engine, run  # noqa: E402


@pytest.fixture(scope="module")
def case2_601():
    """Case 2 on 601 samples (a coarser grid than the shared ``case2``)."""
    return plan_paper(method=Method.CROSSING, samples=601)


def _both(monkeypatch, plan, **kw):
    tr, dy = plan.trajectory, plan.dynamics
    go = lambda: sim.simulate(PAPER_DESIGN, tr, dy.tau, q_ref=dy.q, qd_ref=dy.qd, qdd_ref=dy.qdd, **kw)  # noqa: E731
    table = go()
    with monkeypatch.context() as m:
        m.setattr(run, "_table_run", lambda setup: False)  # the control callback, 4 Python calls a step
        callback = go()
    return table, callback


@pytest.mark.parametrize(
    "kw",
    [
        {},
        {"dt": 5e-4},
        {"integrator": sim.Integrator.IMPLICITFAST},
        {"interpolation": sim.Interpolation.LINEAR, "torque_limit": 1.0},
    ],
    ids=["default", "coarse-step", "implicitfast", "linear-clipped"],
)
def test_the_table_run_is_the_callback_run(monkeypatch, case2_601, kw):
    table, callback = _both(monkeypatch, case2_601, **kw)
    assert len(table.time) == len(callback.time)
    np.testing.assert_allclose(table.q, callback.q, rtol=0, atol=1e-8)
    np.testing.assert_allclose(table.phi, callback.phi, rtol=0, atol=1e-8)
    np.testing.assert_allclose(table.tau_applied, callback.tau_applied, rtol=1e-12, atol=1e-12)
    assert table.peak_phi_error == pytest.approx(callback.peak_phi_error, rel=1e-5, abs=1e-9)
    assert table.crossings_made == callback.crossings_made
    assert mujoco.get_mjcb_control() is None


def test_the_engine_reads_each_stages_torque_from_the_table():
    """With the table filled, MuJoCo's own read of the control (mj_readCtrl at a stage's time) is the
    half-step torque of that instant, across a chunk boundary."""
    chunk, dt = 8, 1e-3
    model = sim.load_model(PAPER_DESIGN, timestep=dt, ctrl_table=chunk)
    data = mujoco.MjData(model)
    assert model.actuator_history[0, 0] == engine.table_samples(chunk)
    n = 3 * chunk + 5
    half = 0.5 * dt * np.arange(2 * n + 1)
    table = np.column_stack([np.sin(7 * half), np.cos(5 * half), half**2])
    reads = []
    out = np.zeros(1)

    def control(m, d):  # called by the engine at every stage; records what the motors read
        reads.append((d.time, [float(mujoco.mj_readCtrl(m, d, i, d.time, out, 1)[0]) for i in range(m.nu)]))

    previous = mujoco.get_mjcb_control()
    mujoco.set_mjcb_control(control)
    try:
        rec = engine.record_with_table(model, data, table, dt, False, chunk=chunk)
    finally:
        mujoco.set_mjcb_control(previous)
    assert rec is not None and rec.completed and rec.qpos.shape == (n + 1, model.nq)
    t = np.array([r[0] for r in reads])
    got = np.array([r[1] for r in reads])
    assert len(t) == 4 * n + 1  # RK4: four stages a step, and the final state's forward pass
    expect = table[np.rint(t / (0.5 * dt)).astype(int)]
    np.testing.assert_allclose(got, expect, rtol=0, atol=1e-12)
