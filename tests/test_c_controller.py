"""The crossing controller as a C library (``controller/``, issue 24): built here from a copy of its
sources with its own Makefile, then checked against the Python controller it must equal.

* ``model.c`` is what ``controller/generate.py`` generates from ``kernels/source.py`` today, and the
  library's model (the package's generated kernel, ``kernels/c``) gives the scalar backend's outputs
  at seeded random states;
* over whole closed-loop MuJoCo runs (the paper's Case 2, with and without the platform sensor; the
  five-bar crossing plan) the C and the Python controller, fed the same measurements at every
  instant, give the same torques to 1e-12 N m;
* the robustness study's task gives the same columns with either controller;
* the plan file round-trips (the exporter's text read by the library gives the same torques), the
  library refuses bad parameters and files, bridges a lost sample by prediction and reports too
  many, and ``bench`` prints its figures.
"""

from __future__ import annotations

import ctypes
import dataclasses
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from decoupled_rrr.design import PAPER_DESIGN
from decoupled_rrr.dynamics.kernel import constants, flat_constants
from decoupled_rrr.errors import InputError
from decoupled_rrr.kernels import backends
from decoupled_rrr.simulation import c_controller as cc
from decoupled_rrr.simulation import closed_loop as cl
from decoupled_rrr.simulation.conditions import Conditions, ControllerKind, ControllerSpec, Sensor
from decoupled_rrr.simulation.control import Controller, make_reference
from decoupled_rrr.simulation.plan_checks import run_periods

ROOT = Path(__file__).resolve().parents[1]
CT = ControllerSpec(kind=ControllerKind.COMPUTED_TORQUE)


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Path:
    """``make -C`` a fresh copy of ``controller/``: the static and shared libraries and ``bench``."""
    if shutil.which("make") is None or shutil.which("cc") is None:
        pytest.skip("no C compiler (cc) or make on this machine: the C controller is not built")
    d = tmp_path_factory.mktemp("c") / "controller"
    shutil.copytree(
        cc.CONTROLLER_DIR,
        d,
        ignore=shutil.ignore_patterns("*.o", "*.a", "*.so", "bench", "*.plan", ".build.lock"),
    )
    kernels = ROOT / "src" / "decoupled_rrr" / "kernels" / "c"  # the package's generated model
    run = subprocess.run(["make", "-s", "-C", str(d), f"KERNELS={kernels}"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert "warning" not in run.stderr, run.stderr  # -Wall -Wextra -pedantic, C99
    return d


@pytest.fixture(scope="module")
def lib(built):
    return cc.load_library(built / "libcrossing.so")


@pytest.fixture(scope="module")
def case2_plan(case2):
    return case2.trajectory, case2.dynamics.tau


def test_the_generated_model_is_current():
    generator = _import(ROOT / "controller" / "generate.py")
    assert (ROOT / "controller" / "model.c").read_text() == generator.generate(), (
        "controller/model.c is stale: run `make -C controller model`"
    )


def test_the_c_model_kernel_gives_the_scalar_backends_outputs(lib, rng):
    k = constants(PAPER_DESIGN)
    a = np.ascontiguousarray(flat_constants(k))
    out = np.empty(42)
    for _ in range(200):
        x = np.array([-0.1, 0.45, 1.6]) + rng.uniform(-0.05, 0.05, 3) * [1, 1, 20]
        inp = np.concatenate([x, rng.normal(size=3), rng.normal(size=3) * 10])
        lib.crossing_model(a.ctypes.data, inp.ctypes.data, out.ctypes.data)
        ref = np.array(backends.SCALAR.model(k, *inp.tolist()), dtype=float)
        np.testing.assert_allclose(out, ref, rtol=1e-14, atol=1e-300)


class _Twin:
    """The C and the Python controller fed the same measurements; the C torque is applied."""

    def __init__(self, lib, spec, design, ref, cond):
        self.c = cc.CController(spec, design, ref, cond, lib=lib)
        self.py = Controller(spec, design, ref, cond)
        self.torques: list = []
        self.issue = ""

    def torque(self, k, q_m, phi_m=None, C_m=None):
        tc, tp = self.c.torque(k, q_m, phi_m, C_m), self.py.torque(k, q_m, phi_m, C_m)
        self.torques.append((tc, tp))
        self.issue = self.py.issue
        return tc

    @property
    def pairs(self) -> np.ndarray:
        """(M, 2, 3): the C and the Python torque (N m) at each instant."""
        return np.array(self.torques)


@pytest.fixture
def twin_run(monkeypatch):
    """``twin_run(lib, design, trajectory, tau, conditions, seed=3) -> (result, twin)``: a closed-loop
    run of the computed-torque controller with the C library ``lib`` and the Python controller as
    twins (:class:`_Twin`), the C torque applied."""

    def run(lib, design, trajectory, tau, conditions, seed=3):
        twins: list[_Twin] = []

        def make(spec, design, ref, cond, code=None):
            twins.append(_Twin(lib, spec, design, ref, cond))
            return twins[-1]

        monkeypatch.setattr(cl, "make_controller", make)
        result = cl.run_closed_loop(design, trajectory, tau, CT, conditions, seed=seed)
        return result, twins[0]

    return run


SENSORS = [
    (Sensor.ACTUATORS, Sensor.PLATFORM),
    (Sensor.ACTUATORS,),
    (Sensor.ACTUATORS, Sensor.PLATFORM, Sensor.POINT),
]
"""The controller's three ways to its pose: phi measured, encoders only, C measured too."""


@pytest.mark.parametrize("sensors", SENSORS, ids=["platform", "encoders", "point"])
def test_over_a_closed_loop_run_the_c_controller_gives_the_python_torques(twin_run, lib, case2_plan, sensors):
    tr, tau = case2_plan
    cond = Conditions(sensors=sensors)
    result, twin = twin_run(lib, PAPER_DESIGN, tr, tau, cond)
    pairs = twin.pairs
    assert len(pairs) == len(result.time) == run_periods(tr, cond)  # every instant of the run
    assert (
        result.crossings_planned == 2 and result.crossings_made >= 1
    )  # the blends near leg 3's crossings ran
    np.testing.assert_allclose(pairs[:, 0], pairs[:, 1], rtol=0, atol=1e-12)


@pytest.fixture(scope="module")
def packaged_lib():
    """The library ``setup.py`` builds into the package (``simulation/_crossing``), as a wheel has it."""
    path = cc.packaged()
    if path is None:
        pytest.skip("the package's _crossing is not built (python setup.py build_ext --inplace)")
    return cc.load_library(path)


def test_setup_py_exports_every_function_of_the_header():
    """setup.py's ``CONTROLLER_API`` (what MSVC exports from the packaged library) is controller.h's API."""
    import ast
    import re

    tree = ast.parse((ROOT / "setup.py").read_text())
    (api,) = [
        ast.literal_eval(n.value)
        for n in tree.body
        if isinstance(n, ast.Assign) and [t.id for t in n.targets] == ["CONTROLLER_API"]
    ]
    header = (ROOT / "controller" / "controller.h").read_text()
    declared = re.findall(r"^[a-z][\w ]*?\b(crossing_\w+)\(", header, re.M)
    assert len(declared) == 6 and sorted(api) == sorted(declared)


def test_the_simulator_loads_the_package_library_first(packaged_lib):
    lib = cc.library()
    assert lib is not None and Path(lib._name) == cc.packaged()
    assert Path(lib._name).parent == Path(cc.__file__).parent  # not controller/libcrossing.so


def test_in_a_source_checkout_a_package_library_older_than_its_sources_is_passed_over(
    monkeypatch, tmp_path, packaged_lib
):
    """An old ``build_ext --inplace`` must not hide an edited controller.c: make builds it instead."""
    own = cc.packaged()
    d = tmp_path / "controller"
    shutil.copytree(cc.CONTROLLER_DIR, d, ignore=shutil.ignore_patterns("*.o", "*.a", "*.so", "bench"))
    monkeypatch.setattr(cc, "CONTROLLER_DIR", d)
    assert cc.packaged() == own  # the copy keeps the sources' times: not newer
    t = own.stat().st_mtime + 10
    os.utime(d / "controller.c", (t, t))
    assert cc.packaged() is None


def test_the_package_library_gives_the_python_torques_over_a_closed_loop_run(
    twin_run, packaged_lib, case2_plan
):
    """The same C as ``make -C controller``, built by setup.py with the kernels' flags (-O3)."""
    tr, tau = case2_plan
    cond = Conditions(sensors=(Sensor.ACTUATORS, Sensor.PLATFORM))
    result, twin = twin_run(packaged_lib, PAPER_DESIGN, tr, tau, cond)
    pairs = twin.pairs
    assert len(pairs) == run_periods(tr, cond) and result.crossings_made >= 1
    np.testing.assert_allclose(pairs[:, 0], pairs[:, 1], rtol=0, atol=1e-12)


def test_where_the_law_has_no_torque_both_say_so_alike(twin_run, lib, case2_plan):
    """At 20 Hz the sampled loop is unstable and the predicted pose leaves the legs' reach
    (docs/control.md): the C controller gives NaN at the same instant, with the same reason."""
    tr, tau = case2_plan
    result, twin = twin_run(lib, PAPER_DESIGN, tr, tau, Conditions(rate_hz=20.0, timestep=1e-3), seed=0)
    pairs = twin.pairs
    assert np.isnan(pairs[-1]).all() and np.isfinite(pairs[:-1]).all()  # the run stopped at the NaN
    np.testing.assert_allclose(pairs[:, 0], pairs[:, 1], rtol=0, atol=1e-12)
    assert twin.c.status == -1 and twin.c.issue == twin.py.issue != ""
    assert twin.py.issue in result.reason


@pytest.fixture(scope="module")
def fivebar_plan():
    from decoupled_rrr.planning import plan_motion
    from decoupled_rrr.planning.spec import load_spec

    return plan_motion(PAPER_DESIGN, load_spec(ROOT / "examples" / "fivebar_crossing.toml"))


@pytest.mark.slow
@pytest.mark.parametrize("sensors", SENSORS, ids=["three-circles", "branch", "point"])
def test_the_c_controller_gives_the_python_torques_through_the_five_bars_crossing(
    twin_run, lib, fivebar_plan, sensors
):
    """C fitted to three circles (phi measured), the five-bar's branch nearest the reference
    (encoders only) and C measured: the C library's torques are the Python controller's."""
    plan = fivebar_plan
    cond = Conditions(sensors=sensors)
    result, twin = twin_run(lib, PAPER_DESIGN, plan.trajectory, plan.dynamics.tau, cond)
    pairs = twin.pairs
    assert result.fivebar_planned == 1 and result.fivebar_made == 1  # the run went through the curve
    assert len(pairs) == run_periods(plan.trajectory, cond)
    np.testing.assert_allclose(pairs[:, 0], pairs[:, 1], rtol=0, atol=1e-12)


def test_a_study_task_gives_the_same_columns_with_either_controller(monkeypatch, case2):
    """The study's task (robustness.task.run_part: what each Dask task of run_robustness runs and
    stores) with the Python and with the C controller: every column equal, the phi error's whole
    time series included. (A whole study compared both ways, its runs.parquet, is equal too; it costs
    20 s, so it is not repeated here.)"""
    from decoupled_rrr.robustness.task import PART_COLUMNS, run_part

    if cc.library() is None:
        pytest.skip("the C controller could not be built in controller/ (see the warning)")
    args = (PAPER_DESIGN, case2.trajectory, case2.dynamics.tau, CT, Conditions(hold=0.05), [0], [12345])
    parts = {}
    for code in ("python", "c"):
        monkeypatch.setenv("DECOUPLED_RRR_CONTROLLER", code)
        parts[code] = run_part(*args)
    assert parts["c"]["success"] == [True] and parts["c"]["crossings_made"] == [2]  # not vacuous
    for column in PART_COLUMNS:
        np.testing.assert_array_equal(parts["c"][column][0], parts["python"][column][0], err_msg=column)


def test_the_default_controller_is_the_c_library_and_python_stays_selectable(case2_plan):
    tr, tau = case2_plan
    cond = Conditions()
    ref = make_reference(PAPER_DESIGN, tr, lambda t: np.zeros((len(t), 3)), np.arange(5) * cond.period)
    if cc.library() is None:
        pytest.skip("the C controller could not be built in controller/ (see the warning)")
    assert isinstance(cc.make_controller(CT, PAPER_DESIGN, ref, cond), cc.CController)
    crossing = dataclasses.replace(ref, fivebar_crossing=True)  # the three-circle estimate is in C
    point = Conditions(sensors=(Sensor.ACTUATORS, Sensor.PLATFORM, Sensor.POINT))
    assert isinstance(cc.make_controller(CT, PAPER_DESIGN, crossing, point), cc.CController)
    assert type(cc.make_controller(CT, PAPER_DESIGN, ref, cond, code="python")) is Controller
    with pytest.raises(InputError, match="controller code must be one of"):
        cc.make_controller(CT, PAPER_DESIGN, ref, cond, code="fortran")


@pytest.fixture(scope="module")
def exported(tmp_path_factory, case2_plan):
    tr, tau = case2_plan
    path = tmp_path_factory.mktemp("plan") / "case2.plan"
    rows = cc.export_plan(path, PAPER_DESIGN, tr, tau, CT, Conditions())
    return path, rows


def _load(lib, path, capacity=10_000):
    p, table = cc._Params(), np.zeros((capacity, cc.ROW))
    rows, line = ctypes.c_size_t(), ctypes.c_int()
    code = lib.crossing_load(str(path).encode(), ctypes.byref(p), table.ctypes.data, capacity, rows, line)
    return code, p, table[: rows.value], line.value


def test_the_plan_file_read_by_the_library_gives_the_same_torques(lib, exported, case2_plan, rng):
    path, rows = exported
    code, p, table, _ = _load(lib, path)
    assert code == 0 and len(table) == rows == 1700  # 1.5 s plan + 0.2 s hold at 1 kHz
    tr, tau = case2_plan
    c = Conditions()
    t_a = tr.time[0] + c.period * np.arange(rows) + 1.5 * c.period
    ref = make_reference(PAPER_DESIGN, tr, cl.torque_interpolant(tr.time, tau, cl.Interpolation.CUBIC), t_a)
    np.testing.assert_array_equal(table, cc.plan_table(ref, t_a))  # the very doubles
    direct = cc.CController(CT, PAPER_DESIGN, ref, c, lib=lib)
    from_file = cc._State()
    assert lib.crossing_init(ctypes.byref(from_file), ctypes.byref(p), table.ctypes.data, rows) == 0
    out = cc._D3()
    for k in range(rows):
        q = table[k, 10:13] + rng.normal(scale=1e-3, size=3)
        phi = table[k, 3] + rng.normal(scale=1e-3)
        lib.crossing_step(ctypes.byref(from_file), cc._D3(*q), phi, None, 1, out)
        assert list(out) == direct.torque(k, q, phi).tolist(), k


def _cli(*args) -> tuple[int, str, str]:
    import contextlib
    import io

    from decoupled_rrr.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in args])
        except SystemExit as exc:
            code = exc.code
    return code, out.getvalue(), err.getvalue()


def test_export_controller_writes_the_plan_file_and_names_a_wrong_controller(tmp_path, case2, exported):
    from decoupled_rrr.formats.plans import write_plan

    write_plan(case2, tmp_path / "case2")
    code, _, err = _cli("export-controller", "--plan", tmp_path / "case2", "--output", tmp_path / "c.plan")
    assert code == 0, err
    assert (tmp_path / "c.plan").read_text() == exported[0].read_text()  # the library function's file
    spec = ROOT / "examples" / "robustness.toml"
    code, _, err = _cli(
        "export-controller", "--plan", tmp_path / "case2", "--spec", spec, "--controller", "nope",
        "--output", tmp_path / "d.plan",
    )  # fmt: skip
    assert code == 2 and "--controller 'nope'" in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "d.plan").exists()


def test_a_bad_file_is_refused_at_its_line_and_bad_gains_at_init(lib, exported, tmp_path, case2_plan):
    path, rows = exported
    lines = path.read_text().splitlines()
    bad = tmp_path / "bad.plan"
    bad.write_text("\n".join(lines[:20] + ["0.1 0.2 nonsense"] + lines[21:]) + "\n")
    code, _, _, line = _load(lib, bad)
    assert code == -21 and line == 21
    assert _load(lib, path, capacity=100)[0] == -22  # more rows than the buffer
    assert _load(lib, tmp_path / "missing.plan")[0] == -20
    tr, tau = case2_plan
    ref = make_reference(PAPER_DESIGN, tr, lambda t: np.zeros((len(t), 3)), np.arange(3) * 1e-3)
    with pytest.MonkeyPatch.context() as m:
        m.setattr(cc, "FIVEBAR_SINE_FULL", -1.0)  # refused by crossing_init, named by the binding
        with pytest.raises(InputError, match="refuses the computed_torque controller's parameters"):
            cc.CController(CT, PAPER_DESIGN, ref, Conditions(), lib=lib)


def test_a_lost_sample_is_bridged_by_prediction_and_too_many_are_reported(lib, exported):
    path, rows = exported
    _, p, table, _ = _load(lib, path)
    s, tau = cc._State(), cc._D3()
    assert lib.crossing_init(ctypes.byref(s), ctypes.byref(p), table.ctypes.data, rows) == 0
    for k in range(600):  # into the motion
        assert lib.crossing_step(ctypes.byref(s), cc._D3(*table[k, 10:13]), table[k, 3], None, 1, tau) == 0
    qv, xv, qp = list(s.q_v), list(s.x_v), list(s.q_p)
    assert (
        lib.crossing_step(ctypes.byref(s), cc._D3(np.nan, 0, 0), 0.0, None, 1, tau) == 1
    )  # not finite: lost
    assert np.isfinite(list(tau)).all()
    np.testing.assert_allclose(list(s.q_v), qv, rtol=1e-12)  # the velocity estimate held
    np.testing.assert_allclose(list(s.q_p), np.add(qp, np.multiply(qv, p.period)), rtol=1e-15)
    np.testing.assert_allclose(list(s.x_v)[2], xv[2], rtol=1e-9)
    for _ in range(p.max_lost - 1):
        assert lib.crossing_step(ctypes.byref(s), cc._D3(0, 0, 0), 0.0, None, 0, tau) == 1
    k = s.k
    assert lib.crossing_step(ctypes.byref(s), cc._D3(0, 0, 0), 0.0, None, 0, tau) == -3  # one too many
    assert list(tau) == table[k, 16:19].tolist()  # the plan's torque
    k = s.k
    assert (
        lib.crossing_step(ctypes.byref(s), cc._D3(*table[k, 10:13]), table[k, 3], None, 1, tau) == 0
    )  # resumes


def test_with_the_sensor_on_c_a_lost_c_is_bridged_by_the_pose_filters_prediction(lib, exported):
    path, rows = exported
    _, p, table, _ = _load(lib, path)
    p.has_point = 1
    s, tau = cc._State(), cc._D3()
    assert lib.crossing_init(ctypes.byref(s), ctypes.byref(p), table.ctypes.data, rows) == 0
    for k in range(600):  # into the motion, C measured
        C = cc._D2(*table[k, 1:3])
        assert lib.crossing_step(ctypes.byref(s), cc._D3(*table[k, 10:13]), table[k, 3], C, 1, tau) == 0
    assert list(s.x_p)[:2] == table[599, 1:3].tolist()  # the estimate of C is the measured C
    xv, xp = list(s.x_v), list(s.x_p)
    k = s.k
    lost = cc._D2(np.nan, 0.0)
    assert lib.crossing_step(ctypes.byref(s), cc._D3(*table[k, 10:13]), table[k, 3], lost, 1, tau) == 1
    assert np.isfinite(list(tau)).all()
    np.testing.assert_allclose(list(s.x_p)[:2], np.add(xp[:2], np.multiply(xv[:2], p.period)), rtol=1e-15)
    np.testing.assert_allclose(list(s.x_v)[:2], xv[:2], rtol=1e-9)  # C's velocity estimate held
    k = s.k
    assert (
        lib.crossing_step(ctypes.byref(s), cc._D3(*table[k, 10:13]), table[k, 3], None, 1, tau) == 1
    )  # none


def test_an_encoder_count_reads_the_angle_the_simulators_quantiser_gives(lib, rng):
    f = lib.crossing_angle_from_counts
    f.restype, f.argtypes = ctypes.c_double, [ctypes.c_int64, ctypes.c_int, ctypes.c_double]
    for bits in (12, 16, 20):
        r = Conditions(encoder_bits=bits).resolution
        for v in rng.uniform(-20.0, 20.0, 200):
            assert f(round(v / r), bits, 0.0) == cl._quantise(v, r)


LIBM = {"atan2", "cos", "sin", "sincos", "sqrt", "exp", "frexp", "ldexp", "nearbyint", "fabs", "pow", "hypot"}
LOAD_ONLY = {"fopen", "fgets", "fclose", "strtod", "sscanf", "__isoc99_sscanf", "strcmp", "strncmp", "strlen"}
"""What controller.o may call: libm, and the stdio and string functions of crossing_load (not the step)."""


def test_the_library_calls_libm_and_crossing_loads_stdio_and_nothing_else(built):
    if shutil.which("nm") is None:
        pytest.skip("no nm on this machine: the library's imports cannot be listed")
    nm = subprocess.run(["nm", "-u", str(built / "controller.o")], capture_output=True, text=True, check=True)
    used = {line.split()[-1].split("@")[0] for line in nm.stdout.splitlines() if line.strip()}
    assert {"sin", "cos"} & used  # not vacuous: the model's calls are listed
    assert used <= LIBM | LOAD_ONLY | {"memset", "memcpy"}, sorted(used - LIBM - LOAD_ONLY)


def test_bench_prints_its_figures_on_its_last_line(built, exported):
    path, _ = exported
    run = subprocess.run(
        [str(built / "bench"), str(path), "20000"], capture_output=True, text=True, check=True
    )
    lines = run.stdout.strip().splitlines()
    head = dict(f.split("=") for f in lines[0].split())
    assert head["instants"] == "20000" and head["failed_steps"] == "0" and head["passes"] == "12"
    last = dict(f.split("=") for f in lines[-1].split())
    assert list(last) == ["median_us", "p999_us"]
    assert 0 < float(last["median_us"]) <= float(last["p999_us"])


def _import(path: Path):
    import importlib.util

    spec = importlib.util.spec_from_file_location(path.stem, path)
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
