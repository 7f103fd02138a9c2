"""The time-varying LQR as C (``controller/``, kind ``lqr``; issue 25 item 4) against its Python step.

* fed the same seeded measurements at every control instant of the paper's Case 2 (through both of
  leg 3's singular instants), the C step gives the Python step's torques to 1e-12 N m, with the
  platform sensor, with the encoders only (the damped inverse), and with the sensor on C; on its
  Kalman filter (encoders only, 1 and 2 periods of delay) to 1e-14 of its correction;
* a closed-loop MuJoCo run with the C LQR gives the Python LQR's run (same robot, same seed);
* a lost sample is bridged by the encoder filter's prediction (the Python step fed it gives the same
  torque), too many in a row give the plan's torque and CROSSING_ERR_LOST;
* the plan file of an LQR round-trips through the library's reader; a bad one (a version it does not
  read, rows of the wrong size, missing rows) is refused in one line naming the line.
"""

from __future__ import annotations

import ctypes

import numpy as np
import pytest

from decoupled_rrr.design import PAPER_DESIGN
from decoupled_rrr.errors import InputError
from decoupled_rrr.simulation import c_controller as cc
from decoupled_rrr.simulation import closed_loop as cl
from decoupled_rrr.simulation import lqr
from decoupled_rrr.simulation.conditions import (
    Conditions,
    ControllerKind,
    ControllerSpec,
    LqrObserver,
    Sensor,
)
from decoupled_rrr.simulation.control import Controller, make_reference
from decoupled_rrr.simulation.plan_checks import run_periods
from decoupled_rrr.simulation.plan_file import read_plan_file
from decoupled_rrr.simulation.reference import torque_interpolant
from decoupled_rrr.simulation.settings import Interpolation

LQR = ControllerSpec(kind=ControllerKind.LQR)
KALMAN = ControllerSpec(kind=ControllerKind.LQR, lqr_observer=LqrObserver.KALMAN)
SENSORS = {
    "platform": (Sensor.ACTUATORS, Sensor.PLATFORM),
    "encoders": (Sensor.ACTUATORS,),
    "point": (Sensor.ACTUATORS, Sensor.PLATFORM, Sensor.POINT),
}


@pytest.fixture(scope="module")
def lib():
    lib = cc.library()
    if lib is None:
        pytest.skip("the C controller library is not built here (no compiler)")
    return lib


@pytest.fixture(scope="module")
def along_case2(case2):
    """Case 2's reference at the aim instants of every control period (default conditions) and t_a."""
    tr, c = case2.trajectory, Conditions()
    n = run_periods(tr, c)
    t_a = tr.time[0] + c.period * np.arange(n) + (c.delay_periods + 0.5) * c.period
    tau_of = torque_interpolant(tr.time, case2.dynamics.tau, Interpolation.CUBIC)
    return make_reference(PAPER_DESIGN, tr, tau_of, t_a), t_a


def test_the_seeded_sequence_runs_through_both_singular_instants(along_case2):
    ref, _ = along_case2
    _, G = lqr.generalised_force(PAPER_DESIGN, ref.x, np.zeros_like(ref.x), np.zeros_like(ref.x))
    det = np.linalg.det(G)  # -det(A) / prod(b): its sign flips at each Type 2 singularity
    assert np.count_nonzero(np.diff(np.sign(det)) != 0) == 2


@pytest.mark.parametrize("sensors", list(SENSORS), ids=list(SENSORS))
def test_the_c_step_gives_the_python_steps_torques_along_case2(lib, along_case2, sensors, rng):
    ref, t_a = along_case2
    cond = Conditions(sensors=SENSORS[sensors])
    c = cc.CController(LQR, PAPER_DESIGN, ref, cond, times=t_a, lib=lib)
    py = Controller(LQR, PAPER_DESIGN, ref, cond)
    has_phi, has_point = Sensor.PLATFORM in cond.sensors, Sensor.POINT in cond.sensors
    torques = []
    for k in range(len(t_a)):
        q = ref.q[k] + rng.normal(scale=1e-3, size=3)  # rad: tens of encoder counts
        phi = ref.x[k, 2] + rng.normal(scale=1e-3) if has_phi else None
        C = tuple(ref.x[k, :2] + rng.normal(scale=1e-4, size=2)) if has_point else None
        torques.append((c.torque(k, q, phi, C), py.torque(k, q, phi, C)))
        assert c.status == 0, k
    pairs = np.array(torques)
    np.testing.assert_allclose(pairs[:, 0], pairs[:, 1], rtol=0, atol=1e-12)
    assert np.abs(pairs[:, 1] - ref.tau).max() > 1.0  # not vacuous: the law corrects by N m


@pytest.mark.parametrize("delay", [1, 2])
def test_the_c_kalman_step_gives_the_python_steps_torques_along_case2(lib, case2, delay, rng):
    tr, cond = case2.trajectory, Conditions(sensors=SENSORS["encoders"], delay_periods=delay)
    t_a = tr.time[0] + cond.period * (np.arange(run_periods(tr, cond)) + delay + 0.5)
    ref = make_reference(
        PAPER_DESIGN, tr, torque_interpolant(tr.time, case2.dynamics.tau, Interpolation.CUBIC), t_a
    )
    c = cc.CController(KALMAN, PAPER_DESIGN, ref, cond, times=t_a, lib=lib)
    py = Controller(KALMAN, PAPER_DESIGN, ref, cond)
    assert c.table.shape == (len(t_a), cc.KALMAN_ROW) and c.params.kind == 4
    pairs = []
    for k in range(len(t_a)):
        q = ref.q[k] + rng.normal(scale=1e-4, size=3)
        pairs.append((c.torque(k, q), py.torque(k, q)))
    pairs = np.array(pairs)
    correction = np.abs(pairs[:, 1] - ref.tau).max()
    assert correction > 1.0  # not vacuous
    np.testing.assert_allclose(pairs[:, 0], pairs[:, 1], rtol=0, atol=1e-14 * correction)


@pytest.mark.parametrize("sensors", ["platform", "encoders", "kalman"])
def test_a_closed_loop_run_with_the_c_lqr_is_the_python_lqrs(lib, case2, sensors):
    spec = KALMAN if sensors == "kalman" else LQR
    tr, tau = case2.trajectory, case2.dynamics.tau
    cond = Conditions(sensors=SENSORS["encoders" if sensors == "kalman" else sensors])
    runs = [cl.run_closed_loop(PAPER_DESIGN, tr, tau, spec, cond, seed=5, code=c) for c in ("c", "python")]
    c, py = runs
    assert len(c.time) == run_periods(tr, cond) and c.crossings_planned == 2
    # the torques agree to rounding; MuJoCo's robot, unstable near the singularity, grows those 1e-16
    # to a few nrad of phi by the end (16-bit encoders: far below a count, the laws see the same counts)
    np.testing.assert_allclose(c.tau, py.tau, rtol=0, atol=1e-9)
    np.testing.assert_allclose(c.phi, py.phi, rtol=0, atol=1e-7)
    assert (c.success, c.crossings_made, c.reason) == (py.success, py.crossings_made, py.reason)
    assert c.peak_phi_error == pytest.approx(py.peak_phi_error, abs=1e-7)


def test_make_controller_gives_the_c_lqr_with_either_observer_and_python_on_request(lib, along_case2):
    ref, _ = along_case2
    encoders = Conditions(sensors=SENSORS["encoders"])
    for spec, cond, kind, width in ((LQR, encoders, 3, cc.LQR_ROW), (KALMAN, encoders, 4, cc.KALMAN_ROW),
                                    (KALMAN, Conditions(), 3, cc.LQR_ROW)):  # fmt: skip
        law = cc.make_controller(spec, PAPER_DESIGN, ref, cond)
        assert isinstance(law, cc.CController) and (law.params.kind, law.table.shape[1]) == (kind, width)
    assert type(cc.make_controller(KALMAN, PAPER_DESIGN, ref, encoders, code="python")) is Controller


@pytest.fixture(scope="module")
def exported(case2, tmp_path_factory):
    path = tmp_path_factory.mktemp("lqr") / "case2-lqr.plan"
    cond = Conditions(sensors=SENSORS["encoders"])
    rows = cc.export_plan(path, PAPER_DESIGN, case2.trajectory, case2.dynamics.tau, LQR, cond)
    return path, rows, cond


def test_the_lqr_plan_file_reads_back_the_very_table_and_torques(lib, exported, along_case2, rng):
    path, rows, cond = exported
    ref, t_a = along_case2
    params, table = read_plan_file(path, lib=lib)
    direct = cc.CController(LQR, PAPER_DESIGN, ref, cond, times=t_a, lib=lib)
    assert table.shape == (rows, cc.LQR_ROW) == direct.table.shape and params.kind == 3
    np.testing.assert_array_equal(table, direct.table)  # the very doubles, gains included
    state, out = cc._State(), cc._D3()
    assert lib.crossing_init(ctypes.byref(state), ctypes.byref(params), table.ctypes.data, rows) == 0
    for k in range(0, rows):
        q = table[k, 10:13] + rng.normal(scale=1e-3, size=3)
        lib.crossing_step(ctypes.byref(state), cc._D3(*q), 0.0, None, 1, out)
        assert list(out) == direct.torque(k, q).tolist(), k


def _rewrite(path, tmp_path, edit) -> str:
    lines = path.read_text().splitlines()
    bad = tmp_path / "bad.plan"
    bad.write_text("\n".join(edit(lines)) + "\n")
    with pytest.raises(InputError) as err:
        read_plan_file(bad)
    message = str(err.value)
    assert "\n" not in message and message.startswith(f"{bad}: line ")
    return message


def test_a_bad_lqr_plan_file_is_refused_in_one_line_naming_the_line(lib, exported, tmp_path):
    path, rows, _ = exported
    first = _rewrite(path, tmp_path, lambda ls: ["crossing-plan 9"] + ls[1:])
    assert first.endswith("line 1: 'crossing-plan 9' is not a plan file's first line (crossing-plan 2 or 3: "
                          "this library reads those formats)")  # fmt: skip
    old = _rewrite(path, tmp_path, lambda ls: ["crossing-plan 2"] + ls[1:])
    assert "line 1: format 2 has no lqr kind" in old
    start = next(i for i, t in enumerate(path.read_text().splitlines()) if t.startswith("rows "))
    short = _rewrite(
        path, tmp_path, lambda ls: ls[: start + 5] + [" ".join(ls[start + 5].split()[:19])] + ls[start + 6 :]
    )
    assert short.endswith(f"line {start + 6}: row 3 has 19 numbers, a row of kind lqr has 46")
    cut = _rewrite(path, tmp_path, lambda ls: ls[:-10])
    assert cut.endswith(f"line {start + 1}: the file says {rows} rows, it has {rows - 10}")


def test_crossing_init_refuses_an_lqr_table_with_a_gain_not_finite(lib, along_case2):
    ref, t_a = along_case2
    c = cc.CController(LQR, PAPER_DESIGN, ref, Conditions(), times=t_a, lib=lib)
    table = c.table.copy()
    table[700, cc.ROW + 5] = np.nan  # K[0][5] at row 700, near the first crossing
    code = lib.crossing_init(ctypes.byref(cc._State()), ctypes.byref(c.params), table.ctypes.data, len(table))
    assert code == -13  # CROSSING_INIT_BAD_TABLE
    assert (
        lib.crossing_init(ctypes.byref(cc._State()), ctypes.byref(c.params), c.table.ctypes.data, len(table))
        == 0
    )


def test_the_kalman_plan_file_reads_back_the_very_table(lib, case2, tmp_path):
    """Its rows (139 numbers, 2700+ characters) are longer than the reader's former 1024-byte line."""
    tr, cond = case2.trajectory, Conditions(sensors=SENSORS["encoders"])
    path = tmp_path / "kalman.plan"
    rows = cc.export_plan(path, PAPER_DESIGN, tr, case2.dynamics.tau, KALMAN, cond)
    assert "kind lqr_kalman" in path.read_text()
    params, table = read_plan_file(path, lib=lib)
    t_a = (
        tr.time[0] + cond.period * np.arange(rows) + (cond.delay_periods + 0.5) * cond.period
    )  # as export_plan
    ref = make_reference(
        PAPER_DESIGN, tr, torque_interpolant(tr.time, case2.dynamics.tau, Interpolation.CUBIC), t_a
    )
    direct = cc.CController(KALMAN, PAPER_DESIGN, ref, cond, times=t_a, lib=lib)
    assert params.kind == 4 and table.shape == (rows, cc.KALMAN_ROW)
    np.testing.assert_array_equal(table, direct.table)


def test_a_lost_sample_is_bridged_as_the_python_step_fed_the_prediction(lib, along_case2, rng):
    ref, t_a = along_case2
    cond = Conditions(sensors=SENSORS["encoders"])
    c = cc.CController(LQR, PAPER_DESIGN, ref, cond, times=t_a, lib=lib)
    py = Controller(LQR, PAPER_DESIGN, ref, cond)
    T, lost = cond.period, {700, 701, 900}  # 700-701: near the first crossing
    for k in range(1000):
        q = ref.q[k] + rng.normal(scale=1e-4, size=3)
        if k in lost:
            q_pred = py.q_filter.p + py.q_filter.v * T  # the filter's prediction one period on
            np.testing.assert_allclose(c.torque(k, q, valid=False), py.torque(k, q_pred), rtol=0, atol=1e-12)
            assert c.status == 1  # CROSSING_PREDICTED
        else:
            np.testing.assert_allclose(c.torque(k, q), py.torque(k, q), rtol=0, atol=1e-12)
    for k in range(1000, 1000 + cc.MAX_LOST + 1):  # one more than the library bridges
        tau = c.torque(k, ref.q[k], valid=False)
    assert c.status == -3 and tau.tolist() == ref.tau[1000 + cc.MAX_LOST].tolist()  # the plan's torque
