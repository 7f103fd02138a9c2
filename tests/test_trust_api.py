"""Trust, round two (issue 20): the Python API's arguments, the closed loop at low controller rates,
a robustness spec that makes a study impossible, SIGTERM, and two CSV quirks.

Each test reproduces a case of the issue that gave a wrong result, a numpy warning or the wrong
exception before, and asserts the right result or one :class:`InputError` naming the argument (and
the sample, the key, the file).
"""

from __future__ import annotations

import contextlib
import csv
import importlib.util
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import textwrap
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from process_group import alive_in_group, group_processes

from decoupled_rrr import checks
from decoupled_rrr import robustness as rb
from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE
from decoupled_rrr.dynamics import inverse_dynamics, torques
from decoupled_rrr.errors import InputError, UnreachableError
from decoupled_rrr.formats.trajectory_csv import read_trajectory_csv
from decoupled_rrr.geometry import inverse_geometry
from decoupled_rrr.kernels import backends, source
from decoupled_rrr.planning import CPath, Method, MotionSpec, plan_motion, plan_paper
from decoupled_rrr.simulation.closed_loop import run_closed_loop
from decoupled_rrr.simulation.conditions import Conditions, ControllerSpec
from decoupled_rrr.simulation.plan_checks import MIN_PERIODS_BETWEEN_EVENTS, plan_events

ROOT = Path(__file__).resolve().parents[1]
EXE = shutil.which("decoupled-rrr", path=str(Path(sys.executable).parent)) or "decoupled-rrr"
BACKENDS = ["numpy", None] + (["compiled"] if backends.compiled() is not None else [])
needs_mujoco = pytest.mark.skipif(not importlib.util.find_spec("mujoco"), reason="needs the [sim] extra")
needs_dask = pytest.mark.skipif(not importlib.util.find_spec("dask"), reason="needs the [sweep] extra")


def _env() -> dict:
    return {**os.environ, "PYTHONPATH": str(ROOT / "src") + os.pathsep + os.environ.get("PYTHONPATH", "")}


# ---- 12. the Python API: one InputError naming the argument ------------------------------------
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("batch", [False, True])
def test_a_huge_acceleration_is_an_error_naming_it_not_inf_or_a_numpy_warning(backend, batch):
    """xdd = [0, 0, 1e308] returned [inf, -inf, -inf] or a number past what the model's squares hold,
    with numpy's 'overflow encountered' (the docstring promises InputError)."""
    x, xd, xdd = PAPER_START_POSE, [0.0, 0.0, 0.0], [0.0, 0.0, 1e308]
    if batch:
        x, xd, xdd = np.tile(x, (4, 1)), np.zeros((4, 3)), np.tile(xdd, (4, 1))
    where = "sample 0, component 2" if batch else "component 2"
    for f in (torques, inverse_dynamics):
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # no RuntimeWarning on the way
            with pytest.raises(InputError, match=f"xdd is too large at {where}"):
                f(PAPER_DESIGN, x, xd, xdd, backend=backend)


def test_the_kernels_limit_is_the_checks_limit():
    assert source.INPUT_LIMIT == checks.MAX_MAGNITUDE


@pytest.mark.parametrize("backend", BACKENDS)
def test_large_values_below_the_limit_still_compute_exactly(backend):
    """At rest tau is linear in the acceleration (no gravity in the plane): tau(a e) = a tau(e) up to
    the limit, so the limit refuses only what cannot be computed."""
    unit = torques(PAPER_DESIGN, PAPER_START_POSE, [0, 0, 0], [0.3, -0.2, 1.0], backend=backend)
    a = 0.5 * checks.MAX_MAGNITUDE
    big = torques(PAPER_DESIGN, PAPER_START_POSE, [0, 0, 0], [0.3 * a, -0.2 * a, a], backend=backend)
    np.testing.assert_allclose(big / a, unit, rtol=1e-12)


def test_jerk_of_the_wrong_shape_or_not_finite_is_refused_on_a_regular_motion(case2):
    """xddd was checked only where a sample is singular: a regular motion took any xddd."""
    tr = case2.trajectory
    regular = slice(0, 400)  # before the first crossing at t = 0.5 s
    x, xd, xdd = tr.x[regular], tr.xd[regular], tr.xdd[regular]
    for f in (torques, inverse_dynamics):
        with pytest.raises(InputError, match=r"xddd has shape \(5, 3\), expected \(400, 3\) like x"):
            f(PAPER_DESIGN, x, xd, xdd, xddd=np.zeros((5, 3)))
        with pytest.raises(InputError, match="xddd is not finite at sample 0, component 0"):
            f(PAPER_DESIGN, x, xd, xdd, xddd=np.full((400, 3), np.nan))
        with pytest.raises(InputError, match="xdddd is not finite at sample 7, component 1"):
            snap = np.zeros((400, 3))
            snap[7, 1] = np.inf
            f(PAPER_DESIGN, x, xd, xdd, xddd=tr.xddd[regular], xdddd=snap)


def test_sample_times_of_the_wrong_length_or_reversed_are_refused(case2):
    """A wrong-length time was used (or blamed a singular sample); a reversed one flipped the jerk
    estimated at the crossings."""
    tr = case2.trajectory
    with pytest.raises(InputError, match=r"time must have shape \(1501,\), one time per sample"):
        inverse_dynamics(PAPER_DESIGN, tr.x, tr.xd, tr.xdd, time=tr.time[:5])
    with pytest.raises(InputError, match=r"time must increase strictly: time\[1\] = 1.499 s follows"):
        inverse_dynamics(PAPER_DESIGN, tr.x, tr.xd, tr.xdd, time=tr.time[::-1])
    with pytest.raises(InputError, match="time is for a trajectory"):
        inverse_dynamics(PAPER_DESIGN, tr.x[0], tr.xd[0], tr.xdd[0], time=[0.0])


@pytest.mark.parametrize("tol", [-1.0, math.nan, 0.0, 1.0, "1e-7"])
def test_a_condition_tolerance_out_of_range_is_refused_not_turned_into_inf(case2, tol):
    """condition_tol = -1 or NaN made the crossings' finite torques inf."""
    tr = case2.trajectory
    with pytest.raises(InputError, match="condition_tol must be"):
        inverse_dynamics(PAPER_DESIGN, tr.x, tr.xd, tr.xdd, xddd=tr.xddd, condition_tol=tol)
    finite = inverse_dynamics(PAPER_DESIGN, tr.x, tr.xd, tr.xdd, xddd=tr.xddd, condition_tol=1e-7)
    assert np.isfinite(finite.tau).all() and finite.singular.sum() == 2  # not vacuous: 2 crossings


@pytest.mark.parametrize(
    "call, needle",
    [
        (lambda: torques(None, PAPER_START_POSE, [0, 0, 0], [0, 0, 1]), "design must be a Design, got None"),
        (
            lambda: inverse_dynamics("paper", PAPER_START_POSE, [0, 0, 0], [0, 0, 1]),
            "design must be a Design",
        ),
        (lambda: torques(PAPER_DESIGN, "pose", [0, 0, 0], [0, 0, 1]), "x must be an array of numbers"),
        (lambda: plan_motion(PAPER_DESIGN, None), "spec must be a MotionSpec, got None"),
        (lambda: plan_motion(None, MotionSpec()), "design must be a Design, got None"),
        (lambda: plan_paper(method="nope"), r"method must be one of \['polynomial', 'crossing', 'optimal'\]"),
        (
            lambda: plan_motion(
                PAPER_DESIGN, MotionSpec(path=CPath(kind="polyline", points=np.zeros((0, 2))))
            ),
            "path points must hold at least one",
        ),
    ],
)
def test_a_wrong_argument_is_an_input_error_naming_it(call, needle):
    """These raised AttributeError, ValueError or IndexError."""
    with pytest.raises(InputError, match=needle):
        call()


def test_plan_paper_takes_a_method_by_its_value():
    assert plan_paper(method="polynomial", samples=101).spec.method is Method.POLYNOMIAL


# ---- 12 and 7: the closed loop ------------------------------------------------------------------
CT = ControllerSpec(kind="computed_torque")


def _run(plan, controller=CT, conditions=None, **kw):
    kw = {"seed": 0} | kw
    return run_closed_loop(
        PAPER_DESIGN, plan.trajectory, plan.dynamics.tau, controller, conditions or Conditions(), **kw
    )


@pytest.mark.parametrize(
    "kw, needle",
    [
        ({"seed": -1}, "seed must be >= 0, got -1"),
        ({"seed": 1.5}, "seed must be an integer"),
        (
            {"controller": "joint_pd"},
            r"controller must be a ControllerSpec, .*ControllerSpec\(kind='joint_pd'\)",
        ),
        ({"conditions": {"rate_hz": 100}}, "conditions must be a Conditions"),
        ({"perturb": "no"}, "perturb must be True or False"),
    ],
)
def test_run_closed_loop_names_a_wrong_argument(case2, kw, needle):
    with pytest.raises(InputError, match=needle):
        _run(case2, **kw)


def test_a_sensor_listed_twice_is_refused_as_the_toml_reader_does():
    with pytest.raises(InputError, match="sensors lists a sensor twice"):
        Conditions(sensors=["actuators", "platform", "platform"])


@pytest.mark.parametrize("rate", [20.0, 50.0])
@needs_mujoco
def test_a_non_finite_computed_torque_fails_its_run_saying_why_and_is_never_applied(case2, rate):
    """At 20 and 50 Hz (step 1 ms) 13 and 10 rows of .tau were NaN, MuJoCo printed 'Nan, Inf or huge
    value in CTRL', peak_tau was finite (nanmax) and reason said nothing of it."""
    r = _run(case2, conditions=Conditions(rate_hz=rate, timestep=1e-3))
    assert not r.success and r.peak_tau == math.inf
    assert "computed_torque controller's torque is not finite at t = " in r.reason, r.reason
    assert "the run stopped there, before applying it" in r.reason
    stop = int(np.argmax(~np.isfinite(r.tau).all(axis=1)))
    assert stop > 0 and f"(control sample {stop})" in r.reason  # what ran was applied, finite
    assert np.isfinite(r.tau[:stop]).all() and np.isnan(r.tau[stop:]).all()
    assert f"t = {r.time[stop]:.6g} s" in r.reason
    # the cause given: the pose the law predicted, out of reach of the nominal legs (checked here by
    # the inverse geometry, independently of the controller's kernel)
    m = re.search(r"predicted pose \[(\S+) m, (\S+) m, (\S+) rad\]", r.reason)
    pose = [float(v) for v in m.groups()]
    with pytest.raises(UnreachableError):
        inverse_geometry(PAPER_DESIGN, pose)


@needs_mujoco
def test_the_same_controller_at_its_usual_rate_has_no_such_failure(case2):
    """Not vacuous: at 1 kHz the same seed crosses, every torque finite and applied."""
    r = _run(case2)
    assert r.success and np.isfinite(r.tau).all() and math.isfinite(r.peak_tau)


@needs_mujoco
def test_a_rate_too_slow_for_the_plan_is_refused_naming_it(case2):
    """At 0.5 Hz the run had one control sample and reported peak_phi_error = 0.0."""
    events = plan_events(PAPER_DESIGN, case2.trajectory)
    np.testing.assert_allclose(events, [0.0, 0.5, 1.0, 1.5], atol=1e-3)  # start, two crossings, end
    with pytest.raises(InputError, match=r"conditions.rate_hz = 0.5 Hz is too slow for the plan") as exc:
        _run(case2, conditions=Conditions(rate_hz=0.5, timestep=1e-3))
    assert "give conditions.rate_hz >= 4 Hz" in str(exc.value), exc.value
    # the bound: two control periods in the shortest interval (0.5 s) is accepted, fewer is not
    assert MIN_PERIODS_BETWEEN_EVENTS == 2
    with pytest.raises(InputError, match="too slow"):
        _run(
            case2,
            controller=ControllerSpec(kind="feedforward"),
            conditions=Conditions(rate_hz=2.5, timestep=2e-3),
        )
    r = _run(
        case2,
        controller=ControllerSpec(kind="feedforward"),
        conditions=Conditions(rate_hz=4.0, timestep=1e-3),
    )
    assert len(r.time) == 7  # 1.7 s of plan and hold at 0.25 s


def test_a_wn_above_the_nyquist_pulsation_is_refused_not_an_overflow(case2):
    """wn = 1e308 said 'a value is too large to compute with ((34, ...))', naming nothing."""
    with pytest.raises(
        InputError,
        match=r"controller computed_torque: wn = 1e\+308 rad/s must be below pi \* conditions.rate_hz",
    ):
        _run(case2, controller=ControllerSpec(kind="computed_torque", wn=1e308))


def test_a_length_error_as_large_as_a_link_is_refused_naming_it(case2):
    """length_error = 0.5 blamed 'design field R must be > 0, got -0.121101' (the perturbed robot's)."""
    with pytest.raises(
        InputError,
        match=r"conditions.length_error = 0.5 m must be at most 0.099999 m: the design's shortest length, "
        "R = 0.1 m",
    ):
        _run(case2, conditions=Conditions(length_error=0.5))


def test_a_hold_of_too_many_periods_names_hold():
    with pytest.raises(
        InputError, match=r"hold = 1e\+09 s needs 1e\+12 control periods at rate_hz = 1000 Hz"
    ):
        Conditions(hold=1e9)


# ---- 10: a robustness spec that makes the study impossible, refused up front --------------------
@needs_mujoco
@needs_dask
@pytest.mark.parametrize(
    "text, needle",
    [
        ("[conditions]\nlength_error = 0.5\n", "conditions.length_error = 0.5 m must be at most"),
        (
            "[conditions]\nhold = 1e9\n",
            "conditions.hold = 1e+09 s needs 1e+12 control periods at conditions.rate_hz",
        ),
        (
            "[conditions]\nrate_hz = 0.5\ntimestep = 1e-3\n",
            "conditions.rate_hz = 0.5 Hz is too slow for plan case2",
        ),
        (
            '[[controllers]]\nkind = "computed_torque"\nwn = 1e308\n',
            "controllers[0].wn = 1e+308 rad/s must be below pi * conditions.rate_hz",
        ),
        (
            "[conditions]\nrate_hz = 10\ntimestep = 1e-3\n",
            "the default computed_torque controller's wn = 40 rad/s must be below "
            "pi * conditions.rate_hz = 31.4159",
        ),
        ("[conditions]\nrate_hz = 300\n", "conditions.rate_hz * conditions.timestep must divide 1"),
        (
            '[conditions]\nsensors = ["actuators", "platform", "platform"]\n',
            "conditions.sensors lists a sensor twice",
        ),
        (
            '[[controllers]]\nkind = "computed_torque"\nsine_zero = 0.2\nsine_full = 0.1\n',
            "controllers[0].sine_full must be > sine_zero (0.2), got 0.1",
        ),
        (  # audit of issue 20: "conditions.rate_hz ... too slow for the plan", no file, after work began
            "[calibration]\nenabled = true\nduration = 0.001\n",
            "conditions.rate_hz = 1000 Hz is too slow for the calibration motion of calibration.duration = "
            "0.001 s",
        ),
        (  # audit: "calibration.rotation_deg must be <= 3.14159, got 6.98132" (the bound and value in rad)
            "[calibration]\nrotation_deg = 400\n",
            "calibration.rotation_deg must be in [0, 180], got 400",
        ),
    ],
)
def test_a_spec_that_makes_the_study_impossible_is_refused_naming_key_and_file(
    case2_folder, tmp_path, text, needle
):
    spec = tmp_path / "study.toml"
    spec.write_text("seed = 1\nseeds = 1\n" + text)
    out = tmp_path / "study"
    with pytest.raises(rb.SpecError) as exc:
        rb.run_robustness(rb.load_spec(spec), [case2_folder], out, scheduler="synchronous")
    msg = str(exc.value)
    assert msg.startswith(f"{spec}: ") and needle in msg and "\n" not in msg, msg
    assert not out.exists()  # refused before any work


def test_the_spec_reader_has_no_message_remapping():
    """issue 21: robustness/spec.py remapped the dataclasses' messages with a regex; the checks now
    take the key's name at the source."""
    text = (ROOT / "src" / "decoupled_rrr" / "robustness" / "spec.py").read_text()
    assert "import re\n" not in text and "_reraise" not in text


@needs_mujoco
@needs_dask
def test_a_study_at_a_low_rate_reports_the_non_finite_torque_in_its_runs(case2_folder, tmp_path):
    """The CLI exited 0 with a finite peak_tau in runs.parquet and nothing in reason."""
    spec = rb.RobustnessSpec(
        seed=1, seeds=2, conditions=Conditions(rate_hz=20.0, timestep=1e-3), controllers=(CT,)
    )
    result = rb.run_robustness(spec, [case2_folder], tmp_path / "study", scheduler="synchronous")
    runs = result.runs
    assert len(runs) == 2 and not runs["success"].any()
    assert (runs["peak_tau"] == math.inf).all()
    assert runs["reason"].str.contains("controller's torque is not finite at t = ").all()


# ---- 13: trajectory CSVs ------------------------------------------------------------------------
def _csv(path: Path, header, rows):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)
    return path


def test_a_jerk_given_in_part_names_the_missing_columns(case2, tmp_path):
    """A file with only phiddd_rad_s3 said 'the file has no jerk columns'."""
    tr = case2.trajectory
    header = [
        "time_s",
        "x_m",
        "y_m",
        "phi_rad",
        "xd_m_s",
        "yd_m_s",
        "phid_rad_s",
        "xdd_m_s2",
        "ydd_m_s2",
        "phidd_rad_s2",
        "phiddd_rad_s3",
    ]
    rows = np.column_stack([tr.time, tr.x, tr.xd, tr.xdd, tr.xddd[:, 2]])[:10]
    f = _csv(tmp_path / "jerk.csv", header, rows.tolist())
    with pytest.raises(
        InputError,
        match=r"missing column\(s\) xddd_m_s3 \(or xddd\), yddd_m_s3 \(or yddd\) beside phiddd_rad_s3",
    ):
        read_trajectory_csv(f)
    r = subprocess.run(
        [EXE, "torques", "--trajectory", f, "--output", "-"], capture_output=True, text=True, env=_env()
    )
    assert (
        r.returncode == 2
        and "xddd_m_s3" in r.stderr
        and "yddd_m_s3" in r.stderr
        and "no jerk columns" not in r.stderr
    )


def test_a_t_s_time_column_of_an_earlier_version_reads_as_time_s(case2, tmp_path):
    tr = case2.trajectory
    cols = ["x_m", "y_m", "phi_rad", "xd_m_s", "yd_m_s", "phid_rad_s", "xdd_m_s2", "ydd_m_s2", "phidd_rad_s2"]
    rows = np.column_stack([tr.time, tr.x, tr.xd, tr.xdd])[::50].tolist()
    new, _, _ = read_trajectory_csv(_csv(tmp_path / "new.csv", ["time_s", *cols], rows))
    old, _, _ = read_trajectory_csv(_csv(tmp_path / "old.csv", ["t_s", *cols], rows))
    np.testing.assert_array_equal(old.time, new.time)
    np.testing.assert_array_equal(old.x, new.x)
    with pytest.raises(InputError, match="appears twice"):  # either name, once
        read_trajectory_csv(_csv(tmp_path / "both.csv", ["t_s", "time_s", *cols], [[r[0], *r] for r in rows]))


# ---- 8: SIGTERM ends a command as SIGINT does ---------------------------------------------------
GUARDED = textwrap.dedent(
    """
    import os, signal, sys, time
    from decoupled_rrr.cli.guard import run_command
    from decoupled_rrr.io.atomic import atomic_dir

    def work(args):
        with atomic_dir(sys.argv[1]) as tmp:
            (tmp / "half.txt").write_text("half")
            print("ready", flush=True)
            try:
                time.sleep(30)
            except BaseException:
                if sys.argv[2] == "replaced":  # as C code calling back into Python may do (matplotlib)
                    raise ValueError("Invalid bounding box") from None
                raise

    sys.exit(run_command("demo", work, None))
    """
)


@pytest.mark.serial
@pytest.mark.parametrize("how", ["raised", "replaced"])
def test_sigterm_removes_the_partial_folder_and_exits_143(tmp_path, how):
    """A SIGTERM (kill, timeout) ended the process at once: the atomic writer's .part stayed. An
    error the interrupt became on its way out is still the SIGTERM (reproduce said 'internal error
    ValueError: Invalid bounding box' once the interrupt was raised inside matplotlib)."""
    p = subprocess.Popen(
        [sys.executable, "-c", GUARDED, tmp_path / "out", how],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=_env(),
    )
    assert p.stdout.readline().strip() == "ready"
    assert [e.name for e in tmp_path.iterdir() if e.name.endswith(".part")]  # not vacuous: it is there
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=10)
    assert p.returncode == 143, err
    assert err.strip() == "decoupled-rrr demo: terminated (SIGTERM)"
    assert not list(tmp_path.iterdir())


@pytest.mark.serial
@pytest.mark.slow
@needs_mujoco
@needs_dask
def test_sigterm_during_a_robustness_study_leaves_no_worker(case2_folder, tmp_path):
    """kill -TERM of the driver during robustness --workers 2 left its workers alive (parent PID 1)."""
    args = [
        EXE,
        "robustness",
        "--plan",
        case2_folder,
        "--output",
        tmp_path / "study",
        "--seeds",
        "40",
        "--workers",
        "2",
        "--quiet",
    ]
    p = subprocess.Popen(
        args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True, env=_env()
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:  # until both workers run
        ps = [cmd for _, _, cmd in group_processes(p.pid)]
        if sum("spawn_main" in cmd for cmd in ps) >= 2:
            break
        if p.poll() is not None:
            pytest.fail(f"the study ended (exit {p.returncode}) before its workers ran: {p.communicate()[1]}")
        time.sleep(0.2)
    else:
        os.killpg(p.pid, signal.SIGKILL)
        pytest.fail(f"the workers never started; the group's processes: {ps}")
    time.sleep(2.0)
    os.kill(p.pid, signal.SIGTERM)  # the driver only, as kill PID does
    try:
        _, err = p.communicate(timeout=20)
        assert p.returncode == 143 and "terminated (SIGTERM)" in err and "Traceback" not in err, err
        assert not alive_in_group(p.pid, 5.0), "a worker outlived the study"
    finally:  # whatever failed, no process of the test outlives it
        with contextlib.suppress(ProcessLookupError):
            os.killpg(p.pid, signal.SIGKILL)


@pytest.mark.serial
@pytest.mark.slow
def test_sigterm_during_reproduce_leaves_no_partial_folder(tmp_path):
    """timeout 60 decoupled-rrr reproduce --frames 100000 left a 1.7 MB .repx.*.part in the parent."""
    parent = tmp_path / "parent"
    parent.mkdir()
    args = [
        EXE,
        "reproduce",
        "--output",
        parent / "repx",
        "--frames",
        "100000",
        "--no-simulation",
        "--robustness-seeds",
        "0",
        "--quiet",
    ]
    p = subprocess.Popen(
        args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True, env=_env()
    )
    deadline = time.monotonic() + 180
    while not list(parent.glob(".repx.*.part")):
        if time.monotonic() > deadline or p.poll() is not None:
            os.killpg(p.pid, signal.SIGKILL)
            pytest.fail("reproduce never started its output folder")
        time.sleep(0.1)
    time.sleep(3.0)
    os.kill(p.pid, signal.SIGTERM)
    try:
        _, err = p.communicate(timeout=30)
        assert p.returncode == 143 and "terminated (SIGTERM)" in err, err
        assert not list(parent.iterdir())
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(p.pid, signal.SIGKILL)
