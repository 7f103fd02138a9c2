"""Calibration (simulation.calibration): the identification against known robots, its Jacobian against
finite differences, the calibrated controller against the nominal one, the [calibration] table's errors."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from decoupled_rrr.design import PAPER_DESIGN
from decoupled_rrr.dynamics.inverse import inverse_dynamics
from decoupled_rrr.geometry import assembly_modes, inverse_geometry
from decoupled_rrr.robustness.spec import SpecError, parse_spec
from decoupled_rrr.simulation import calibration as cal
from decoupled_rrr.simulation import identification as ident
from decoupled_rrr.simulation.closed_loop import run_closed_loop
from decoupled_rrr.simulation.conditions import Conditions, ControllerKind, ControllerSpec, perturbed_design
from decoupled_rrr.trajectory import Trajectory

ENCODERS = Conditions(sensors=("actuators",))
"""The default conditions with the actuated encoders only (examples/robustness_encoders.toml)."""


def _known_robot(rng) -> object:
    """A robot up to 1 mm off on every identified parameter (lengths, O2 and O3)."""
    d = perturbed_design(PAPER_DESIGN, Conditions(length_error=1e-3), rng)
    x2, x3, y3 = rng.uniform(-1e-3, 1e-3, 3)
    return d.replace(xO2=d.xO2 + x2, xO3=d.xO3 + x3, yO3=d.yO3 + y3)


def _readings(design, motion):
    """Exact readings (q, phi) of ``design`` along the motion's poses, and the five-bar's mode."""
    return inverse_geometry(design, motion.x).q, motion.x[:, 2], int(assembly_modes(design, motion.x[0])[0])


@pytest.fixture(scope="module")
def motion():
    return cal.calibration_motion(PAPER_DESIGN, cal.CalibrationSpec())


def test_identification_recovers_a_known_robot_from_noiseless_readings(rng, motion):
    true = _known_robot(rng)
    q, phi, mu = _readings(true, motion)
    found, rms = ident.identify_kinematics(PAPER_DESIGN, q, phi, mu=mu)
    gauged = ident.in_gauge(true, PAPER_DESIGN)  # the true robot at the nominal size: the same angles
    err = ident.kinematic_vector(found) - ident.kinematic_vector(gauged)
    off = ident.kinematic_vector(true) - ident.kinematic_vector(PAPER_DESIGN)
    assert np.abs(off).max() > 2e-4  # not vacuous
    assert np.abs(err).max() < 1e-9, err
    assert rms < 1e-12
    assert math.isclose(ident.kinematic_vector(found).sum(), ident.kinematic_vector(PAPER_DESIGN).sum())
    assert (found.m1, found.I2, found.Ip) == (PAPER_DESIGN.m1, PAPER_DESIGN.I2, PAPER_DESIGN.Ip)


def test_closure_residual_vanishes_on_the_true_robot_and_not_on_the_nominal_one(rng, motion):
    true = _known_robot(rng)
    q, phi, mu = _readings(true, motion)
    assert np.abs(ident.closure_residual(ident.kinematic_vector(true), q, phi, mu=mu)).max() < 1e-12
    assert np.abs(ident.closure_residual(ident.kinematic_vector(PAPER_DESIGN), q, phi, mu=mu)).max() > 1e-4


def test_closure_jacobian_matches_central_differences(rng, motion):
    true = _known_robot(rng)
    q, phi, mu = _readings(true, motion)
    q, phi = q[::25], phi[::25]
    p = ident.kinematic_vector(PAPER_DESIGN) + rng.uniform(-1e-3, 1e-3, 10)
    J = ident.closure_jacobian(p, q, phi, mu=mu)
    h = 1e-6
    fd = np.empty_like(J)
    for j in range(10):
        dp = np.zeros(10)
        dp[j] = h
        fd[:, j] = (
            ident.closure_residual(p + dp, q, phi, mu=mu) - ident.closure_residual(p - dp, q, phi, mu=mu)
        ) / (2 * h)
    assert np.abs(J - fd).max() < 1e-7 * np.abs(J).max()
    # g is homogeneous of degree 1 in p (the readings are angles): Euler's identity J p = g
    g = ident.closure_residual(p, q, phi, mu=mu)
    assert np.abs(g).max() > 1e-5  # off the closure: the identity is not 0 = 0
    assert np.abs(J @ p - g).max() < 1e-12


def test_angles_alone_cannot_tell_a_scaled_robot(motion):
    """Why a gauge: scaling every length and base position leaves every reading (angles) unchanged: the
    closure holds on the scaled robot, and the Jacobian has the scale in its null space."""
    q, phi, mu = _readings(PAPER_DESIGN, motion)
    s = 1.01
    scaled = PAPER_DESIGN.replace(
        R=s * PAPER_DESIGN.R,
        L1=tuple(s * v for v in PAPER_DESIGN.L1),
        L2=tuple(s * v for v in PAPER_DESIGN.L2),
        xO2=s * PAPER_DESIGN.xO2,
        xO3=s * PAPER_DESIGN.xO3,
        yO3=s * PAPER_DESIGN.yO3,
    )
    g = ident.closure_residual(ident.kinematic_vector(scaled), q, phi, mu=mu)
    assert np.abs(g).max() < 1e-12


def test_friction_is_recovered_from_torques_the_model_explains_but_for_it(motion):
    """u = tau(x, xd, xdd) + f_v qd + f_c sign(qd) on the nominal robot: the friction comes back."""
    m = cal.calibration_motion(PAPER_DESIGN, cal.CalibrationSpec(), samples_per_second=1000)
    idm = inverse_dynamics(PAPER_DESIGN, m.x, m.xd, m.xdd)
    fv, fc = np.array([0.01, 0.02, 0.015]), np.array([0.02, 0.03, 0.01])
    # the torque over [t_k, t_k+1) is the model's at the period's middle
    mid = inverse_dynamics(
        PAPER_DESIGN, *(0.5 * (v[:-1] + v[1:]) for v in (m.x, m.xd, m.xdd))
    )  # the rates of a smooth motion, averaged: second order in the period
    u = np.vstack([mid.tau + fv * mid.qd + fc * np.sign(mid.qd), np.zeros((1, 3))])
    viscous, coulomb = ident.identify_friction(PAPER_DESIGN, m.time, m.x, idm.q, u)
    assert np.abs(viscous - fv).max() < 2e-3
    assert np.abs(coulomb - fc).max() < 2e-3


def _rotation_plan():
    """A rest-to-rest quintic turn of phi by 0.8 rad in 0.5 s at the paper's C, off the singularities."""
    t = np.linspace(0.0, 0.5, 251)
    s = t / 0.5
    b = 10 * s**3 - 15 * s**4 + 6 * s**5
    bd = (30 * s**2 - 60 * s**3 + 30 * s**4) / 0.5
    bdd = (60 * s - 180 * s**2 + 120 * s**3) / 0.25
    x = np.column_stack([np.full_like(t, -0.1), np.full_like(t, 0.45), 3.9 + 0.8 * b])
    zero = np.zeros_like(t)
    xd = np.column_stack([zero, zero, 0.8 * bd])
    xdd = np.column_stack([zero, zero, 0.8 * bdd])
    tr = Trajectory(time=t, x=x, xd=xd, xdd=xdd)
    return tr, inverse_dynamics(PAPER_DESIGN, x, xd, xdd).tau


@pytest.fixture(scope="module")
def calibrated_runs():
    """Joint PD on the encoders only, nominal and calibrated, on two robots (seeds 3 and 4)."""
    tr, tau = _rotation_plan()
    spec = cal.CalibrationSpec(duration=2.0)
    pd = ControllerSpec(kind=ControllerKind.JOINT_PD)
    out = []
    for seed in (3, 4):
        model = cal.calibrate(PAPER_DESIGN, ENCODERS, spec, seed=seed)
        before = run_closed_loop(PAPER_DESIGN, tr, tau, pd, ENCODERS, seed=seed)
        after = run_closed_loop(PAPER_DESIGN, tr, tau, pd, ENCODERS, seed=seed, calibrated=model)
        out.append((model, before, after))
    return out


def test_the_calibrated_controller_ends_nearer_the_goal(calibrated_runs):
    for model, before, after in calibrated_runs:
        assert model.kinematics_identified
        assert before.final_phi_error > 3e-3  # the nominal model's bias (docs/control.md)
        assert after.final_phi_error < before.final_phi_error / 3
        assert after.final_phi_error < 2e-3


def test_the_identified_friction_of_leg_3_is_near_the_simulated_one(calibrated_runs):
    """The robot's friction is 0.01 N m s/rad and 0.02 N m on each actuated joint (the conditions). q13
    turns fast on the calibration motion and its estimate is near; q11 and q12 turn slowly, where
    MuJoCo's dry friction (``frictionloss``, a soft constraint) is smooth in the velocity, and their
    viscous estimate is biased (docs/control.md): only leg 3's is held here."""
    for model, _, _ in calibrated_runs:
        assert abs(model.coulomb[2] - ENCODERS.coulomb) < 0.006, model.coulomb
        assert abs(model.viscous[2] - ENCODERS.viscous) < 0.006, model.viscous


# ---- the [calibration] table -----------------------------------------------------------------------
@pytest.mark.parametrize(
    ("table", "named"),
    [
        ("bogus = 1", "calibration.bogus"),
        ("duration = -1.0", "calibration.duration"),
        ("amplitude = 'wide'", "calibration.amplitude"),
        ("noise = 1.0", "calibration.noise"),
        ("rotation = 0.5", "calibration.rotation"),
        ("centre = [0.1]", "calibration.centre"),
        ("sensors = ['camera']", "calibration.sensors"),
        ("sensors = ['platform']", "calibration.sensors"),
        ("enabled = 1", "calibration.enabled"),
    ],
)
def test_bad_calibration_keys_are_one_line_errors_naming_them(table, named):
    import tomllib

    with pytest.raises(SpecError) as e:
        parse_spec(tomllib.loads(f"seed = 1\n[calibration]\n{table}\n"), file="study.toml")
    text = str(e.value)
    assert "\n" not in text and "study.toml" in text and named in text, text


def test_a_calibration_table_is_read_with_its_units():
    import tomllib

    spec = parse_spec(
        tomllib.loads("seed = 1\n[calibration]\nduration = 2.0\nrotation_deg = 30.0\nenabled = true\n"),
        file="study.toml",
    )
    assert spec.calibrate and spec.calibration.duration == 2.0
    assert math.isclose(spec.calibration.rotation, math.radians(30.0))
    assert spec.calibration_summary()["enabled"] is True
    off = parse_spec(tomllib.loads("seed = 1\n"), file="study.toml")
    assert not off.calibrate and off.with_calibration().calibrate
    assert "calibration" not in off.normalised() and "calibration" in off.with_calibration().normalised()


def test_the_command_line_offers_calibrate_and_names_a_bad_calibration_key(tmp_path):
    import subprocess
    import sys

    exe = [sys.executable, "-m", "decoupled_rrr"]  # the command decoupled-rrr, on this interpreter's path
    r = subprocess.run([*exe, "robustness", "--help"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "--calibrate" in r.stdout
    bad = tmp_path / "bad.toml"
    bad.write_text("seed = 1\n[calibration]\nduraton = 2.0\n")
    args = [
        "robustness",
        "--plan",
        tmp_path / "nowhere",
        "--spec",
        bad,
        "--output",
        tmp_path / "o",
        "--calibrate",
    ]
    r = subprocess.run([*exe, *map(str, args)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert r.stderr.count("\n") == 1 and "calibration.duraton" in r.stderr and str(bad) in r.stderr


@pytest.mark.slow  # a plan, a calibration and a closed-loop run: about 10 s of CPU
def test_a_calibrated_study_shows_its_runs_apart(tmp_path):
    """``run_robustness`` with calibration on: every run says so (``calibrated``), summary.json says
    calibration was on and with which settings, and the study is not the uncalibrated one's (its hash)."""
    import json

    from decoupled_rrr import robustness as rb
    from decoupled_rrr.formats.plans import write_plan
    from decoupled_rrr.planning import MotionSpec, plan_motion

    plan = tmp_path / "case2"
    write_plan(plan_motion(PAPER_DESIGN, MotionSpec()), plan)
    spec = rb.RobustnessSpec(
        seed=3, seeds=1, controllers=(ControllerSpec(kind=ControllerKind.JOINT_PD),)
    ).with_calibration()
    on = rb.run_robustness(spec, [plan], tmp_path / "on", scheduler="synchronous")
    assert on.complete and on.runs is not None
    assert on.runs["calibrated"].tolist() == [True]
    summary = json.loads((tmp_path / "on" / "summary.json").read_text())
    assert summary["calibration"]["enabled"] is True
    assert summary["calibration"]["duration"] == spec.calibration.duration
    off = spec.with_calibration(False)
    assert off.normalised() != spec.normalised()


@pytest.mark.slow  # a plan, one calibration and two closed-loop runs: about 10 s of CPU
def test_a_calibrated_study_calibrates_each_robot_once_for_all_its_controllers(tmp_path, monkeypatch):
    """Two controllers' parts of one robot run at once on two threads: each part calibrated its robot
    itself before (the per-process cache is empty for both), so the robot was calibrated twice; the
    calibration is one Dask task now, shared by the parts, and both controllers get the same model."""
    from decoupled_rrr import robustness as rb
    from decoupled_rrr.formats.plans import write_plan
    from decoupled_rrr.planning import MotionSpec, plan_motion
    from decoupled_rrr.robustness import task

    calls = []
    real = cal.calibrate

    def counted(design, conditions, spec=None, *, seed):
        calls.append(seed)
        return real(design, conditions, spec, seed=seed)

    monkeypatch.setattr(cal, "calibrate", counted)
    task._calibrated.cache_clear()
    plan = tmp_path / "case2"
    write_plan(plan_motion(PAPER_DESIGN, MotionSpec()), plan)
    pd = ControllerSpec(kind=ControllerKind.JOINT_PD)
    stiff = ControllerSpec(kind=ControllerKind.JOINT_PD, name="stiff", kp=400.0)
    spec = rb.RobustnessSpec(
        seed=3,
        seeds=1,
        conditions=ENCODERS,
        controllers=(pd, stiff),
        calibration=cal.CalibrationSpec(duration=2.0),
    ).with_calibration()
    out = rb.run_robustness(spec, [plan], tmp_path / "on", scheduler="threads", workers=2)
    assert out.complete and out.runs["calibrated"].tolist() == [True, True]
    assert len(calls) == 1, calls
    task._calibrated.cache_clear()


def test_a_calibration_at_250_hz_identifies_a_model_closer_than_the_nominal_one():
    # 51 samples at 250 Hz (0.2 s) flattened the motion itself: the model identified was 2.3 mm off
    # against 0.42 mm for the nominal one (docs/control.md, Calibration); 13 samples (0.051 s) now.
    # (robustness --calibrate refuses 250 Hz, below MIN_RATE: another robot is off there with any window)
    c = replace(ENCODERS, rate_hz=250.0, length_error=5e-4)
    seed = 4
    true = ident.kinematic_vector(
        ident.in_gauge(perturbed_design(PAPER_DESIGN, c, np.random.default_rng(seed)), PAPER_DESIGN)
    )
    model = cal.calibrate(PAPER_DESIGN, c, seed=seed)
    nominal = np.abs(ident.kinematic_vector(PAPER_DESIGN) - true).max()
    found = np.abs(ident.kinematic_vector(model.design) - true).max()
    assert cal.smoothing_samples(c.period) == 13
    assert nominal > 3e-4  # not vacuous
    assert found < nominal / 2, (found, nominal)  # main: 2.3 mm against 0.42
