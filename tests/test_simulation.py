"""MuJoCo as an independent engine: the model, its torques (KKT) and simulated plans.

Measured on the paper's robot (the numbers asserted below, with margin, are those measured at
the default step 2e-4 s, RK4, torque evaluated at every RK4 stage):

* closure error at qpos0 ~1e-16 m; over Case 2 ~3e-9 m;
* MuJoCo's KKT torques = inverse_dynamics to ~1e-15 relative;
* Case 2 with feedforward only: peak phi error 1.5e-4 rad, both crossings made at 0.5 s and 1.0 s;
  with PD (200 N m/rad, 10 N m s/rad): 1.1e-6 rad;
* Case 1 with its torques clipped at 10x Case 2's peak (184 N m), feedforward only: the first
  crossing is made on time but the clipped torque spike leaves the platform behind the plan, the
  second crossing comes ~0.07 s late, the robot then over-rotates through a third, unplanned flip
  and ends ~2.9 rad past the planned final angle, still turning. With PD it tracks within ~0.024 rad.
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from conftest import random_design, random_poses, singularity_sines  # noqa: E402

from decoupled_rrr import simulation as sim  # noqa: E402
from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE, save_design  # noqa: E402
from decoupled_rrr.dynamics import inverse_dynamics, kinetic_energy  # noqa: E402
from decoupled_rrr.errors import InputError  # noqa: E402
from decoupled_rrr.geometry import inverse_geometry  # noqa: E402
from decoupled_rrr.simulation.kkt import site_ids  # noqa: E402
from decoupled_rrr.simulation.mjcf import assembly_angles  # noqa: E402
from decoupled_rrr.simulation.reference import Hermite  # noqa: E402
from decoupled_rrr.trajectory import Trajectory  # noqa: E402

EXE = shutil.which("decoupled-rrr", path=str(Path(sys.executable).parent)) or "decoupled-rrr"


def physical(design):
    """The design with Ip raised, if needed, so that the platform is a rigid body (Ip >= mp (rp R)^2)."""
    floor = design.mp * (design.rp * design.R) ** 2
    return design if design.Ip >= floor else design.replace(Ip=floor + 0.3 * design.Ip)


def random_states(rng, design, n):
    x = random_poses(rng, design, n, min_sine=0.15)
    xd = rng.normal(0.0, 1.0, (n, 3)) * [0.2, 0.2, 4.0]
    xdd = rng.normal(0.0, 1.0, (n, 3)) * [2.0, 2.0, 40.0]
    return x, xd, xdd


# ----------------------------------------------------------------------------------------------
# the model
# ----------------------------------------------------------------------------------------------


def test_model_has_the_designs_masses_centres_and_inertias(rng):
    for design in (PAPER_DESIGN, physical(random_design(rng))):
        m = sim.load_model(design)
        total = sum(design.m1) + sum(design.m2) + design.mp
        assert m.body_subtreemass[0] == pytest.approx(total, rel=1e-14)
        assert (m.nq, m.nv, m.nu, m.neq) == (7, 7, 3, 2)
        for i in range(3):
            for j, (mass, r, L, I) in enumerate(
                [
                    (design.m1[i], design.r1[i], design.L1[i], design.I1[i]),
                    (design.m2[i], design.r2[i], design.L2[i], design.I2[i]),
                ]
            ):
                b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"link{j + 1}{i + 1}")
                assert m.body_mass[b] == pytest.approx(mass, rel=1e-14)
                np.testing.assert_allclose(m.body_ipos[b], [r * L, 0, 0], atol=1e-15)
                # the in-plane inertia about the centre of mass is on the body's z axis
                assert m.body_inertia[b][2] == pytest.approx(max(I, sim.INERTIA_EPS), rel=1e-12)
                np.testing.assert_allclose(m.body_iquat[b], [1, 0, 0, 0], atol=1e-15)
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "platform")
        assert m.body_mass[b] == pytest.approx(design.mp, rel=1e-14)
        np.testing.assert_allclose(m.body_ipos[b], [design.rp * design.R, 0, 0], atol=1e-15)
        Iz = design.Ip - design.mp * (design.rp * design.R) ** 2  # Ip is about C
        assert m.body_inertia[b][2] == pytest.approx(max(Iz, sim.INERTIA_EPS), rel=1e-12)
        # every hinge turns about z0; contacts are off; RK4
        np.testing.assert_array_equal(m.jnt_axis, np.tile([0, 0, 1.0], (7, 1)))
        assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
        assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT


def test_kinetic_energy_of_the_mujoco_model_equals_eq2(rng):
    """0.5 v^T M v with MuJoCo's mass matrix equals the package's T (Eq. 2) at random states."""
    for design in (PAPER_DESIGN, physical(random_design(rng))):
        m = sim.load_model(design)
        d = mujoco.MjData(m)
        x, xd, _ = random_states(rng, design, 10)
        for k in range(len(x)):
            sim.assembled_state(m, d, design, x[k], xd[k])
            M = np.zeros((7, 7))
            mujoco.mj_fullM(m, d, M)
            T_mj = 0.5 * d.qvel @ M @ d.qvel
            mujoco.mj_energyVel(m, d)
            assert d.energy[1] == pytest.approx(T_mj, rel=1e-12)  # MuJoCo's own kinetic energy
            assert T_mj == pytest.approx(float(kinetic_energy(design, x[k], xd[k])), rel=1e-11)


def test_a_non_rigid_platform_is_refused():
    with pytest.raises(InputError, match="rigid body"):  # by the design itself, so plan and export-mjcf agree
        PAPER_DESIGN.replace(Ip=0.5 * PAPER_DESIGN.mp * (PAPER_DESIGN.rp * PAPER_DESIGN.R) ** 2)


def test_assembled_at_qpos0_with_the_package_joint_angles(rng):
    designs = [PAPER_DESIGN] + [physical(random_design(rng)) for _ in range(3)]
    for design in designs:
        poses = [PAPER_START_POSE] if design is PAPER_DESIGN else list(random_poses(rng, design, 3))
        for pose in poses:
            m = sim.load_model(design, pose)
            d = mujoco.MjData(m)
            mujoco.mj_forward(m, d)
            assert np.max(sim.closure_errors(m, d)) < 1e-9
            j = inverse_geometry(design, pose)
            np.testing.assert_allclose(m.qpos0[list(sim.ACTUATED)], j.q, atol=1e-15)
            assert m.qpos0[0] + m.qpos0[1] + m.qpos0[2] == pytest.approx(pose[2], abs=1e-14)
            s = site_ids(m)
            np.testing.assert_allclose(d.site_xpos[s["C"], :2], pose[:2], atol=1e-15)
            np.testing.assert_allclose(d.site_xpos[s["A3"], :2], j.A[2], atol=1e-15)


def test_a_model_assembled_elsewhere_is_not_closed_at_another_pose():
    """The closure check can fail: joint angles of one pose in the model of another design."""
    m = sim.load_model(PAPER_DESIGN)
    d = mujoco.MjData(m)
    d.qpos[:] = assembly_angles(PAPER_DESIGN.replace(L2=(0.33, 0.34, 0.33)), PAPER_START_POSE)
    mujoco.mj_forward(m, d)
    assert np.max(sim.closure_errors(m, d)) > 1e-3


# ----------------------------------------------------------------------------------------------
# kinematics and torques from MuJoCo's own model
# ----------------------------------------------------------------------------------------------


def test_joint_rates_from_mujoco_jacobians_match_finite_differences_of_the_igm(rng):
    design = PAPER_DESIGN
    m = sim.load_model(design)
    d = mujoco.MjData(m)
    x, xd, _ = random_states(rng, design, 10)
    h = 1e-6
    for k in range(len(x)):
        _, qvel = sim.assembled_state(m, d, design, x[k], xd[k])
        fd = (assembly_angles(design, x[k] + h * xd[k]) - assembly_angles(design, x[k] - h * xd[k])) / (2 * h)
        np.testing.assert_allclose(qvel, fd, rtol=1e-6, atol=1e-7)


def test_kkt_torques_of_mujoco_agree_with_inverse_dynamics(rng):
    """>= 20 random seeded regular states on the paper's robot and on random designs: 1e-8 relative."""
    cases = [(PAPER_DESIGN, 12)] + [(physical(random_design(rng)), 6) for _ in range(3)]
    worst = 0.0
    count = 0
    for design, n in cases:
        m = sim.load_model(design)
        d = mujoco.MjData(m)
        x, xd, xdd = random_states(rng, design, n)
        ref = inverse_dynamics(design, x, xd, xdd)
        for k in range(n):
            r = sim.kkt_torques(m, d, design, x[k], xd[k], xdd[k])
            scale = np.max(np.abs(ref.tau[k]))
            err = np.max(np.abs(r.tau - ref.tau[k])) / scale
            worst = max(worst, err)
            assert err < 1e-8, (design, x[k], r.tau, ref.tau[k])
            # passive and actuated accelerations from MuJoCo's Jacobians match the package's Eq. 7
            np.testing.assert_allclose(r.qvel[list(sim.ACTUATED)], ref.qd[k], rtol=1e-9, atol=1e-10)
            np.testing.assert_allclose(r.qacc[list(sim.ACTUATED)], ref.qdd[k], rtol=1e-8, atol=1e-8)
            assert r.residual < 1e-9 * max(1.0, scale)
            count += 1
    assert count >= 20
    assert worst < 1e-8


def test_kkt_torques_detect_a_wrong_inertia():
    """The comparison can fail: a model with one inertia 10 % off gives torques off by far more than 1e-8."""
    design = PAPER_DESIGN
    m = sim.load_model(design.replace(I2=(0.009, 0.009, 0.0099)))
    d = mujoco.MjData(m)
    x, xd, xdd = np.array([-0.1, 0.45, 2.0]), np.array([0.0, 0.0, 3.0]), np.array([0.1, 0.0, 20.0])
    r = sim.kkt_torques(m, d, design, x, xd, xdd)
    ref = inverse_dynamics(design, x, xd, xdd).tau
    assert np.max(np.abs(r.tau - ref)) / np.max(np.abs(ref)) > 1e-4


# ----------------------------------------------------------------------------------------------
# simulated motions
# ----------------------------------------------------------------------------------------------


def planned(design, path, T, n):
    t = np.linspace(0.0, T, n)
    x, xd, xdd, xddd = path(t)
    tr = Trajectory(time=t, x=x, xd=xd, xdd=xdd, xddd=xddd)
    return tr, inverse_dynamics(design, x, xd, xdd, xddd=xddd)


def cosine_path(pose0, amplitude, period):
    """x(t) = pose0 + amplitude (1 - cos(2 pi t / period)): starts at rest, smooth."""
    a, w = np.asarray(amplitude, dtype=float), 2 * math.pi / period

    def path(t):
        t = np.asarray(t, dtype=float)[..., None]
        c, s = np.cos(w * t), np.sin(w * t)
        return pose0 + a * (1 - c), a * w * s, a * w**2 * c, -a * w**3 * s

    return path


def test_regular_motion_tracks_with_its_planned_torques_only():
    design = PAPER_DESIGN
    path = cosine_path(PAPER_START_POSE, (0.01, -0.015, -0.4), 0.8)  # phi from 90 down to 44 deg and back
    tr, dyn = planned(design, path, 0.8, 401)
    legs, fivebar, orient = singularity_sines(design, tr.x)
    assert min(np.abs(legs).min(), np.abs(fivebar).min(), np.abs(orient).min()) > 0.1  # regular throughout
    r = sim.simulate(design, tr, dyn.tau, q_ref=dyn.q, qd_ref=dyn.qd, qdd_ref=dyn.qdd)
    assert r.crossings_made and r.details["planned_flips"] == [] and r.details["simulated_flips"] == []
    assert r.peak_phi_error < 1e-6
    assert max(r.details["peak_q_error"]) < 1e-6
    assert r.details["peak_C_error"] < 1e-7
    assert r.peak_closure_error < 1e-8
    assert r.time[-1] == pytest.approx(0.8, abs=1e-12) and len(r.time) == 4001
    np.testing.assert_allclose(r.tau_applied[::10], dyn.tau, atol=1e-9 * np.max(np.abs(dyn.tau)))
    # the same motion driven 5 % too weakly does not follow it as well: the check can fail
    weak = sim.simulate(design, tr, 0.95 * dyn.tau)
    assert weak.peak_phi_error > 100 * r.peak_phi_error


def run_plan(plan, **kw):
    dy = plan.dynamics
    return sim.simulate(plan.design, plan.trajectory, dy.tau, q_ref=dy.q, qd_ref=dy.qd, qdd_ref=dy.qdd, **kw)


def test_case2_crosses_both_singularities_with_feedforward_only(case2):
    r = run_plan(case2)
    assert r.crossings_made, r.details["outcome"]
    assert r.peak_phi_error < 1e-3  # measured 1.5e-4 rad
    assert r.peak_closure_error < 1e-6  # measured 2.7e-9 m
    # each planned instant (summary: 0.5 s and 1.0 s) sees a flip of the platform assembly mode
    flips = r.details["simulated_flips"]
    assert [s for _, s in flips] == [s for _, s in r.details["planned_flips"]]
    np.testing.assert_allclose([t for t, _ in flips], case2.singular_times, atol=1e-3)
    # the turn is completed: phi ends one turn after it started, at rest
    assert r.phi[-1] - r.phi[0] == pytest.approx(2 * math.pi, abs=1e-3)
    phid_end = (r.phi[-1] - r.phi[-2]) / (r.time[-1] - r.time[-2])
    assert abs(phid_end) < 1e-2
    # q13 oscillates while the platform turns (Fig. 3b): it reverses at each crossing
    q3 = r.q[:, 2]
    assert np.ptp(q3) < math.pi and np.sum(np.diff(np.sign(np.diff(q3[::25]))) != 0) >= 2


def test_case2_with_pd_feedback_tracks_closer(case2):
    ff = run_plan(case2)
    pd = run_plan(case2, feedback=(200.0, 10.0))
    assert pd.crossings_made
    assert pd.peak_phi_error < 1e-5  # measured 1.1e-6 rad
    assert pd.peak_phi_error < ff.peak_phi_error / 10
    assert pd.details["feedback"] == {"kp": 200.0, "kd": 10.0}


@pytest.mark.slow
def test_stage_hold_and_step_size_orders(case2):
    """Torque at every RK4 stage beats the held midpoint value by > 10x; halving dt helps ~4x."""
    stage = run_plan(case2, dt=4e-4)
    step = run_plan(case2, dt=4e-4, hold=sim.ControlHold.STEP)
    finer = run_plan(case2, dt=2e-4)
    assert step.peak_phi_error > 10 * stage.peak_phi_error
    assert 2.5 < stage.peak_phi_error / finer.peak_phi_error < 6
    assert stage.peak_closure_error < 1e-6 and finer.peak_closure_error < 1e-6
    assert mujoco.get_mjcb_control() is None  # the callback was removed


def test_implicitfast_at_the_same_step_is_far_less_accurate(case2):
    """Why RK4: the 1st-order implicitfast loses the plan at the default step."""
    rk4 = run_plan(case2)
    imp = run_plan(case2, integrator=sim.Integrator.IMPLICITFAST)
    assert imp.peak_phi_error > 100 * rk4.peak_phi_error


def test_case1_unbounded_torques_need_a_limit(case1):
    assert case1.unbounded and not np.all(np.isfinite(case1.dynamics.tau))
    with pytest.raises(InputError, match="torque limit"):
        run_plan(case1)


def test_case1_clipped_at_ten_times_case2_peak_loses_the_plan(case1, case2):
    limit = 10 * float(np.max(case2.peak_tau))  # 184 N m
    r = run_plan(case1, torque_limit=limit)
    d = r.details
    assert d["completed"] and r.peak_closure_error < 1e-6
    assert np.max(np.abs(r.tau_applied)) <= limit
    assert d["saturated_fraction"] > 0
    assert not r.crossings_made, d["outcome"]
    # measured: first flip on time, tracking lost soon after it (0.47 s), a late second flip,
    # an extra flip, and the platform ends far past the planned final angle (~ +2.9 rad)
    (t1, s1) = d["simulated_flips"][0]
    assert abs(t1 - case1.singular_times[0]) < 2e-3 and s1 == d["planned_flips"][0][1]
    assert case1.singular_times[0] < d["time_phi_error_exceeded"] < case1.singular_times[1]
    assert (
        len(d["simulated_flips"]) != len(d["planned_flips"])
        or abs(d["simulated_flips"][1][0] - case1.singular_times[1]) > sim.CROSSING_WINDOW
    )
    assert abs(d["final_phi_error"]) > 1.0
    # with PD feedback on q the clipped Case 1 stays on the plan (measured 0.024 rad)
    pd = run_plan(case1, torque_limit=limit, feedback=(200.0, 10.0))
    assert pd.crossings_made and pd.peak_phi_error < sim.PHI_TOLERANCE
    assert np.max(np.abs(pd.tau_applied)) <= limit


def test_simulate_rejects_bad_input(case2):
    tr, tau = case2.trajectory, case2.dynamics.tau
    with pytest.raises(InputError, match="shape"):
        sim.simulate(PAPER_DESIGN, tr, tau[:-1])
    with pytest.raises(InputError, match="feedback"):
        sim.simulate(PAPER_DESIGN, tr, tau, feedback=(1.0,))
    with pytest.raises(InputError, match=">= 0"):
        sim.simulate(PAPER_DESIGN, tr, tau, feedback=(-1.0, 1.0))
    with pytest.raises(InputError, match="torque limit"):
        sim.simulate(PAPER_DESIGN, tr, tau, torque_limit=0.0)
    with pytest.raises(InputError, match="time step"):
        sim.simulate(PAPER_DESIGN, tr, tau, dt=-1e-3)


def test_progress_bar_and_callback_restored(case2, capsys):
    sub = Trajectory(
        time=case2.trajectory.time[:201],
        x=case2.trajectory.x[:201],
        xd=case2.trajectory.xd[:201],
        xdd=case2.trajectory.xdd[:201],
    )
    r = sim.simulate(PAPER_DESIGN, sub, case2.dynamics.tau[:201], progress=True)
    assert "simulate" in capsys.readouterr().err
    assert r.time[-1] == pytest.approx(0.2)
    assert mujoco.get_mjcb_control() is None


# ----------------------------------------------------------------------------------------------
# plan files and the command line (subprocesses)
# ----------------------------------------------------------------------------------------------


def run(*args):
    return subprocess.run([EXE, *map(str, args)], capture_output=True, text=True, timeout=120)


def assert_clean_error(p, *needles):
    assert p.returncode == 2, (p.returncode, p.stdout, p.stderr)
    assert "Traceback" not in p.stderr
    for n in needles:
        assert n in p.stderr, p.stderr


def write_plan_folder(plan, folder):
    from decoupled_rrr.formats.plans import write_plan

    write_plan(plan, folder)
    return folder


def test_cli_export_mjcf(tmp_path):
    out = tmp_path / "robot.xml"
    p = run("export-mjcf", "--output", out)
    assert p.returncode == 0, p.stderr
    m = mujoco.MjModel.from_xml_path(str(out))
    assert m.nq == 7 and m.body_subtreemass[0] == pytest.approx(6.5)
    design_file = tmp_path / "d.toml"
    save_design(PAPER_DESIGN.replace(mp=0.8, Ip=0.003), design_file)
    p = run(
        "export-mjcf",
        "--design",
        design_file,
        "--output",
        tmp_path / "r2.xml",
        "--torque-limit",
        "5",
        "--pose=-0.1,0.45,2.0",
    )
    assert p.returncode == 0, p.stderr
    m2 = mujoco.MjModel.from_xml_path(str(tmp_path / "r2.xml"))
    assert m2.body_subtreemass[0] == pytest.approx(6.8)
    np.testing.assert_allclose(m2.actuator_ctrlrange, [[-5, 5]] * 3)
    assert m2.qpos0[0] + m2.qpos0[1] + m2.qpos0[2] == pytest.approx(2.0)
    # no joint is named phi: the platform's hinge is relative (phi - q11 - q21), the paper's names otherwise
    names = [mujoco.mj_id2name(m2, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(m2.njnt)]
    assert names == ["q11", "q21", "platform", "q12", "q22", "q13", "q23"]
    assert m2.qpos0[2] == pytest.approx(2.0 - m2.qpos0[0] - m2.qpos0[1]) and abs(m2.qpos0[2] - 2.0) > 0.1
    assert_clean_error(run("export-mjcf", "--output", tmp_path / "x.xml", "--pose", "1,2"), "--pose")
    assert_clean_error(run("export-mjcf", "--output", tmp_path / "x.xml", "--pose", "5,5,0"), "out of reach")
    assert_clean_error(
        run("export-mjcf", "--design", tmp_path / "missing.toml", "--output", tmp_path / "x.xml")
    )
    assert not (tmp_path / "x.xml").exists()


def test_cli_simulate_a_plan_folder(tmp_path, case2):
    folder = write_plan_folder(case2, tmp_path / "case2")
    before = json.loads((folder / "summary.json").read_text())
    p = run("simulate", "--plan", folder, "--feedback", "200,10")
    assert p.returncode == 0, p.stderr
    assert "tracked" in p.stdout
    assert json.loads((folder / "summary.json").read_text()) == before  # the plan folder is left as it was
    summary = json.loads((folder / "simulation" / "summary.json").read_text())  # the run's own folder
    assert (before["kind"], summary["kind"]) == ("plan", "simulation")  # each folder's own kind (issue 20)
    for k, v in before.items():  # the plan's own entries are kept (the units gain the simulation's)
        assert summary[k] == v or k in ("units", "kind")
    assert summary["units"] == {**before["units"], **summary["units"]}
    s = summary["simulation"]
    assert s["crossings_made"] is True
    assert s["feedback"] == {"kp": 200.0, "kd": 10.0} and s["torque_limit"] is None
    assert s["peak_phi_error"] < 1e-5 and s["peak_closure_error"] < 1e-6
    assert s["plan_singular_times"] == before["singular_times"]
    rows = (folder / "simulation" / "simulation.csv").read_text().splitlines()
    assert rows[0].split(",")[:4] == ["time_s", "x_m", "y_m", "phi_rad"]
    assert len(rows) == 1 + 7501
    last = dict(zip(rows[0].split(","), map(float, rows[-1].split(",")), strict=False))
    assert last["time_s"] == pytest.approx(1.5) and last["phi_rad"] == pytest.approx(2.5 * math.pi, abs=1e-4)


def test_cli_simulate_case1_clipped_reports_the_failure(tmp_path, case1, case2):
    folder = write_plan_folder(case1, tmp_path / "case1")
    assert_clean_error(run("simulate", "--plan", folder), "infinite", "torque limit")
    limit = 10 * float(np.max(case2.peak_tau))
    p = run("simulate", "--plan", folder, "--torque-limit", f"{limit}")
    assert p.returncode == 3, p.stderr  # the run lost the plan: exit 3, one line saying where
    assert "not tracked" in p.stdout and p.stderr.startswith("decoupled-rrr simulate: lost the plan")
    s = json.loads((folder / "simulation" / "summary.json").read_text())["simulation"]
    assert s["crossings_made"] is False and s["torque_limit"] == pytest.approx(limit)
    assert s["peak_phi_error"] > 1.0


def test_cli_simulate_errors(tmp_path, case2):
    assert_clean_error(run("simulate", "--plan", tmp_path / "nowhere"), "does not exist")
    folder = write_plan_folder(case2, tmp_path / "p")
    for bad in ("200", "a,b", "1,2,3", "-1,2", "nan,1"):
        assert_clean_error(run("simulate", "--plan", folder, "--feedback", bad), "--feedback")
    assert_clean_error(run("simulate", "--plan", folder, "--torque-limit", "-3"), "torque limit")
    assert not (folder / "simulation.csv").exists() and not (folder / "simulation").exists()
    # a trajectory file without the torque columns
    text = (folder / "trajectory.csv").read_text().splitlines()
    header = text[0].split(",")
    keep = [k for k, h in enumerate(header) if not h.startswith("tau")]
    (folder / "trajectory.csv").write_text(
        "\n".join(",".join(r.split(",")[k] for k in keep) for r in text) + "\n"
    )
    assert_clean_error(run("simulate", "--plan", folder), "tau1")
    (folder / "summary.json").unlink()
    assert_clean_error(run("simulate", "--plan", folder), "summary.json")


def test_quintic_hermite_reference_equals_scipy_bpoly(rng):
    """The fast reference interpolant is the curve of scipy's BPoly.from_derivatives (oracle)."""
    from scipy.interpolate import BPoly

    t = np.cumsum(rng.uniform(0.5, 1.5, 15))
    y, yd, ydd = (rng.normal(size=(15, 3)) for _ in range(3))
    ref = BPoly.from_derivatives(t, np.stack([y, yd, ydd], 1))
    fast = Hermite(t, y, yd, ydd)
    tt = np.concatenate([np.linspace(t[0], t[-1], 777), t])
    for nu in range(3):
        np.testing.assert_allclose(fast(tt, nu), ref(tt, nu), rtol=1e-12, atol=1e-11)


@pytest.mark.parametrize("hold", list(sim.ControlHold))
def test_a_diverging_run_is_reported_not_hidden(tmp_path, monkeypatch, hold):
    """MuJoCo resets its data (or zeroes ctrl) on a huge state or control: the run says so and stops."""
    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT in the working folder
    t = np.linspace(0.0, 0.1, 11)
    x = np.tile(PAPER_START_POSE, (11, 1))
    tr = Trajectory(time=t, x=x, xd=np.zeros_like(x), xdd=np.zeros_like(x))
    tau = np.outer(t / 0.1, [1e8, 0.0, 0.0])  # spins the robot up until MuJoCo gives up (~2 ms)
    r = sim.simulate(PAPER_DESIGN, tr, tau, hold=hold)
    assert not r.details["completed"] and not r.crossings_made
    assert "MuJoCo stopped" in r.details["outcome"]
    assert 0 < r.time[-1] < 0.1 and np.all(np.isfinite(r.phi)) and np.all(np.isfinite(r.q))
    assert mujoco.get_mjcb_control() is None
