"""The sampled-data controllers on a perturbed robot (issue 12): docs/control.md."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("mujoco")

from decoupled_rrr.design import PAPER_DESIGN  # noqa: E402
from decoupled_rrr.dynamics import crossing_acceleration, crossing_residual  # noqa: E402
from decoupled_rrr.dynamics.kernel import constants  # noqa: E402
from decoupled_rrr.errors import InputError  # noqa: E402
from decoupled_rrr.kernels import backends  # noqa: E402
from decoupled_rrr.planning import Method, MotionSpec, plan_motion, plan_paper  # noqa: E402
from decoupled_rrr.simulation.closed_loop import _quantise, robot_model, run_closed_loop  # noqa: E402
from decoupled_rrr.simulation.conditions import (
    STRESS,
    Conditions,
    ControllerKind,
    ControllerSpec,  # noqa: E402
    perturbed_design,
)
from decoupled_rrr.singularities import orientation_singularities  # noqa: E402

IDEAL = Conditions(
    mass_error=0, inertia_error=0, length_error=0, viscous=0, coulomb=0, delay_periods=0, encoder_bits=32
)


def _run(plan, kind, conditions, seed=0, **kw):
    return run_closed_loop(
        PAPER_DESIGN,
        plan.trajectory,
        plan.dynamics.tau,
        ControllerSpec(kind=kind),
        conditions,
        seed=seed,
        **kw,
    )


# ---- conditions and the perturbed robot ------------------------------------------------------
def test_conditions_refuse_a_rate_that_does_not_divide_the_step():
    with pytest.raises(InputError, match="rate_hz \\* timestep must divide 1"):
        Conditions(rate_hz=300.0, timestep=2e-4)
    assert Conditions(rate_hz=500.0).steps_per_period == 10
    with pytest.raises(InputError, match="sensors must include 'actuators'"):
        Conditions(sensors=("platform",))


def test_perturbed_design_stays_within_the_errors(rng):
    c = Conditions()
    for seed in range(20):
        d = perturbed_design(PAPER_DESIGN, c, np.random.default_rng(seed))
        assert np.abs(np.subtract(d.L1, PAPER_DESIGN.L1)).max() <= c.length_error
        assert abs(d.R - PAPER_DESIGN.R) <= c.length_error
        assert np.all(np.abs(np.divide(d.m2, PAPER_DESIGN.m2) - 1) <= c.mass_error)
        IG, IG0 = (
            d.Ip - d.mp * (d.rp * d.R) ** 2,
            PAPER_DESIGN.Ip - PAPER_DESIGN.mp * (PAPER_DESIGN.rp * PAPER_DESIGN.R) ** 2,
        )
        assert abs(IG / IG0 - 1) <= c.inertia_error + 1e-12
    zero = Conditions(mass_error=0, inertia_error=0, length_error=0)
    d0 = perturbed_design(PAPER_DESIGN, zero, np.random.default_rng(1))
    np.testing.assert_allclose(
        [d0.R, d0.Ip, *d0.L1, *d0.m1],
        [PAPER_DESIGN.R, PAPER_DESIGN.Ip, *PAPER_DESIGN.L1, *PAPER_DESIGN.m1],
        rtol=1e-14,
    )


def test_friction_is_on_the_actuated_joints_only():
    robot, model = robot_model(PAPER_DESIGN, STRESS, [-0.1, 0.45, math.pi / 2], np.random.default_rng(0))
    np.testing.assert_array_equal(model.dof_damping, [0.02, 0, 0, 0.02, 0, 0.02, 0])
    np.testing.assert_array_equal(model.dof_frictionloss, [0.05, 0, 0, 0.05, 0, 0.05, 0])
    assert robot != PAPER_DESIGN
    _, ideal = robot_model(PAPER_DESIGN, STRESS, [-0.1, 0.45, math.pi / 2], None)
    assert not ideal.dof_damping.any() and not ideal.dof_frictionloss.any()


def test_encoder_quantiser_rounds_to_the_nearest_count():
    r = Conditions(encoder_bits=16).resolution
    assert r == 2 * math.pi / 65536
    for v in (0.0, 1.2345678, -2.5, 3 * r + 0.49 * r, 3 * r + 0.51 * r):
        qv = _quantise(v, r)
        assert abs(qv - v) <= r / 2 + 1e-15 and abs(qv / r - round(qv / r)) < 1e-9


# ---- the crossing-consistent acceleration ----------------------------------------------------
def test_phidd_star_of_the_controller_is_the_crossing_acceleration_at_a_singular_pose():
    """The controller's affine solve for t_s^T w_p = 0 agrees with dynamics.crossing_acceleration."""
    k, model = constants(PAPER_DESIGN), backends.SCALAR.model
    for phi in orientation_singularities(PAPER_DESIGN, (-0.1, 0.45)).phi:
        x, xd, aC = [-0.1, 0.45, phi], [0.01, -0.02, 1.3], (0.2, -0.1)
        w0 = model(k, *x, *xd, *aC, 0.0).wp3
        w1 = model(k, *x, *xd, *aC, 1.0).wp3
        star = -w0 / (w1 - w0)
        ref = float(crossing_acceleration(PAPER_DESIGN, x, xd, [*aC, 0.0]))
        assert star == pytest.approx(ref, rel=1e-9)
        assert abs(float(crossing_residual(PAPER_DESIGN, x, xd, [*aC, star]))) < 1e-12


# ---- closed loops ----------------------------------------------------------------------------
def test_ideal_robot_computed_torque_tracks_and_held_feedforward_drifts(case2):
    ct = _run(case2, ControllerKind.COMPUTED_TORQUE, IDEAL, perturb=False)
    ff = _run(case2, ControllerKind.FEEDFORWARD, IDEAL, perturb=False)
    assert ct.success and ct.crossings_made == ct.crossings_planned == 2
    assert ct.peak_phi_error < 0.01 and ct.final_phi_error < 1e-4
    # the plan's exact torques, held over 1 ms periods, are not the plan's torques: the motion drifts
    assert ff.crossings_made == 2 and ff.final_phi_error > 0.1
    assert ct.time[1] - ct.time[0] == pytest.approx(1e-3)


def test_the_C_error_is_that_of_the_simulated_point_C_against_the_plan(case2):
    """peak/final_C_error (issue 25 item 2) are max |C - C_plan| over the control instants and
    |C - C_goal| at the end; C is checked against the recorded joints through the perturbed robot's
    own five-bar (|C - A_i| = L2_i), C_plan is the plan's sample at each instant (1 ms grid, 1 kHz)."""
    c = Conditions()
    r = _run(case2, ControllerKind.COMPUTED_TORQUE, c, seed=0)
    robot = perturbed_design(PAPER_DESIGN, c, np.random.default_rng(0))  # robot_model's draw
    for i in (0, 1):  # the simulated C closes legs 1 and 2 of the simulated robot at its joints
        A = robot.base[i] + robot.L1[i] * np.stack([np.cos(r.q[:, i]), np.sin(r.q[:, i])], axis=1)
        np.testing.assert_allclose(np.linalg.norm(r.C - A, axis=1), robot.L2[i], atol=1e-6)
    tr = case2.trajectory
    k = np.minimum(np.rint((r.time - tr.time[0]) / 1e-3).astype(int), len(tr.time) - 1)
    assert np.allclose(tr.time[k], np.minimum(r.time, tr.time[-1]), atol=1e-12)
    error = np.linalg.norm(r.C - tr.x[k, :2], axis=1)
    assert r.peak_C_error == pytest.approx(error.max(), rel=1e-9, abs=1e-15)
    assert r.final_C_error == pytest.approx(np.linalg.norm(r.C[-1] - tr.x[-1, :2]), rel=1e-9)
    assert 1e-4 < r.peak_C_error < 1e-3  # measured 3.6e-4 m (0.5 mm length errors)
    ideal = _run(case2, ControllerKind.COMPUTED_TORQUE, IDEAL, perturb=False)
    assert ideal.peak_C_error < 1e-4 and ideal.final_C_error < 1e-7  # measured 4.4e-5 m and 1e-9 m
    assert ideal.row()["peak_C_error"] == ideal.peak_C_error


def test_default_conditions_feedforward_fails_and_computed_torque_crosses(case2):
    c = Conditions()
    ff = [_run(case2, ControllerKind.FEEDFORWARD, c, seed=s) for s in range(4)]
    ct = [_run(case2, ControllerKind.COMPUTED_TORQUE, c, seed=s) for s in range(4)]
    assert not any(r.success for r in ff)
    assert all(r.success for r in ct), [r.reason for r in ct]
    assert max(r.peak_phi_error for r in ct) < 0.05 and max(r.final_phi_error for r in ct) < 0.01
    peak = float(np.abs(case2.dynamics.tau).max())
    assert max(r.peak_tau for r in ct) <= 1.5 * peak * (1 + 1e-12)


def test_a_failed_run_says_which_crossing_went_wrong(case2):
    r = _run(case2, ControllerKind.FEEDFORWARD, Conditions(), seed=0)
    assert not r.success and ("flips for 2 planned" in r.reason or "after the hold" in r.reason)


@pytest.mark.slow
def test_fast_crossing_plan_crosses_on_encoders_alone():
    """The crossing speed decides: with min_speed the encoder-only joint PD crosses where Case 2 does not."""
    fast = plan_motion(PAPER_DESIGN, MotionSpec(method=Method.CROSSING, min_speed=3.5))
    assert fast.crossing_speeds.min() >= 3.5 - 1e-9 and fast.sensors_needed == ("actuators",)
    assert plan_paper().sensors_needed == ("actuators", "platform")
    c = Conditions(sensors=("actuators",))
    runs = [_run(fast, ControllerKind.JOINT_PD, c, seed=s) for s in range(8)]
    assert all(r.success for r in runs), [r.reason for r in runs]


def test_delay_applies_the_plan_torque_first(case2):
    """With 2 periods of delay the first two periods carry the plan's torque; the computed-torque
    law, aiming at the middle of its application interval, still crosses (joint PD does not: the
    slow first crossing of Case 2 bounces back on the nominal robot already)."""
    c = Conditions(delay_periods=2, mass_error=0, inertia_error=0, length_error=0)
    r = _run(case2, ControllerKind.COMPUTED_TORQUE, c, perturb=False)
    tau0 = case2.dynamics.tau[0]
    assert np.abs(r.tau[0] - tau0).max() < 0.05 and np.abs(r.tau[1] - tau0).max() < 0.05
    assert r.success
