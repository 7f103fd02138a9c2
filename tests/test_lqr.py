"""The time-varying LQR along a plan (issue 25, item 4): simulation.lqr and kind "lqr"."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
import scipy.linalg

pytest.importorskip("mujoco")

from decoupled_rrr import robustness as rb  # noqa: E402
from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE  # noqa: E402
from decoupled_rrr.dynamics import inverse_dynamics  # noqa: E402
from decoupled_rrr.errors import InputError  # noqa: E402
from decoupled_rrr.formats.plans import write_plan  # noqa: E402
from decoupled_rrr.planning import MotionSpec, plan_motion  # noqa: E402
from decoupled_rrr.simulation import lqr  # noqa: E402
from decoupled_rrr.simulation.closed_loop import run_closed_loop  # noqa: E402
from decoupled_rrr.simulation.conditions import LQR_Q, LQR_R, Conditions, ControllerKind, ControllerSpec  # noqa: E402

IDEAL = Conditions(
    mass_error=0, inertia_error=0, length_error=0, viscous=0, coulomb=0, delay_periods=0, encoder_bits=32
)
Q, R = np.diag(LQR_Q), np.diag(LQR_R)


def _states(rng, n):
    x = np.asarray(PAPER_START_POSE) + rng.uniform(-0.02, 0.02, (n, 3)) * [1, 1, 10]
    return x, rng.normal(size=(n, 3)) * [0.1, 0.1, 2.0], rng.normal(size=(n, 3)) * [1, 1, 10]


# ---- the model in platform coordinates ------------------------------------------------------
def test_forward_dynamics_inverts_the_inverse_dynamic_model(rng):
    x, xd, xdd = _states(rng, 30)
    tau = inverse_dynamics(PAPER_DESIGN, x, xd, xdd).tau
    np.testing.assert_allclose(lqr.forward_dynamics(PAPER_DESIGN, x, xd, tau), xdd, rtol=1e-9, atol=1e-9)
    M, _, _ = lqr._mass_and_bias(PAPER_DESIGN, x, xd)
    np.testing.assert_allclose(M, np.swapaxes(M, 1, 2), rtol=0, atol=1e-12 * np.abs(M).max())
    assert np.linalg.eigvalsh(M).min() > 0  # the mass matrix in x: symmetric positive definite


def test_mass_matrix_stays_regular_on_the_singularity(case2):
    """On the plan's crossing sample A is singular, M is not: the state x stays valid there."""
    tr = case2.trajectory
    i = int(np.argmin(np.abs(case2.dynamics.sine)))
    _, G = lqr.generalised_force(PAPER_DESIGN, tr.x[i], tr.xd[i], tr.xdd[i])
    M, _, _ = lqr._mass_and_bias(PAPER_DESIGN, tr.x[[0, i]], tr.xd[[0, i]])
    assert abs(np.linalg.det(G[0])) < 1e-6 * np.abs(G[0]).max() ** 3  # not vacuous: det A ~ 0
    low = np.linalg.eigvalsh(M).min(axis=1)  # at the start and on the singularity
    assert low[1] > 0.5 * low[0] > 0


def test_damped_inverse_sees_the_pose_except_along_t_s(case2, monkeypatch):
    """dx = C^+ dq, C = dq/dx (finite differences of the IGM): undamped, the exact inverse away from the
    singularity; damped (the default), blind at it to a pose error along t_s = [0, 0, 1] (which moves
    no encoder) and still seeing C's errors; everywhere it shrinks, never amplifies (eigenvalues of
    C^+ C in (0, 1], in the coordinates (x, y, R phi))."""
    from decoupled_rrr.geometry import inverse_geometry

    tr = case2.trajectory
    i = int(np.argmin(np.abs(case2.dynamics.sine)))
    x = tr.x[[0, 200, i]]
    h = 1e-7
    C = np.stack(
        [
            (inverse_geometry(PAPER_DESIGN, x + h * e).q - inverse_geometry(PAPER_DESIGN, x - h * e).q)
            / (2 * h)
            for e in np.eye(3)
        ],
        axis=-1,
    )
    P = lqr.damped_inverse(PAPER_DESIGN, x)
    assert np.abs(C[2] @ [0, 0, 1.0]).max() < 1e-6  # not vacuous: phi moves no encoder there
    PC = P[2] @ C[2]
    assert abs(PC[2, 2]) < 0.01 and np.abs(PC[:2, :2] - np.eye(2)).max() < 0.03
    scale = np.array([1.0, 1.0, PAPER_DESIGN.R])
    for k in range(3):
        ev = np.linalg.eigvals((P[k] @ C[k]) * scale[:, None] / scale[None, :])
        assert np.all((ev.real > -1e-9) & (ev.real <= 1 + 1e-9)) and np.abs(ev.imag).max() < 1e-9
    monkeypatch.setattr(lqr, "DAMPING", 1e-7)
    P = lqr.damped_inverse(PAPER_DESIGN, x[:2])
    np.testing.assert_allclose(P @ C[:2], np.broadcast_to(np.eye(3), (2, 3, 3)), atol=1e-6)


def test_linearisation_against_finite_differences(rng, case2):
    """The first-order remainder of f(z + h v) shrinks as h^2 (ratio 4 per halving): A_c, B_c are
    the derivatives, at random states and at the plan's samples through the singularity."""
    x, xd, _ = _states(rng, 6)
    tau = rng.normal(size=(6, 3))
    tr = case2.trajectory
    pick = np.linspace(0, len(tr.time) - 1, 12).astype(int)
    x = np.vstack([x, tr.x[pick]])
    xd = np.vstack([xd, tr.xd[pick]])
    tau = np.vstack([tau, case2.dynamics.tau[pick]])
    Ac, Bc = lqr.linearise(PAPER_DESIGN, x, xd, tau)
    v = rng.normal(size=(len(x), 9)) * [1e-3, 1e-3, 1e-2, 1e-2, 1e-2, 1e-1, 1e-1, 1e-1, 1e-1]
    f0 = lqr.forward_dynamics(PAPER_DESIGN, x, xd, tau)
    lin = np.einsum("nij,nj->ni", Ac[:, 3:], v[:, :6]) + np.einsum("nij,nj->ni", Bc[:, 3:], v[:, 6:])
    rem = []
    for h in (0.25, 0.125, 0.0625):
        f = lqr.forward_dynamics(PAPER_DESIGN, x + h * v[:, :3], xd + h * v[:, 3:6], tau + h * v[:, 6:])
        rem.append(np.linalg.norm(f - f0 - h * lin, axis=1))
    rem = np.array(rem)
    assert np.all(rem[0] < 0.05 * np.linalg.norm(lin, axis=1))
    np.testing.assert_allclose(rem[0] / rem[1], 4.0, rtol=0.1)
    np.testing.assert_allclose(rem[1] / rem[2], 4.0, rtol=0.1)
    np.testing.assert_array_equal(Ac[:, :3, 3:], np.broadcast_to(np.eye(3), (len(x), 3, 3)))


def test_batched_expm_matches_scipy(rng):
    a = rng.normal(size=(4, 9, 9)) * np.array([0.01, 0.1, 0.3, 1.0])[:, None, None]  # a period's sizes
    np.testing.assert_allclose(lqr.expm(a), [scipy.linalg.expm(m) for m in a], rtol=1e-11, atol=1e-13)


# ---- the Riccati recursion ------------------------------------------------------------------
@pytest.fixture(scope="module")
def frozen():
    """The robot linearised at rest at its start pose (a time-invariant point)."""
    x = np.asarray(PAPER_START_POSE, dtype=float)[None]
    zero = np.zeros((1, 3))
    return lqr.linearise(PAPER_DESIGN, x, zero, zero)


def test_riccati_recursion_converges_to_the_stationary_solution(frozen):
    Ac, Bc = frozen
    T = 1e-3
    Phi, Gam = lqr.sampled_system(Ac, Bc, T)
    n = 1500
    K, P = lqr.riccati_gains(np.repeat(Phi, n, 0), np.repeat(Gam, n, 0), Q, R, T, P_end=Q * T)
    P_are = scipy.linalg.solve_discrete_are(Phi[0], Gam[0], Q * T, R * T)
    np.testing.assert_allclose(P[0], P_are, rtol=1e-6, atol=1e-9 * np.abs(P_are).max())
    F, H = Phi[0], Gam[0]  # and P[0] satisfies the discrete algebraic Riccati equation
    resid = F.T @ P[0] @ F - P[0] - F.T @ P[0] @ H @ np.linalg.solve(R * T + H.T @ P[0] @ H, H.T @ P[0] @ F)
    assert np.abs(resid + Q * T).max() < 1e-6 * np.abs(P_are).max()
    assert np.abs(P[-1] - P[0]).max() > 1e-3 * np.abs(P_are).max()  # not vacuous: it did converge


def test_sampled_gain_tends_to_the_continuous_lqr(frozen):
    """As T -> 0 the sampled LQR's gain is the continuous one (scipy's solve_continuous_are)."""
    Ac, Bc = frozen
    P_c = scipy.linalg.solve_continuous_are(Ac[0], Bc[0], Q, R)
    K_c = np.linalg.solve(R, Bc[0].T @ P_c)
    err = []
    for T in (1e-3, 1e-4):
        Phi, Gam = lqr.sampled_system(Ac, Bc, T)
        K, _ = lqr.riccati_gains(Phi, Gam, Q, R, T)  # one step from the stationary P_end
        err.append(np.abs(K[0] - K_c).max() / np.abs(K_c).max())
    assert err[1] < 0.02 and err[1] < 0.3 * err[0], err


# ---- the controller ---------------------------------------------------------------------------
def test_lqr_on_the_ideal_robot_tracks_case2_through_its_crossings(case2):
    r = run_closed_loop(
        PAPER_DESIGN,
        case2.trajectory,
        case2.dynamics.tau,
        ControllerSpec(kind="lqr"),
        IDEAL,
        seed=0,
        perturb=False,
    )
    assert r.success and r.crossings_made == r.crossings_planned == r.platform_flips == 2, r.reason
    assert r.peak_phi_error < 0.01 and r.final_phi_error < 1e-4
    assert r.peak_tau < 1.1 * np.abs(case2.dynamics.tau).max()


def test_lqr_on_the_encoders_alone_crosses_the_optimised_plan():
    """Without the platform sensor (the damped inverse of dq/dx gives the pose error; 20/20 robots
    measured, docs/control.md): one perturbed robot crosses both singularities as planned."""
    from decoupled_rrr.planning import Method, plan_paper
    from decoupled_rrr.simulation.conditions import Sensor

    plan = plan_paper(method=Method.OPTIMAL)
    c = Conditions(sensors=(Sensor.ACTUATORS,))
    r = run_closed_loop(
        PAPER_DESIGN, plan.trajectory, plan.dynamics.tau, ControllerSpec(kind="lqr"), c, seed=3
    )
    assert r.success and r.crossings_made == r.platform_flips == 2, r.reason
    assert r.peak_phi_error > 0.02  # not vacuous: phi unmeasured (0.0044 at most with the sensor)


def test_the_study_task_runs_the_lqr_on_perturbed_robots(case2):
    """A study's task (one plan, one controller, two seeds) and its summary, without Dask or plots."""
    spec = ControllerSpec(kind="lqr")
    cols = rb.run_part(PAPER_DESIGN, case2.trajectory, case2.dynamics.tau, spec, Conditions(), [0, 1], [5, 6])
    rows = pd.DataFrame({k: cols[k] for k in rb.RUN_COLUMNS}).assign(
        plan="case2", controller="lqr", kind="lqr"
    )
    assert rows["success"].all() and (rows["crossings_made"] == 2).all(), rows["reason"].tolist()
    assert rows["peak_phi_error"].max() < 0.03 and rows["peak_phi_error"].nunique() == 2  # two robots
    got = rb.summarise(rows)["case2"]["lqr"]
    assert (got["kind"], got["runs"], got["successes"]) == ("lqr", 2, 2)


@pytest.mark.slow
def test_a_small_study_runs_and_reports_the_lqr(tmp_path):
    folder = tmp_path / "case2"
    write_plan(plan_motion(PAPER_DESIGN, MotionSpec()), folder)
    spec = rb.parse_spec({"seed": 3, "seeds": 2, "controllers": [{"kind": "lqr", "lqr_r": [1.0, 1.0, 1.0]}]})
    res = rb.run_robustness(spec, [folder], tmp_path / "study", scheduler="synchronous", chunk=1)
    s = json.loads((res.output / "summary.json").read_text())
    got = s["results"]["case2"]["lqr"]
    assert got["kind"] == "lqr" and got["runs"] == 2 and got["successes"] == 2
    assert 0 < got["peak_phi_error"]["max"] < 0.05 and got["peak_tau_max"] > 0


# ---- its weights in the spec --------------------------------------------------------------------
@pytest.mark.parametrize(
    "gains, key, words",
    [
        ({"lqr_q": [1.0] * 5}, "lqr_q", "6 numbers"),
        ({"lqr_q": [1.0, 1.0, 1.0, 1.0, 1.0, 0.0]}, "lqr_q", "positive definite"),
        ({"lqr_r": [[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]]}, "lqr_r", "positive definite"),
        ({"lqr_r": [[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]}, "lqr_r", "symmetric"),
        ({"lqr_r": [[1.0, 0.0], [0.0, 1.0]]}, "lqr_r", "3 x 3"),
        ({"lqr_r": "diag"}, "lqr_r", "3 numbers"),
    ],
)
def test_bad_weights_name_the_key(tmp_path, gains, key, words):
    f = tmp_path / "study.toml"
    with pytest.raises(rb.SpecError) as exc:
        rb.parse_spec({"seed": 1, "controllers": [{"kind": "lqr", **gains}]}, file=f)
    msg = str(exc.value)
    assert f"{f}: controllers[0].{key}" in msg and words in msg and "\n" not in msg, msg
    with pytest.raises(InputError, match=f"controller lqr: {key} must be"):
        ControllerSpec(kind=ControllerKind.LQR, **gains)


def test_weights_apply_to_the_lqr_only():
    with pytest.raises(
        rb.SpecError, match=r"controllers\[0\].lqr_q does not apply to kind = 'computed_torque'"
    ):
        rb.parse_spec({"seed": 1, "controllers": [{"kind": "computed_torque", "lqr_q": [1.0] * 6}]})
    full = rb.parse_spec({"seed": 1, "controllers": [{"kind": "lqr", "lqr_q": np.diag(LQR_Q).tolist()}]})
    assert full.controllers[0] == ControllerSpec(kind="lqr")  # a full matrix or its diagonal: the same Q
    assert ControllerKind.LQR not in [c.kind for c in rb.parse_spec({"seed": 1}).controllers]


# ---- the Kalman filter along the plan (lqr_observer = "kalman") -------------------------------
def test_kalman_recursion_converges_to_the_stationary_filter(frozen):
    """Frozen at a time-invariant point the covariance recursion's gain is the stationary Kalman filter's:
    the predicted covariance solves the dual Riccati equation (scipy's solve_discrete_are on Phi^T, H^T)."""
    Ac, Bc = frozen
    T = 1e-3
    Phi, Gam = lqr.sampled_system(Ac, Bc, T)
    _, G = lqr.generalised_force(PAPER_DESIGN, PAPER_START_POSE, [0, 0, 0], [0, 0, 0])
    H = np.zeros((1, 3, 6))
    H[0, :, :3] = G[0].T
    su, sq, n = 0.5, 1e-2, 3000
    gain = lqr.kalman_covariance(
        np.repeat(Phi, n, 0), np.repeat(Gam, n, 0), np.repeat(H, n, 0), su, sq, lqr.KALMAN_START
    )
    W, V = su**2 * Gam[0] @ Gam[0].T, sq**2 * np.eye(3)
    P = scipy.linalg.solve_discrete_are(Phi[0].T, H[0].T, W + 1e-30 * np.eye(6), V)
    L = P @ H[0].T @ np.linalg.inv(H[0] @ P @ H[0].T + V)
    np.testing.assert_allclose(gain[-1], L, rtol=1e-5, atol=1e-8 * np.abs(L).max())
    assert np.abs(gain[0] - L).max() > 1e-2 * np.abs(L).max()  # not vacuous: it started elsewhere


@pytest.mark.slow  # two closed-loop runs and the filter's design: about 4 s of CPU, 20 s at load 12
def test_kalman_lqr_carries_phi_through_case2_where_the_damped_inverse_is_blind(case2):
    """Encoders only, on the ideal robot: the damped inverse of dq/dx cannot see phi near leg 3's
    singularity (peak error 0.44 rad measured), the filter carries it on the model (7e-6 rad)."""
    ideal = Conditions(
        sensors=("actuators",),
        mass_error=0,
        inertia_error=0,
        length_error=0,
        viscous=0,
        coulomb=0,
        encoder_bits=32,
    )
    peak = {}
    for observer in ("damped", "kalman"):
        spec = ControllerSpec(kind="lqr", lqr_observer=observer)
        r = run_closed_loop(
            PAPER_DESIGN, case2.trajectory, case2.dynamics.tau, spec, ideal, seed=0, perturb=False
        )
        assert r.success and r.crossings_made == 2, (observer, r.reason)
        peak[observer] = r.peak_phi_error
    assert peak["kalman"] < 1e-3 < 0.1 < peak["damped"], peak


def test_the_observer_is_checked_and_applies_to_the_lqr_only(tmp_path):
    f = tmp_path / "study.toml"
    with pytest.raises(rb.SpecError) as exc:
        rb.parse_spec({"seed": 1, "controllers": [{"kind": "lqr", "lqr_observer": "luenberger"}]}, file=f)
    msg = str(exc.value)
    assert f"{f}: controllers[0].lqr_observer must be one of ['damped', 'kalman']" in msg and "\n" not in msg
    with pytest.raises(
        rb.SpecError, match=r"controllers\[0\].lqr_observer does not apply to kind = 'joint_pd'"
    ):
        rb.parse_spec({"seed": 1, "controllers": [{"kind": "joint_pd", "lqr_observer": "kalman"}]})
    got = rb.parse_spec({"seed": 1, "controllers": [{"kind": "lqr", "lqr_observer": "kalman"}]})
    assert (
        got.controllers[0].lqr_observer == "kalman"
        and got.controllers[0].as_dict()["lqr_observer"] == "kalman"
    )
